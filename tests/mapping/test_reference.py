"""The NumPy reference on hand-made scenes where every voxel's label is known analytically."""

import numpy as np
import pytest

from voxwalk.errors import VoxwalkError
from voxwalk.mapping import reference as R
from voxwalk.mapping.grid import GridSpec, Label


def _wall_depth(H, W, x_m):
    # camera looks along +x: a wall at world x = x_m is at z-depth x_m everywhere
    return np.full((H, W), x_m, np.float32)


def test_single_view_wall_every_voxel(small_cam):
    K, W, H, T = small_cam
    # grid well inside the field of view: x 2..4 m, |y| <= 0.3 m, z 0.8..1.2 m (tan 20 deg * 2 m = 0.73 m)
    spec = GridSpec.from_bounds((2.0, -0.3, 0.8), (4.0, 0.3, 1.2), 0.1)
    wall_x = 3.025  # no voxel centre within 1e-3 of a rule boundary (x = 2.925, 3.125)
    lab = R.view_labels(spec, _wall_depth(H, W, wall_x), K, T)
    x = spec.axis_centers(0)[:, None, None] * np.ones(spec.shape)
    want = np.where(np.abs(x - wall_x) < 0.1, Label.OCCUPIED, np.where(x < wall_x, Label.VACANT, Label.HIDDEN))
    np.testing.assert_array_equal(lab, want)
    assert set(np.unique(lab)) == {Label.VACANT, Label.OCCUPIED, Label.HIDDEN}


def test_single_view_out_of_view_unknown_and_band(small_cam):
    K, W, H, T = small_cam
    # x from -1 (behind the camera) to 3 m, y wide enough to leave the frustum
    spec = GridSpec.from_bounds((-1.0, -3.0, 1.0), (3.0, 3.0, 1.1), 0.5)
    d = _wall_depth(H, W, 2.75)
    d[:, W // 2:] = np.inf  # right half of the image has no range (camera right = world -y)
    lab = R.view_labels(spec, d, K, T)
    half_w = (W / 2) / K[0, 0]  # tan of half the horizontal FOV (to the outer pixel edge)
    for i, x in enumerate(spec.axis_centers(0)):
        for j, y in enumerate(spec.axis_centers(1)):
            got = lab[i, j, 0]
            if x <= 0 or abs(y) / x > half_w + 1e-3:
                assert got == Label.OUT_OF_VIEW, (x, y)
            elif y < 0:  # image right half: no range
                assert got == Label.UNKNOWN, (x, y)
            elif y == 0:
                continue  # on the image's centre column: either half
            else:
                want = Label.OCCUPIED if abs(x - 2.75) < 0.5 else (Label.VACANT if x < 2.75 else Label.HIDDEN)
                assert got == want, (x, y)
    # depth band: only 1.2 m <= z <= 2.2 m in front of the camera is labelled
    banded = R.view_labels(spec, d, K, T, band_m=(1.2, 2.2))
    xs = spec.axis_centers(0)
    out = (xs < 1.2) | (xs > 2.2)
    assert np.all(banded[out] == Label.OUT_OF_VIEW)
    np.testing.assert_array_equal(banded[~out], lab[~out])
    # inf as free ray
    free = R.view_labels(spec, d, K, T, inf_as_free=True)
    assert np.all(free[lab == Label.UNKNOWN] == Label.VACANT)


# (initial label, view code) -> label after, and which counter grows
TABLE = [
    (Label.OUT_OF_VIEW, Label.OCCUPIED, Label.OBSERVED, "o"),
    (Label.OUT_OF_VIEW, Label.VACANT, Label.OBSERVED, "v"),
    (Label.OUT_OF_VIEW, Label.HIDDEN, Label.HIDDEN, ""),
    (Label.OUT_OF_VIEW, Label.UNKNOWN, Label.UNKNOWN, ""),
    (Label.OUT_OF_VIEW, Label.OUT_OF_VIEW, Label.OUT_OF_VIEW, ""),
    (Label.UNKNOWN, Label.OCCUPIED, Label.OBSERVED, "o"),
    (Label.UNKNOWN, Label.VACANT, Label.OBSERVED, "v"),
    (Label.UNKNOWN, Label.HIDDEN, Label.UNKNOWN, ""),  # Hidden only where neither Observed nor Unknown
    (Label.UNKNOWN, Label.UNKNOWN, Label.UNKNOWN, ""),
    (Label.UNKNOWN, Label.OUT_OF_VIEW, Label.UNKNOWN, ""),
    (Label.HIDDEN, Label.OCCUPIED, Label.OBSERVED, "o"),
    (Label.HIDDEN, Label.VACANT, Label.OBSERVED, "v"),
    (Label.HIDDEN, Label.HIDDEN, Label.HIDDEN, ""),
    (Label.HIDDEN, Label.UNKNOWN, Label.UNKNOWN, ""),  # Unknown only where not Observed
    (Label.HIDDEN, Label.OUT_OF_VIEW, Label.HIDDEN, ""),
    (Label.OBSERVED, Label.OCCUPIED, Label.OBSERVED, "o"),
    (Label.OBSERVED, Label.VACANT, Label.OBSERVED, "v"),
    (Label.OBSERVED, Label.HIDDEN, Label.OBSERVED, ""),
    (Label.OBSERVED, Label.UNKNOWN, Label.OBSERVED, ""),
    (Label.OBSERVED, Label.OUT_OF_VIEW, Label.OBSERVED, ""),
]


def table_arrays():
    lab = np.array([r[0] for r in TABLE], np.uint8)
    code = np.array([r[1] for r in TABLE], np.uint8)
    want = np.array([r[2] for r in TABLE], np.uint8)
    o0 = np.where(lab == Label.OBSERVED, 3, 0).astype(np.uint16)
    v0 = np.where(lab == Label.OBSERVED, 5, 0).astype(np.uint16)
    want_o = o0 + np.array([r[3] == "o" for r in TABLE], np.uint16)
    want_v = v0 + np.array([r[3] == "v" for r in TABLE], np.uint16)
    return lab, code, want, o0, v0, want_o, want_v


def test_accumulation_rule_table():
    lab, code, want, o0, v0, want_o, want_v = table_arrays()
    o, v = o0.copy(), v0.copy()
    R.accumulate(lab, o, v, code)
    np.testing.assert_array_equal(lab, want)
    np.testing.assert_array_equal(o, want_o)
    np.testing.assert_array_equal(v, want_v)


def test_saturation_keeps_ratio():
    lab = np.full(3, Label.OBSERVED, np.uint8)
    o = np.array([R.CNT_MAX, R.CNT_MAX, 10], np.uint16)
    v = np.array([R.CNT_MAX // 3, 0, R.CNT_MAX], np.uint16)
    p0 = o / (o.astype(float) + v)
    R.accumulate(lab, o, v, np.array([Label.OCCUPIED, Label.OCCUPIED, Label.VACANT], np.uint8))
    assert o.max() <= R.CNT_MAX and v.max() <= R.CNT_MAX
    np.testing.assert_array_equal(o, [8193, 8193, 5])
    np.testing.assert_array_equal(v, [2731, 0, 8193])
    p1 = o / (o.astype(float) + v)
    np.testing.assert_allclose(p1, p0, atol=2e-4)
    # repeated increments across the limit never overflow
    o2, v2 = np.array([R.CNT_MAX - 3], np.uint16), np.array([R.CNT_MAX], np.uint16)
    for _ in range(10):
        R.accumulate(lab[:1], o2, v2, np.array([Label.OCCUPIED], np.uint8))
        assert o2[0] <= R.CNT_MAX and v2[0] <= R.CNT_MAX
    assert (o2[0], v2[0]) == (8192 + 7, 8192)  # 3 to the limit, halve, +1, then 6 more


def test_bad_inputs(small_cam):
    K, W, H, T = small_cam
    spec = GridSpec.from_bounds((2, -1, 0), (3, 1, 2), 0.1)
    d = np.full((H, W), 3.0, np.float32)
    bad = d.copy()
    bad[3, 4] = np.nan
    with pytest.raises(VoxwalkError, match="NaN"):
        R.view_labels(spec, bad, K, T)
    with pytest.raises(VoxwalkError, match="<= 0"):
        R.view_labels(spec, -d, K, T)
    with pytest.raises(VoxwalkError, match=r"\(H, W\)"):
        R.view_labels(spec, d[None], K, T)
    skew = T.copy()
    skew[:3, :3] *= 2
    with pytest.raises(VoxwalkError, match="rigid"):
        R.view_labels(spec, d, K, skew)
    with pytest.raises(VoxwalkError, match="bounds_min_m < bounds_max_m"):
        GridSpec.from_bounds((2, 1, 0), (3, 1, 2), 0.1)
    with pytest.raises(VoxwalkError, match="finite bounds"):
        GridSpec.from_bounds((0, 0, 0), (np.inf, 1, 1), 0.1)
    with pytest.raises(VoxwalkError, match="not a finite number of voxels"):
        GridSpec.from_bounds((0, 0, 0), (1e308, 1, 1), 1e-10)
    assert GridSpec.from_bounds((0, 0, 0), (1e9, 1, 1), 0.1).shape[0] == 10**10 + 1  # no int64 overflow
