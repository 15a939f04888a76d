"""The fused binocular chain (pre-filter, SAD + WTA, filters) against the NumPy reference chain."""

import numpy as np
import pytest

from voxwalk.stereo import filters as flt
from voxwalk.stereo import reference as ref
from voxwalk.stereo.config import StereoConfig
from voxwalk.stereo.pipeline import StereoMatcher
from voxwalk.stereo.sad import SadMatcher


def _pair(rng, H=40, W=90, shift=6):
    left = rng.integers(0, 256, (H, W), dtype=np.uint8)
    left[:, 60:75] = 128 + rng.integers(-1, 2, (H, 15))  # low texture
    right = np.roll(left, -shift, axis=1).astype(np.int64) + rng.integers(-25, 26, (H, W))
    right[:, 20:30] = rng.integers(0, 256, (H, 10))      # no true match
    right[8:20, 40:50] = np.roll(left, -shift - 9, axis=1)[8:20, 40:50]  # a small island 9 px off: spike
    return left, np.clip(right, 0, 255).astype(np.uint8)


@pytest.mark.parametrize("H,W,w,dmin,nd,bands,size,cap", [(33, 57, 3, 0, 17, 3, 7, 20), (40, 50, 2, 1, 10, 1, 3, 0),
                                                          (30, 64, 2, 2, 12, 2, 5, 31), (24, 45, 2, 7, 9, 2, 5, 31),
                                                          (20, 40, 2, 3, 9, 2, 111, 31)])
def test_prep_kernel_matches_reference(H, W, w, dmin, nd, bands, size, cap):
    rng = np.random.default_rng(H + W + cap)
    left = rng.integers(0, 256, (H, W), dtype=np.uint8)
    right = np.clip(np.roll(left, -4, axis=1) + rng.integers(-30, 31, (H, W)), 0, 255).astype(np.uint8)
    m = SadMatcher(H, W, w, dmin, nd, bands=bands)
    m.build_prep(size, cap)
    m.run_prepared(left, right)
    lp, rp = ref.prefilter(left, size, cap), ref.prefilter(right, size, cap)
    np.testing.assert_array_equal(flt.prefilter(left, size, cap), lp)  # the OpenCV version used by trinocular
    want = ref.match_costs(lp, rp, w, dmin, nd)
    got = {"k": m.k_out.to_numpy(), "s0": m.s0.to_numpy(), "s_m1": m.sm1.to_numpy(), "s_p1": m.sp1.to_numpy()}
    for key, v in got.items():
        np.testing.assert_array_equal(v, want[key], err_msg=key)


@pytest.mark.parametrize("size", [15, 109])
def test_prep_rounding_is_the_integer_definition(size):
    """The pre-filter's rint(I - S/N) in float32 (window sizes up to 109 px, N <= FLOAT_EXACT_MAX_N)
    equals the exact integer floor((2 (N I - S) + N) / 2N) for every I and the window sums S
    nearest to a half-integer (the only ones rounding could get wrong), fed to the kernel directly."""
    from voxwalk.stereo.sad_inputs import FLOAT_EXACT_MAX_N

    N, cap = size * size, 127
    assert N <= FLOAT_EXACT_MAX_N
    rng = np.random.default_rng(size)
    v = np.arange(256, dtype=np.int64)[:, None]
    j = rng.integers(-256, 256, (256, 40))
    m = np.concatenate([N * j - (N + 1) // 2, N * j - (N - 1) // 2], axis=1)  # (2m + N) = 2Nj -+ 1
    s = np.clip(v * N - m, 0, 255 * N)
    H, W = s.shape
    left = np.broadcast_to(v, (H, W)).astype(np.uint8)
    mat = SadMatcher(H, W, 1, 0, 2, bands=1)
    mat.build_prep(size, cap)
    mat._prep_kernel(left, left, s.astype(np.int32), s.astype(np.int32))
    want = np.clip((2 * (v * N - s) + N) // (2 * N), -cap, cap) + cap
    P, w = mat.layout.pad_rows, 1
    np.testing.assert_array_equal(mat.Lp.to_numpy()[P:P + H, w + 1:w + 1 + W], want)


@pytest.mark.parametrize("off", [(), ("texture", "spike"), ("subpixel", "competitive"), ("prefilter",)])
def test_fused_chain_matches_reference(rng, off):
    left, right = _pair(rng)
    opts = {name: False for name in off if name != "prefilter"}
    if "prefilter" in off:
        opts["prefilter_cap"] = 0
    cfg = StereoConfig(window_half_px=3, min_disparity_px=2, num_disparities=16, prefilter_size_px=5,
                       min_sad_thd=20.0, sharp_thd=0.1, sharp_ref_window_px=None, texture_thd=3.0,
                       spike_area_px=40, spike_thd_px=1.0, **opts)
    res = StereoMatcher(cfg).match(left, right)
    lp = ref.prefilter(left, cfg.prefilter_size_px, cfg.prefilter_cap)
    rp = ref.prefilter(right, cfg.prefilter_size_px, cfg.prefilter_cap)
    costs = ref.match_costs(lp, rp, 3, 2, 16)
    want_d, want_c = flt.filter_reference(costs, 2, cfg, ref.texture_map(left, 3))
    for name, code in flt.CODE.items():  # every filter that is on removed something in this case
        if name not in off:
            assert (want_c == code).any(), name
        elif name in off:
            assert not (res.code == code).any(), name
    # float32 (kernel) vs float64 (reference): only pixels at the sharpness threshold may differ
    sharp = ref.sharpness(costs["s0"], costs["s_m1"], costs["s_p1"])
    ok = np.abs(sharp - cfg.sharp_thd_effective) > 1e-5
    assert ok.mean() > 0.99
    np.testing.assert_array_equal(res.code[ok], want_c[ok])
    valid = ok & (want_c == 0)
    assert valid.mean() > 0.3
    np.testing.assert_allclose(res.disparity_px[valid], want_d[valid], atol=1e-4)
    assert np.all(np.isinf(res.disparity_px[res.code != 0]))
    assert np.array_equal(res.valid, res.code == 0)
    assert sum(res.removed.values()) == int((res.code != 0).sum())


def _same_result(a, b):
    from voxwalk.stereo.matcher import removed_counts

    np.testing.assert_array_equal(a.code, b.code)
    np.testing.assert_array_equal(a.disparity_px, b.disparity_px)
    assert a.removed == b.removed == removed_counts(a.code)  # the kernels' counts


@pytest.mark.parametrize("bands,off", [(1, ()), (3, ("competitive", "limit")),
                                       (2, ("texture", "subpixel", "sharpness", "min_sad"))])
def test_fused_filters_equal_the_post_kernel(rng, bands, off):
    """The filters inside the SAD kernel's row loop (the default) give the arrays of the SAD kernel
    followed by PostFilter, bit for bit (width 90: a partly filled last 8-pixel vector)."""
    left, right = _pair(rng)
    cfg = StereoConfig(window_half_px=3, min_disparity_px=2, num_disparities=16, prefilter_size_px=5,
                       min_sad_thd=20.0, sharp_thd=0.1, sharp_ref_window_px=None, texture_thd=3.0,
                       spike_area_px=40, spike_thd_px=1.0, bands=bands, **{name: False for name in off})
    fused, plain = StereoMatcher(cfg), StereoMatcher(cfg, fused=False)
    for _ in range(2):  # the second frame reuses the row buffers and cells
        a, b = fused.match(left, right), plain.match(left, right)
        _same_result(a, b)
    assert (a.code == 0).any() and (a.code != 0).any()


def test_fused_filters_equal_the_post_kernel_on_the_motorcycle_pair():
    from skimage import data

    import cv2

    l, r, _ = data.stereo_motorcycle()
    size = (320, 216)
    l, r = (cv2.resize(cv2.cvtColor(im, cv2.COLOR_RGB2GRAY), size, interpolation=cv2.INTER_AREA) for im in (l, r))
    cfg = StereoConfig(window_half_px=7, min_disparity_px=4, num_disparities=40)
    a, b = StereoMatcher(cfg).match(l, r), StereoMatcher(cfg, fused=False).match(l, r)
    _same_result(a, b)
    assert 30.0 < a.density_pct < 95.0
