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


@ti.kernel
def _column_scan(labels: ti.types.ndarray(dtype=ti.u8, ndim=3), o: ti.types.ndarray(dtype=ti.u16, ndim=3),
                v: ti.types.ndarray(dtype=ti.u16, ndim=3), k0: ti.i32, min_obs: ti.i32, thd: ti.f32,
                unobserved_is_free: ti.i32, hidden_blocks: ti.i32, out_k: ti.types.ndarray(dtype=ti.i32, ndim=2),
                out_b: ti.types.ndarray(dtype=ti.u8, ndim=2)):
    for i, j in out_k:
        nz = labels.shape[2]
        kb = nz
        b = BLOCK_MAP_TOP
        for k in range(k0, nz):
            lab = ti.i32(labels[i, j, k])
            oo = ti.i32(o[i, j, k])
            vv = ti.i32(v[i, j, k])
            single = lab == _VACANT or lab == _OCCUPIED  # one view
            enough = single or (lab == _OBSERVED and (oo + vv) >= min_obs)  # observed often enough
            occ = enough and (lab == _OCCUPIED or (lab == _OBSERVED and ti.f32(oo) >= thd * ti.f32(oo + vv)))
            if occ:
                kb = k
                b = BLOCK_OCCUPIED
                break
            if not enough and (unobserved_is_free == 0 or (hidden_blocks == 1 and lab == _HIDDEN)):
                kb = k
                b = BLOCK_UNOBSERVED
                break
        out_k[i, j] = kb
        out_b[i, j] = ti.u8(b)


def column_scan(labels: np.ndarray, cnt_occupied: np.ndarray, cnt_vacant: np.ndarray, k0: int, min_observations: int,
                p_thd: float, unobserved_is_free: bool, hidden_blocks: bool = False) -> tuple[np.ndarray, np.ndarray]:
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
                 int(bool(hidden_blocks)), out_k, out_b)
    return out_k, out_b
