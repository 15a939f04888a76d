"""View-direction control (paper IV-B, eq. 8-10): the neck pitch that makes the lower edge of the
view meet the floor at the distance D where the upper edge reaches the robot's standard height."""

from __future__ import annotations

import math

from ..errors import VoxwalkError
from ..geometry import view_pitch_rad


def neck_pitch_rad(standard_height_m: float, camera_height_m: float, vfov_rad: float,
                   limits_rad: tuple[float, float] | None = None) -> tuple[float, float]:
    """``(q_n, D)``: neck pitch [rad] (positive = looking down) and the distance D [m] (eq. 8-10)
    for the current camera height; clipped to ``limits_rad`` when given. A camera at or above the
    standard height (cannot happen in a walking posture) looks level, D = inf."""
    if not vfov_rad > 0 or not vfov_rad < math.pi:
        raise VoxwalkError(f"vfov_rad: expected a field of view in (0, pi), got {vfov_rad}")
    if camera_height_m <= 0:
        raise VoxwalkError(f"camera height: expected a positive height, got {camera_height_m}")
    if camera_height_m >= standard_height_m:
        q, d = 0.0, math.inf
    else:
        q, d = view_pitch_rad(standard_height_m, camera_height_m, vfov_rad)
    if limits_rad is not None:
        q = min(max(q, limits_rad[0]), limits_rad[1])
    return q, d
