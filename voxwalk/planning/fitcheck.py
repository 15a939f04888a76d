"""The body-image check inside the path search, compiled with Numba.

The search asks, for one pose at a time and tens of thousands of times per plan, which posture
class is the cheapest that fits (:meth:`voxwalk.planning.body.BodyModel.first_fit` and
:meth:`~voxwalk.planning.body.BodyModel.first_fit_with`, both through :func:`first_fit_both`). One call
touches a few thousand map cells: far too little work for a Taichi kernel launch (tens of
microseconds each) and too much per-call overhead for NumPy (temporaries); a Numba function over
the flat arrays does it in microseconds. Its NumPy reference is :meth:`BodyModel.fits`
(:meth:`BodyModel.first_fit_numpy`); ``tests/planning/test_navigate.py`` compares them on seeded maps.
"""

from __future__ import annotations

import functools

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def first_fit_both(free_a: np.ndarray, free_b: np.ndarray, base: int,
                   acc_off_a, acc_top_a, rej_off_a, rej_top_a, ptr_a, offs_a, tops_a,
                   acc_off_b, acc_top_b, rej_off_b, rej_top_b, ptr_b, offs_b, tops_b, order: np.ndarray) -> int:
    """First class ``k`` of ``order`` whose body A fits the flat (layers, rows, cols) map A *and*
    whose body B fits map B (both of one shape, so one ``base``); -1 if none. Per body: ``acc_*``
    the quick accept (every class fits if these cells do), ``rej_*`` the quick reject (no class
    fits if one of these does not), and the classes' own cells ``offs[ptr[k]:ptr[k+1]]`` with
    their ``tops`` (a cell fits when its free height is >= its top). :func:`no_tables` gives a
    body B that always fits."""
    ok = True
    for m in range(acc_off_a.shape[0]):
        if free_a[base + acc_off_a[m]] < acc_top_a[m]:
            ok = False
            break
    if ok:
        for m in range(acc_off_b.shape[0]):
            if free_b[base + acc_off_b[m]] < acc_top_b[m]:
                ok = False
                break
    if ok:
        return order[0]
    for m in range(rej_off_a.shape[0]):
        if free_a[base + rej_off_a[m]] < rej_top_a[m]:
            return -1
    for m in range(rej_off_b.shape[0]):
        if free_b[base + rej_off_b[m]] < rej_top_b[m]:
            return -1
    for q in range(order.shape[0]):
        k = order[q]
        good = True
        for c in range(ptr_a[k], ptr_a[k + 1]):
            if free_a[base + offs_a[c]] < tops_a[c]:
                good = False
                break
        if good:
            for c in range(ptr_b[k], ptr_b[k + 1]):
                if free_b[base + offs_b[c]] < tops_b[c]:
                    good = False
                    break
        if good:
            return k
    return -1


@njit(cache=True, nogil=True)
def fits_all(free: np.ndarray, base: int, ptr: np.ndarray, offs: np.ndarray, tops: np.ndarray,
             out: np.ndarray) -> None:
    """``out[k]`` = whether class ``k``'s cells ``offs[ptr[k]:ptr[k+1]]`` all fit the flat map
    at ``base`` (free height >= top): every class, not just the first (NumPy reference:
    :meth:`voxwalk.planning.body.BodyModel.fits`)."""
    for k in range(ptr.shape[0] - 1):
        good = True
        for c in range(ptr[k], ptr[k + 1]):
            if not free[base + offs[c]] >= tops[c]:
                good = False
                break
        out[k] = good


@functools.lru_cache(maxsize=None)
def no_tables(n_classes: int) -> tuple[np.ndarray, ...]:
    """The tables of a body with no cells (it fits anywhere): the B side of a one-body check
    (cached: the search calls it per pose)."""
    i, f = np.zeros(0, np.int64), np.zeros(0, np.float32)
    return i, f, i, f, np.zeros(n_classes + 1, np.int64), i, f
