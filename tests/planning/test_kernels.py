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
