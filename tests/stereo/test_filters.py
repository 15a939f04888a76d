"""Filter kernel (Taichi) against the NumPy reference, and each filter on a case it must catch."""

import numpy as np
import pytest

from voxwalk.config import replace
from voxwalk.stereo import filters as flt
from voxwalk.stereo import reference as ref
from voxwalk.stereo.config import StereoConfig
from voxwalk.stereo.sad import SadMatcher


def _costs(rng, H=30, W=64, w=2, dmin=2, nd=12):
    left = rng.integers(0, 256, (H, W), dtype=np.uint8)
    right = np.roll(left, -5, axis=1).astype(np.int64) + rng.integers(-40, 41, (H, W))
    right[:, 20:30] = rng.integers(0, 256, (H, 10))  # a part with no true match
    right = np.clip(right, 0, 255).astype(np.uint8)
    return left, right, ref.match_costs(left, right, w, dmin, nd)


def test_post_filter_matches_reference(rng):
    left, right, costs = _costs(rng)
    cfg = StereoConfig(window_half_px=2, min_sad_thd=60.0, sharp_thd=0.3, sharp_ref_window_px=None,
                       texture_thd=30.0, spike_area_px=6, spike_thd_px=1.0)
    tex = ref.texture_map(left, 2)
    want_d, want_c = flt.filter_reference(costs, 2, cfg, tex)
    pf = flt.PostFilter(*left.shape)
    out = pf.run_arrays(costs, tex, 2, cfg)
    # the kernel's quantised disparities (spike filter input) are the reference's
    q_ref = flt.quantise(want_d)
    both = want_c == 0
    np.testing.assert_array_equal(out.q[both], q_ref[both])
    got_d, got_c = flt.finish(out, cfg)
    # float32 (kernel) vs float64 (reference): only pixels at the sharpness threshold may differ
    sharp = ref.sharpness(costs["s0"], costs["s_m1"], costs["s_p1"])
    ok = np.abs(sharp - cfg.sharp_thd_effective) > 1e-5
    assert ok.mean() > 0.99
    np.testing.assert_array_equal(got_c[ok], want_c[ok])
    for name, code in flt.CODE.items():  # every filter did something in this case
        assert (want_c == code).any(), name
    np.testing.assert_allclose(got_d[ok & (want_c == 0)], want_d[ok & (want_c == 0)], atol=1e-4)


def test_texture_fast_matches_reference(rng):
    img = rng.integers(0, 256, (25, 40), dtype=np.uint8)
    for vertical in (False, True):
        np.testing.assert_allclose(flt.texture_fast(img, 3, vertical), ref.texture_map(img, 3, vertical), atol=1e-3)


def test_spike_fast_matches_reference(rng):
    H, W = 40, 50
    disp = np.full((H, W), 20.0)
    disp[5:9, 5:9] = 40.0            # 16 px island, jump 20 > thd: removed for area 20
    disp[20:30, 20:35] = 22.5        # 150 px region, jump 2.5 < thd 3: connected, kept
    disp[33:36, 40:47] = 31.0        # 21 px island: kept for area 20
    noise = rng.random((H, W)) < 0.05
    valid = rng.random((H, W)) > 0.02
    for sl in (np.s_[3:11, 3:11], np.s_[18:32, 18:37], np.s_[31:38, 38:49]):
        noise[sl] = False
        valid[sl] = True
    disp[noise] = rng.uniform(0, 60, noise.sum())
    q = flt.quantise(disp).astype(np.float64) / flt.SPIKE_SCALE
    want = ref.spike_keep(q, valid, 20, 3.0)
    got = flt.spike_fast(disp, valid, 20, 3.0)
    np.testing.assert_array_equal(got, want)
    assert not want[6, 6] and want[25, 25] and want[34, 42]


def test_subpixel_parabola_exact_on_quadratic():
    # S(k) = (k - k0)^2 * a + c sampled at k-1, k, k+1 gives back k0 exactly
    k0 = np.array([[3.3, 7.8, 5.0]])
    k = np.rint(k0).astype(np.int64)
    s = lambda kk: np.rint(1000 * (kk - k0) ** 2 + 50).astype(np.int64)
    d = ref.subpixel(k, s(k), s(k - 1), s(k + 1), 10)
    np.testing.assert_allclose(d, 10 + k0, atol=2e-3)


def test_competitive_keeps_best_per_right_pixel():
    k = np.array([[0, 1, 2, 0, -1]])         # dmin 1: right pixels 0-1, 1-2, 2-3, 3-1, border
    s0 = np.array([[5, 9, 4, 7, -1]])
    # x=1 -> xr 0 (vs x=0? x=0: k=0, d=1 -> xr=-1 impossible in real data; use values as given)
    keep = ref.competitive(k, s0, 1)
    xr = np.arange(5) - 1 - k[0]
    assert xr.tolist()[:4] == [-1, -1, -1, 2]
    assert keep.tolist() == [[False, False, True, True, False]]  # x=2 (4) beats x=0 (5) and x=1 (9) on xr -1


def test_limit_and_min_sad_filters(rng):
    left, right, costs = _costs(rng)
    base = StereoConfig(window_half_px=2, competitive=False, sharpness=False, texture=False, spike=False, min_sad=False)
    _, c = flt.filter_reference(costs, 2, base, None)
    at_ends = (costs["k"] == 0) | (costs["k"] == costs["kmax"])
    assert np.array_equal(c == flt.CODE["limit"], at_ends & (costs["k"] >= 0))
    cfg = replace(base, limit=False, min_sad=True, min_sad_thd=30.0)
    _, c = flt.filter_reference(costs, 2, cfg, None)
    assert np.array_equal(c == flt.CODE["min_sad"], costs["s0"] > 30.0 * 25)
    assert (c == flt.CODE["min_sad"])[:, 25:30].mean() > 0.5   # the part without a true match


def test_fast_chain_on_taichi_fields_equals_arrays(rng):
    left, right, costs = _costs(rng)
    m = SadMatcher(*left.shape, 2, 2, 12)
    m.run(left, right)
    cfg = StereoConfig(window_half_px=2)
    pf = flt.PostFilter(*left.shape)
    a = pf.run(m.costs, None, cfg)
    b = flt.PostFilter(*left.shape).run_arrays(costs, None, 2, cfg)
    np.testing.assert_array_equal(a.code, b.code)


def test_sharpness_threshold_scales_with_the_window(rng):
    """sharp_thd holds for a sharp_ref_window_px window and is scaled by ref / (2w + 1): the same
    effective threshold given either way gives the same result, in the kernel and the reference."""
    assert StereoConfig(window_half_px=7).sharp_thd_effective == pytest.approx(0.1)
    assert StereoConfig(window_half_px=15).sharp_thd_effective == pytest.approx(0.1 * 15 / 31)
    left, right, costs = _costs(rng)
    scaled = StereoConfig(window_half_px=2, min_sad_thd=60.0, sharp_thd=0.1, sharp_ref_window_px=15,
                          texture_thd=30.0, spike_area_px=6, spike_thd_px=1.0)
    plain = StereoConfig(window_half_px=2, min_sad_thd=60.0, sharp_thd=0.3, sharp_ref_window_px=None,
                         texture_thd=30.0, spike_area_px=6, spike_thd_px=1.0)
    assert scaled.sharp_thd_effective == pytest.approx(plain.sharp_thd_effective)
    tex = ref.texture_map(left, 2)
    d1, c1 = flt.filter_reference(costs, 2, scaled, tex)
    d2, c2 = flt.filter_reference(costs, 2, plain, tex)
    assert np.array_equal(c1, c2) and np.array_equal(np.isfinite(d1), np.isfinite(d2))
    assert (c1 == flt.CODE["sharpness"]).any()


def test_invalid_is_inf_in_the_kernel_the_reference_and_the_array_path(rng):
    """One contract for every path (file formats: inf = invalid): the filter kernel on a matcher's
    fields, on arrays (the NumPy trinocular fallback's path) and the NumPy reference."""
    left, right, costs = _costs(rng)
    cfg = StereoConfig(window_half_px=2, min_sad_thd=60.0, spike_area_px=6, spike_thd_px=1.0)
    m = SadMatcher(*left.shape, 2, 2, 12)
    m.run(left, right)
    outs = [flt.finish(flt.PostFilter(*left.shape).run(m.costs, None, cfg), cfg),
            flt.finish(flt.PostFilter(*left.shape).run_arrays(flt.WtaCosts.from_arrays(costs, 2), None, 2, cfg), cfg),
            flt.filter_reference(costs, 2, cfg, None)]
    for d, c in outs:
        assert (c != 0).any() and (c == 0).any()
        assert np.all(np.isinf(d[c != 0])) and np.all(np.isfinite(d[c == 0]))
        assert not np.isnan(d).any()
    np.testing.assert_array_equal(outs[0][1], outs[1][1])
