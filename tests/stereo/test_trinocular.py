"""Trinocular matching: streaming costs = plain reference, and horizontal stripes need the top camera."""

import numpy as np

import pytest

from voxwalk.stereo import reference as ref
from voxwalk.stereo.config import StereoConfig
from voxwalk.stereo.metrics import disparity_metrics
from voxwalk.stereo.pipeline import StereoMatcher, match
from voxwalk.stereo.trinocular import (TrinocularSad, trinocular_costs, trinocular_reference, vertical_rows,
                                       vertical_shift)


def test_streaming_costs_equal_reference(rng):
    H, W = 26, 40
    left = rng.integers(0, 256, (H, W), dtype=np.uint8)
    right = np.roll(left, -4, axis=1)
    top = np.roll(left, 2, axis=0)
    got = trinocular_costs(left, right, top, 2, 1, 9, 0.5)
    want = trinocular_reference(left, right, top, 2, 1, 9, 0.5)
    for key in ("k", "s0", "s_m1", "s_p1", "kmax"):
        np.testing.assert_array_equal(got[key], want[key], err_msg=key)
    assert np.all(got["k"][5:20, 10:35] + 1 == 4)  # d = 4 <-> top shift round(4 * 0.5) = 2


@pytest.mark.parametrize("H,W,w,dmin,nd,ratio,bands", [(26, 40, 2, 1, 9, 0.5, 2), (31, 47, 3, 0, 17, 0.486, 3),
                                                      (20, 60, 1, 5, 20, 0.9, 1)])
def test_taichi_kernel_equals_numpy_costs(H, W, w, dmin, nd, ratio, bands):
    rng = np.random.default_rng(H * W + nd)
    left = rng.integers(0, 256, (H, W), dtype=np.uint8)
    right = np.clip(np.roll(left, -4, axis=1) + rng.integers(-20, 21, (H, W)), 0, 255).astype(np.uint8)
    top = np.clip(np.roll(left, 2, axis=0) + rng.integers(-20, 21, (H, W)), 0, 255).astype(np.uint8)
    got = TrinocularSad(H, W, w, dmin, nd, ratio, bands=bands).compute(left, right, top)
    want = trinocular_costs(left, right, top, w, dmin, nd, ratio)
    for key in ("k", "s0", "s_m1", "s_p1", "kmax"):
        np.testing.assert_array_equal(got[key], want[key], err_msg=key)
    if bands == 3:  # another vector width (16 lanes by default) gives the same costs
        narrow = TrinocularSad(H, W, w, dmin, nd, ratio, bands=bands, lanes=8).compute(left, right, top)
        for key in ("k", "s0", "s_m1", "s_p1"):
            np.testing.assert_array_equal(narrow[key], got[key], err_msg=key)
    plain = trinocular_reference(left, right, top, w, dmin, nd, ratio)
    np.testing.assert_array_equal(got["k"], plain["k"])
    assert (got["k"] >= 0).mean() > 0.5 and np.unique(got["k"]).size > 2


@pytest.mark.parametrize("H,W,w,dmin,nd,ratio,bands,size,cap", [(26, 40, 2, 1, 9, 0.5, 2, 5, 31),
                                                                (31, 47, 3, 0, 17, 0.486, 3, 7, 0),
                                                                (20, 60, 1, 5, 20, 0.9, 1, 111, 20)])
def test_prefilter_kernel_equals_prefilter_then_inputs(H, W, w, dmin, nd, ratio, bands, size, cap):
    """run_prefiltered (pre-filter fused with the inputs: Lp, Rs, the packed transposed top image)
    leaves the fields and costs that the reference pre-filter followed by run gives."""
    rng = np.random.default_rng(H + W + cap)
    left = rng.integers(0, 256, (H, W), dtype=np.uint8)
    right = np.clip(np.roll(left, -4, axis=1) + rng.integers(-30, 31, (H, W)), 0, 255).astype(np.uint8)
    top = np.clip(np.roll(left, 2, axis=0) + rng.integers(-30, 31, (H, W)), 0, 255).astype(np.uint8)
    vmax = 2 * cap if cap > 0 else 255
    fused = TrinocularSad(H, W, w, dmin, nd, ratio, bands=bands, max_value=vmax)
    fused.build_prep(size, cap)
    fused.run_prefiltered(left, right, top)
    plain = TrinocularSad(H, W, w, dmin, nd, ratio, bands=bands, max_value=vmax)
    plain.run(*(ref.prefilter(im, size, cap) for im in (left, right, top)))
    for name in ("Lp", "Rs", "Tt", "k_out", "s0", "sm1", "sp1"):
        np.testing.assert_array_equal(getattr(fused, name).to_numpy(), getattr(plain, name).to_numpy(), err_msg=name)


def test_taichi_chain_equals_numpy_chain(rng):
    left, right, top, _ = _stripes(rng, H=40, W=64)
    cfg = StereoConfig(window_half_px=3, min_disparity_px=4, num_disparities=20, spike_area_px=30, trinocular=True)
    fast = StereoMatcher(cfg, baseline_m=0.144, top_offset_m=0.072)
    a = fast.match(left, right, top)
    assert fast._tri is not None  # the Taichi kernel ran
    slow = StereoMatcher(cfg, baseline_m=0.144, top_offset_m=0.072)
    slow._ensure(left.shape)
    slow._tri = None              # the NumPy costs
    b = slow.match(left, right, top)
    np.testing.assert_array_equal(a.code, b.code)
    np.testing.assert_array_equal(a.disparity_px, b.disparity_px)
    assert a.density_pct > 50.0
    from voxwalk.stereo.matcher import removed_counts

    assert a.removed == b.removed == removed_counts(a.code)  # the filter kernel's counts


def test_vertical_rows():
    assert vertical_rows(10, 4, 0.486).tolist() == [5, 5, 6, 6]
    rows, frac = vertical_shift(10, 3, 0.486)
    np.testing.assert_allclose(rows + frac / 16, [4.875, 5.375, 5.8125])


def _stripes(rng, H=90, W=120, d=12, ratio=0.5):
    """Left: random horizontal stripes (no variation along x) + faint noise; right shifted by d, top by d*ratio rows."""
    import cv2

    profile = cv2.GaussianBlur(rng.uniform(0, 255, (H + 40, 1)).astype(np.float32), (1, 0), 1.2).ravel()
    dv = int(round(d * ratio))
    ys = np.arange(H)
    scene = profile[20 + ys][:, None] * np.ones((1, W + 40))
    noise = lambda: rng.normal(0, 1.0, (H, W))  # noqa: E731
    left = scene[:, 20:20 + W] + noise()
    right = scene[:, 20 + d:20 + d + W] + noise()        # right(x - d) = left(x)
    top = profile[20 + ys - dv][:, None] * np.ones((1, W)) + noise()  # top(y + dv) = left(y)
    u8 = lambda a: np.clip(np.rint(a), 0, 255).astype(np.uint8)  # noqa: E731
    return u8(left), u8(right), u8(top), d


def test_horizontal_stripes_need_the_top_camera(rng):
    left, right, top, d = _stripes(rng)
    gt = np.full(left.shape, float(d), dtype=np.float32)
    base = dict(window_half_px=4, min_disparity_px=4, num_disparities=20, spike_area_px=50)
    bino = match(left, right, StereoConfig(**base))
    tri = match(left, right, StereoConfig(**base, trinocular=True), top, baseline_m=0.144, top_offset_m=0.072)
    mb, mt = disparity_metrics(bino.disparity_px, gt), disparity_metrics(tri.disparity_px, gt)
    # the horizontal pair sees no texture along its epipolar lines: its results are filtered away or wrong
    assert mt["density_pct"] > 60.0
    assert mt["density_pct"] > mb["density_pct"] + 40.0
    assert mt["bad_1_pct"] < 5.0  # the few errors: bottom rows, where the top pixel leaves the image
    assert np.isnan(mb["bad_1_pct"]) or mt["bad_1_pct"] <= mb["bad_1_pct"]
