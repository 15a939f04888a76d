"""2-D rigid transforms (x, y, yaw) for the odometry drift of the navigation loop."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..formats.plan import Pose2D, Step
from ..geometry import make_transform, rot_z
from ..planning.search import wrap


def compose2d(a, b) -> np.ndarray:
    """2-D rigid transforms (x, y, yaw): a o b."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return np.array([a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], wrap(a[2] + b[2])])


def inverse2d(a) -> np.ndarray:
    c, s = math.cos(a[2]), math.sin(a[2])
    return np.array([-(c * a[0] + s * a[1]), -(-s * a[0] + c * a[1]), -a[2]])


def apply2d(a, pose) -> tuple[float, float, float]:
    p = compose2d(a, pose)
    return float(p[0]), float(p[1]), float(p[2])


def lift2d(a) -> np.ndarray:
    """The 4x4 transform of a 2-D one (rotation about z)."""
    return make_transform(rot_z(float(a[2])), (float(a[0]), float(a[1]), 0.0))


def step_in(a, s: Step) -> Step:
    """A step expressed in another 2-D frame (``a`` o step)."""
    x, y, yaw = apply2d(a, (s.foot.x_m, s.foot.y_m, s.foot.yaw_rad))
    return dataclasses.replace(s, foot=Pose2D(round(x, 6), round(y, 6), round(yaw, 6)))
