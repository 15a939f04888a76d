"""The dense path that the footstep placement walks along: the searched poses resampled every
``LANDING_STEP_M`` (marking those the search checked), the fits spread to the unchecked ones, and
the progress along it."""

from __future__ import annotations

import math

import numpy as np

from .search import sweep_samples, wrap

LANDING_STEP_M = 0.01  # spacing of the landing positions between the search's checked poses


def densify(poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """((M, 3) poses, (M,) bool checked): poses through the given ones, every ``LANDING_STEP_M``,
    where ``checked`` marks the cut the search made to check each move's sweep
    (:func:`~voxwalk.planning.search.sweep_samples`): only those carry the search's evidence."""
    out, checked = [poses[0]], [True]
    for a, b in zip(poses[:-1], poses[1:]):
        d = math.hypot(b[0] - a[0], b[1] - a[1])
        dyaw = wrap(b[2] - a[2])
        n = sweep_samples(d, dyaw)
        sub = max(1, int(math.ceil(d / n / LANDING_STEP_M - 1e-9)))
        for k in range(1, n * sub + 1):
            t = k / (n * sub)
            out.append(np.array([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), wrap(a[2] + t * dyaw)]))
            checked.append(k % sub == 0)
    return np.array(out), np.array(checked)


def spread_fits(fits: np.ndarray, checked: np.ndarray) -> np.ndarray:
    """Fits at the unchecked poses: those of the nearest checked pose (the search's samples are
    the evidence; the clearance margins cover the body between two samples)."""
    out = fits.copy()
    idx = np.nonzero(checked)[0]
    for a, b in zip(idx[:-1], idx[1:]):
        if b > a + 1:
            mid = (a + b) // 2
            out[a + 1:mid + 1] = fits[a]
            out[mid + 1:b] = fits[b]
    return out


def progress_along(dense: np.ndarray, turn_equiv_m: float) -> np.ndarray:
    """(M,) progress along dense poses (M, 3): the cumulated larger of the distance moved and the
    heading turned times ``turn_equiv_m``."""
    d = np.hypot(np.diff(dense[:, 0]), np.diff(dense[:, 1]))
    t = np.abs([wrap(a) for a in np.diff(dense[:, 2])]) * turn_equiv_m
    return np.concatenate([[0.0], np.cumsum(np.maximum(d, t))])
