"""Taichi column scan for the movable space: per (slice, column), the first voxel above the floor
that is not free, in one pass that stops at it (the NumPy path in :mod:`.movable` builds whole
masks first and is its reference; ``tests/planning/test_kernels.py`` compares them).

Inputs are the map's arrays as they are (``labels`` uint8, ``cnt_occupied``/``cnt_vacant`` uint16,
shape (nx, ny, nz), passed as ndarrays); outputs (nx, ny): ``k_block`` int32 (nz = none) and
``kind`` uint8 (``BLOCK_OCCUPIED`` 0, ``BLOCK_UNOBSERVED`` 1, ``BLOCK_MAP_TOP`` 2 when none).
"""

import numpy as np
import taichi as ti

from ..backend import ensure_taichi
from ..errors import VoxwalkError
from ..mapping.grid import Label
from .movable import BLOCK_MAP_TOP, BLOCK_OCCUPIED, BLOCK_UNOBSERVED

# Python ints: Taichi folds them into the kernel as constants
_HIDDEN, _VACANT, _OCCUPIED, _OBSERVED = (int(Label.HIDDEN), int(Label.VACANT), int(Label.OCCUPIED),
                                          int(Label.OBSERVED))
_UNKNOWN = int(Label.UNKNOWN)


@ti.func
def _state(labels: ti.template(), o: ti.template(), v: ti.template(), i: ti.i32, j: ti.i32, k: ti.i32,
           min_obs: ti.i32, thd: ti.f32):
    """(enough, occupied) of voxel (i, j, k): observed often enough, and then whether it blocks."""
    lab = ti.i32(labels[i, j, k])
    oo = ti.i32(o[i, j, k])
    vv = ti.i32(v[i, j, k])
    single = lab == _VACANT or lab == _OCCUPIED  # one view
    enough = single or (lab == _OBSERVED and (oo + vv) >= min_obs)  # observed often enough
    occ = enough and (lab == _OCCUPIED or (lab == _OBSERVED and ti.f32(oo) >= thd * ti.f32(oo + vv)))
    return enough, occ


@ti.kernel
def _column_scan(labels: ti.types.ndarray(dtype=ti.u8, ndim=3), o: ti.types.ndarray(dtype=ti.u16, ndim=3),
                v: ti.types.ndarray(dtype=ti.u16, ndim=3), k0: ti.i32, min_obs: ti.i32, thd: ti.f32,
                unobserved_is_free: ti.i32, hidden_blocks: ti.i32, gap: ti.i32, k_above: ti.i32,
                out_k: ti.types.ndarray(dtype=ti.i32, ndim=2), out_b: ti.types.ndarray(dtype=ti.u8, ndim=2)):
    for i, j in out_k:
        nz = labels.shape[2]
        kb = nz
        b = BLOCK_MAP_TOP
        k = k0
        while k < nz:
            enough, occ = _state(labels, o, v, i, j, k, min_obs, thd)
            if occ:
                kb = k
                b = BLOCK_OCCUPIED
                break
            lab = ti.i32(labels[i, j, k])
            if not enough and unobserved_is_free == 0 and k >= k_above and lab != _HIDDEN:
                k += 1  # not observed, above the height from which that counts as free
            elif not enough and (unobserved_is_free == 0 or (hidden_blocks == 1 and lab == _HIDDEN)):
                skip = 0
                if unobserved_is_free == 0 and gap > 0 and lab == _UNKNOWN and k >= 1:
                    e0, o0 = _state(labels, o, v, i, j, k - 1, min_obs, thd)
                    if e0 and not o0:  # a run of UNKNOWN right above observed free space
                        m = 1
                        while m <= gap and k + m < nz and ti.i32(labels[i, j, k + m]) == _UNKNOWN:
                            m += 1
                        if m <= gap and k + m < nz:
                            e1, o1 = _state(labels, o, v, i, j, k + m, min_obs, thd)
                            if e1 and not o1:
                                skip = m
                if skip == 0:
                    kb = k
                    b = BLOCK_UNOBSERVED
                    break
                k += skip
            else:
                k += 1
        out_k[i, j] = kb
        out_b[i, j] = ti.u8(b)


def column_scan(labels: np.ndarray, cnt_occupied: np.ndarray, cnt_vacant: np.ndarray, k0: int, min_observations: int,
                p_thd: float, unobserved_is_free: bool, hidden_blocks: bool = False,
                unknown_gap_voxels: int = 0, k_free_above: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(k_block, kind), see the module docstring."""
    if labels.ndim != 3 or labels.shape != cnt_occupied.shape or labels.shape != cnt_vacant.shape:
        raise VoxwalkError(f"column_scan: expected three (nx, ny, nz) arrays of one shape, got {labels.shape}, "
                           f"{cnt_occupied.shape}, {cnt_vacant.shape}")
    if labels.dtype != np.uint8 or cnt_occupied.dtype != np.uint16 or cnt_vacant.dtype != np.uint16:
        raise VoxwalkError("column_scan: expected uint8 labels and uint16 counters")
    out_k = np.empty(labels.shape[:2], np.int32)
    out_b = np.empty(labels.shape[:2], np.uint8)
    ensure_taichi()
    _column_scan(np.ascontiguousarray(labels), np.ascontiguousarray(cnt_occupied), np.ascontiguousarray(cnt_vacant),
              int(k0), int(min_observations), float(np.float32(p_thd)), int(bool(unobserved_is_free)),
                 int(bool(hidden_blocks)), int(unknown_gap_voxels),
                 int(labels.shape[2] if k_free_above is None else k_free_above), out_k, out_b)
    return out_k, out_b
