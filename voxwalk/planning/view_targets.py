"""What the cameras must observe for a plan to go on (``plan.extra["view_targets_m"]``): the
unobserved cells of the next poses' bodies along the path and, where the footstep placement
stalled on a posture change, the unobserved cells of the postures in between that change (the arms'
and waist's arc) at the pose where it is needed. Each target is [x, y, z, weight]."""

from __future__ import annotations

import math

import numpy as np

from .freespace import FreeSpace
from .search import PoseChecker

VIEW_HORIZON_M = 1.5       # view targets come from this much path beyond where the steps stop
VIEW_POSE_STEP_M = 0.05    # ... one body every this much path
VIEW_HALF_WEIGHT_M = 0.5   # ... their weight halves every this much path
VIEW_MAX_POINTS = 400


def _cells(fs: FreeSpace, model, cls: int, pose, free_ok: np.ndarray | None = None) -> np.ndarray:
    """(M, 3) x, y, z of the cells of ``model``'s class ``cls`` at ``pose`` that are not free on the
    known map (z where the unobserved part starts), and, with ``free_ok``, free on that reading."""
    x, y, yaw = pose
    ii, jj = fs.index(x, y)
    hb = model.heading_bin(yaw)
    di, dj, hk, t, lev = model.cells(fs.known, cls, ii, jj, hb)
    bad = hk < t
    if free_ok is not None:
        _, _, ho, _, _ = model.cells(free_ok, cls, ii, jj, hb)
        bad &= ho >= t  # observing them can help: not observed occupied
    cx = fs.x0_m + (ii + di[bad] - fs.pad) * fs.res_m
    cy = fs.y0_m + (jj + dj[bad] - fs.pad) * fs.res_m
    base = np.asarray(fs.levels_m)[lev[bad]]
    cz = np.clip(hk[bad], base, t[bad]) + 0.5 * fs.res_m
    return np.stack([cx, cy, cz], 1)


def path_targets(core, fs: FreeSpace, checker: PoseChecker, dense: np.ndarray, i0: int) -> list[np.ndarray]:
    """The cells of the next poses' ``core`` bodies (``VIEW_HORIZON_M`` of path from dense pose
    ``i0``, every ``VIEW_POSE_STEP_M``) whose free height on the known map is below the body's top
    while it fits the optimistic map; the weight halves every ``VIEW_HALF_WEIGHT_M`` of path (what
    is needed first counts most)."""
    pts, s, last = [], 0.0, None
    for i in range(i0, len(dense)):
        x, y, yaw = dense[i]
        if last is not None:
            d = math.hypot(x - dense[last][0], y - dense[last][1])
            if s + d > VIEW_HORIZON_M:
                break
            if d < VIEW_POSE_STEP_M:
                continue
            s += d
        last = i
        cls, unk = checker.best(x, y, yaw)
        if cls < 0 or not unk:
            continue
        c = _cells(fs, core, cls, (x, y, yaw))
        if len(c):
            pts.append(np.column_stack([c, np.full(len(c), 0.5 ** (s / VIEW_HALF_WEIGHT_M))]))
    return pts


def change_targets(transitions, fs: FreeSpace, pose, change: tuple[int, int]) -> list[np.ndarray]:
    """The cells of the postures in between the posture change ``change`` = (from class, to class)
    at ``pose`` (the ``transitions`` core images, every share; each cell once) that are not observed
    free and not observed occupied, at full weight: the placement stalled for want of them."""
    if transitions is None:
        return []
    model = transitions[0].model(*change)
    p = np.unique(np.concatenate([_cells(fs, model, k, pose, fs.not_occupied) for k in range(len(model.classes))]),
                  axis=0)
    return [np.column_stack([p, np.ones(len(p))])] if len(p) else []


def merge_targets(pts: list[np.ndarray]) -> list[list[float]]:
    """The targets as a list, duplicates dropped, at most ``VIEW_MAX_POINTS`` (the heaviest)."""
    if not pts:
        return []
    p = np.unique(np.round(np.concatenate(pts), 3), axis=0)
    if len(p) > VIEW_MAX_POINTS:
        p = p[np.argsort(-p[:, 3], kind="stable")[:VIEW_MAX_POINTS]]
    return [[float(v) for v in q] for q in p]
