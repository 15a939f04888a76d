"""Keeping a previous path between full searches (:meth:`~voxwalk.planning.navigate.Navigator.plan`
re-searches every ``research_every_views`` views; in between the rest of the last path is reused
while all of it still fits the map)."""

from __future__ import annotations

import math

import numpy as np

from .dense_path import densify
from .search import PoseChecker, wrap

REUSE_TOL_M, REUSE_TOL_RAD = 0.10, 0.30  # the robot is on a previous path this close to one of its poses


def reuse_path(checker: PoseChecker, start, previous, goal_xy: tuple[float, float], goal_tol_m: float
               ) -> np.ndarray | None:
    """The rest of the path ``previous`` ((N, 3) poses) from the robot's pose ``start``, if it ends
    within ``goal_tol_m`` of the goal (not a spent search's partial path), the robot is on it and
    all of its sweep still fits ``checker``; else None."""
    if previous is None or len(previous) < 2:
        return None
    P = np.asarray(previous, float)
    if math.hypot(P[-1, 0] - goal_xy[0], P[-1, 1] - goal_xy[1]) > goal_tol_m + 1e-6:
        return None
    d = np.hypot(P[:, 0] - start[0], P[:, 1] - start[1])
    k = int(np.argmin(d))
    if d[k] > REUSE_TOL_M or abs(wrap(P[k, 2] - start[2])) > REUSE_TOL_RAD:
        return None
    rest = np.vstack([np.asarray(start, float)[None, :], P[k + 1:]]) if k + 1 < len(P) else None
    if rest is None or len(rest) < 2:
        return None
    dense, checked = densify(rest)
    for p in dense[checked][1:]:
        if checker.best(*p)[0] < 0:
            return None
    return rest
