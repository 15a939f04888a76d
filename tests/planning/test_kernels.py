"""The Taichi column scan against the NumPy reference (seeded random maps, every label and rule)."""

import numpy as np
import pytest

from voxwalk.mapping.grid import GridMap, GridSpec, Label
from voxwalk.planning.movable import MovableConfig, column_scan_window, movable_space


def random_map(seed, shape=(9, 7, 12), p_thd=0.6):
    rng = np.random.default_rng(seed)
    labels = rng.choice([int(m) for m in Label], size=shape, p=[0.05, 0.05, 0.05, 0.1, 0.05, 0.7]).astype(np.uint8)
    o = rng.integers(0, 5, shape).astype(np.uint16)
    v = rng.integers(0, 9, shape).astype(np.uint16)
    v[rng.random(shape) < 0.02] = 65535  # near-saturated counters
    return GridMap(GridSpec((0.0, -0.3, 0.0), 0.05, shape), labels, o, v, p_thd)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("kw", [{}, {"min_observations": 3}, {"p_thd": 0.25}, {"unobserved_is_free": True},
                                {"unobserved_is_free": True, "hidden_blocks": True},
                                {"ground_clearance_m": 0.0}, {"p_thd": 0.0}])
def test_taichi_column_scan_matches_numpy(seed, kw):
    gm = random_map(seed)
    k0 = 2 if "ground_clearance_m" not in kw else 0
    cfg_np = MovableConfig(backend="numpy", **{k: v for k, v in kw.items() if k != "ground_clearance_m"})
    cfg_ti = MovableConfig(backend="taichi", **{k: v for k, v in kw.items() if k != "ground_clearance_m"})
    a = column_scan_window(gm, cfg_np, 1, 8, k0)
    b = column_scan_window(gm, cfg_ti, 1, 8, k0)
    kind_np, kind_ti = a[1], b[1]
    assert np.array_equal(kind_np, kind_ti)
    found = kind_np != 2
    assert np.array_equal(a[0][found], b[0][found])
    assert (kind_np == 2).any() or (kind_np == 0).any()  # the maps exercise the rules


def test_movable_space_same_for_both_backends():
    gm = random_map(7, shape=(20, 15, 30))
    for kw in ({}, {"prior_free_until_m": 0.3}, {"free_above_map": True}):
        m1 = movable_space(gm, MovableConfig(backend="numpy", **kw), (-0.2, 1.2))
        m2 = movable_space(gm, MovableConfig(backend="taichi", **kw), (-0.2, 1.2))
        assert np.array_equal(m1.col_height_m, m2.col_height_m) and np.array_equal(m1.col_block, m2.col_block)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("gap,above", [(1, None), (2, None), (4, None), (0, 0.1), (2, 0.2)])
def test_unknown_gaps_closed_the_same_by_both_backends(seed, gap, above):
    """Stereo holes: runs of UNKNOWN voxels between observed free voxels, closed up to ``gap``; and
    above a height, unobserved voxels that are not HIDDEN count as free."""
    rng = np.random.default_rng(100 + seed)
    shape = (10, 9, 24)
    labels = rng.choice([int(Label.OBSERVED), int(Label.UNKNOWN), int(Label.OUT_OF_VIEW), int(Label.HIDDEN)],
                        size=shape, p=[0.6, 0.3, 0.05, 0.05]).astype(np.uint8)
    o = np.where(rng.random(shape) < 0.05, 3, 0).astype(np.uint16)  # a few occupied voxels
    v = rng.integers(1, 6, shape).astype(np.uint16)
    unknown = labels == int(Label.UNKNOWN)
    never = labels != int(Label.OBSERVED)
    o[never] = 0
    v[never] = 0
    gm = GridMap(GridSpec((0.0, 0.0, 0.0), 0.05, shape), labels, o, v, 0.5)
    kw = {"unknown_gap_voxels": gap, "unobserved_free_above_m": above}
    a = column_scan_window(gm, MovableConfig(backend="numpy", **kw), 0, shape[0], 1)
    b = column_scan_window(gm, MovableConfig(backend="taichi", **kw), 0, shape[0], 1)
    found = a[1] != 2
    assert np.array_equal(a[1], b[1]) and np.array_equal(a[0][found], b[0][found])
    base = column_scan_window(gm, MovableConfig(backend="taichi"), 0, shape[0], 1)
    k_b = np.where(b[1] == 2, shape[2], b[0])
    k_base = np.where(base[1] == 2, shape[2], base[0])
    assert (k_b >= k_base).all() and (k_b > k_base).any()  # gaps closed: free runs only grow


def test_unknown_gap_rule_by_hand():
    """One column: free, 2 UNKNOWN, free, 3 UNKNOWN, free: gap 2 passes the first run only, and a
    run of OUT_OF_VIEW (never in view) is never closed."""
    col = [5, 5, 1, 1, 5, 1, 1, 1, 5, 5]
    labels = np.array(col, np.uint8).reshape(1, 1, -1)
    v = np.where(labels == 5, 2, 0).astype(np.uint16)
    gm = GridMap(GridSpec((0.0, 0.0, 0.0), 0.05, labels.shape), labels, np.zeros_like(v), v, 0.5)
    for backend in ("numpy", "taichi"):
        k, kind = column_scan_window(gm, MovableConfig(backend=backend, unknown_gap_voxels=2), 0, 1, 1)
        assert (int(k[0, 0]), int(kind[0, 0])) == (5 - 1, 1)
        k, kind = column_scan_window(gm, MovableConfig(backend=backend, unknown_gap_voxels=3), 0, 1, 1)
        assert int(kind[0, 0]) == 2  # to the map top
        labels2 = labels.copy()
        labels2[0, 0, 2:4] = int(Label.OUT_OF_VIEW)
        gm2 = GridMap(gm.spec, labels2, gm.cnt_occupied, gm.cnt_vacant, 0.5)
        k, kind = column_scan_window(gm2, MovableConfig(backend=backend, unknown_gap_voxels=3), 0, 1, 1)
        assert (int(k[0, 0]), int(kind[0, 0])) == (1, 1)


def test_unobserved_free_above_a_height_but_not_hidden():
    """Above 0.3 m (voxel 6 up at 5 cm), UNKNOWN and OUT_OF_VIEW are free, HIDDEN still blocks."""
    col = [5, 5, 5, 5, 5, 5, 5, 1, 0, 1, 2, 5]
    labels = np.array(col, np.uint8).reshape(1, 1, -1)
    v = np.where(labels == 5, 2, 0).astype(np.uint16)
    gm = GridMap(GridSpec((0.0, 0.0, 0.0), 0.05, labels.shape), labels, np.zeros_like(v), v, 0.5)
    for backend in ("numpy", "taichi"):
        k, kind = column_scan_window(gm, MovableConfig(backend=backend, unobserved_free_above_m=0.3), 0, 1, 1)
        assert (int(k[0, 0]), int(kind[0, 0])) == (10 - 1, 1)   # stops at the HIDDEN voxel
        k, kind = column_scan_window(gm, MovableConfig(backend=backend, unobserved_free_above_m=0.4), 0, 1, 1)
        assert (int(k[0, 0]), int(kind[0, 0])) == (7 - 1, 1)    # 0.35 m is below the height: blocks
