"""Taichi SAD + WTA kernel against the NumPy reference (exact integer agreement)."""

import numpy as np
import pytest

from voxwalk.stereo import reference as ref
from voxwalk.stereo.sad import SadMatcher


def _pair(rng, H, W, shift):
    left = rng.integers(0, 256, (H, W), dtype=np.uint8)
    right = np.roll(left, -shift, axis=1).astype(np.int64) + rng.integers(-20, 21, (H, W))
    return left, np.clip(right, 0, 255).astype(np.uint8)


@pytest.mark.parametrize("H,W,w,dmin,nd,bands", [(20, 40, 2, 3, 9, 2), (33, 57, 3, 0, 17, 3), (16, 30, 1, 5, 20, 1),
                                                 (12, 24, 4, 2, 8, 5)])
def test_sad_matches_reference(H, W, w, dmin, nd, bands):
    rng = np.random.default_rng(H * W + nd)
    left, right = _pair(rng, H, W, 4)
    got = SadMatcher(H, W, w, dmin, nd, bands=bands).compute(left, right)
    want = ref.match_costs(left, right, w, dmin, nd)
    for key in ("k", "s0", "s_m1", "s_p1", "kmax"):
        np.testing.assert_array_equal(got[key], want[key], err_msg=key)


@pytest.mark.parametrize("lanes", [8, 32])
def test_sad_lane_widths_match_reference(lanes):
    """The vector width is a layout choice (16 by default): other widths give the same costs,
    with the disparities spanning several vectors and a last one partly padded."""
    H, W, w, dmin, nd = 21, 70, 2, 3, 37
    rng = np.random.default_rng(lanes)
    left, right = _pair(rng, H, W, 9)
    got = SadMatcher(H, W, w, dmin, nd, bands=2, lanes=lanes).compute(left, right)
    want = ref.match_costs(left, right, w, dmin, nd)
    for key in ("k", "s0", "s_m1", "s_p1", "kmax"):
        np.testing.assert_array_equal(got[key], want[key], err_msg=key)


def test_sad_volume_window_sum_is_exact():
    rng = np.random.default_rng(1)
    left, right = _pair(rng, 9, 14, 2)
    vol = ref.sad_volume(left, right, 1, 1, 4)
    # direct sum of eq. (1) at one interior pixel
    y, x, d = 4, 8, 2
    direct = sum(abs(int(left[y + j, x + i]) - int(right[y + j, x + i - d])) for j in (-1, 0, 1) for i in (-1, 0, 1))
    assert vol[d - 1, y, x] == direct


def test_wta_recovers_known_shift():
    rng = np.random.default_rng(2)
    left = rng.integers(0, 256, (24, 60), dtype=np.uint8)
    right = np.roll(left, -6, axis=1)
    got = SadMatcher(24, 60, 2, 2, 10).compute(left, right)
    assert np.all(got["k"][:, 20:50] + 2 == 6)
