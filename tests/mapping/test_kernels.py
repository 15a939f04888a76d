"""Taichi kernels against the NumPy reference (seeded scenes, hand-made rule tables)."""

import numpy as np
import pytest
import taichi as ti

from voxwalk.errors import VoxwalkError
from voxwalk.geometry import camera_pose, intrinsics, look_at
from voxwalk.mapping import reference as R
from voxwalk.mapping.config import MapConfig
from voxwalk.mapping.grid import GridMap, GridSpec, Label
from voxwalk.mapping.kernels import MapAccumulator, _accumulate_one, pack_state, unpack_state
from voxwalk.mapping.synthetic import SimpleBox, render_depth
from voxwalk.geometry import rot_z

from .test_reference import table_arrays


def _cfg(spec, **kw):
    lo = spec.origin_m
    hi = tuple(spec.bounds_max_m)
    return MapConfig(bounds_min_m=lo, bounds_max_m=hi, resolution_m=spec.resolution_m, render=False, **kw)


def _random_scene(rng, n=4):
    boxes = []
    for _ in range(n):
        c = (rng.uniform(1.5, 3.5), rng.uniform(-0.8, 0.8), rng.uniform(0.2, 1.0))
        s = tuple(rng.uniform(0.1, 0.6, 3))
        boxes.append(SimpleBox(c, s, rot_z(rng.uniform(-np.pi, np.pi))))
    return boxes


def _ambiguous(spec, d, K, T, band=(0.0, np.inf), eps=2e-5):
    """Voxels whose reference label changes under a tiny camera shift: float32 ties."""
    base = R.view_labels(spec, d, K, T, band)
    amb = np.zeros(spec.shape, bool)
    for axis in range(3):
        for sgn in (-1, 1):
            Tp = T.copy()
            Tp[:3, 3] += sgn * eps * T[:3, axis]
            amb |= R.view_labels(spec, d, K, Tp, band) != base
    return base, amb


def test_label_view_matches_reference_seeded():
    rng = np.random.default_rng(7)
    W, H = 80, 60
    K = intrinsics(W, H, np.radians(45.0))
    spec = GridSpec.from_bounds((1.0, -1.0, 0.0), (3.9, 1.0, 1.4), 0.05)
    acc = MapAccumulator(spec, _cfg(spec))
    total_mismatch = 0
    for trial in range(4):
        boxes = _random_scene(rng)
        eye = np.array([rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(0.8, 1.5)])
        T = look_at(eye, np.array([2.5, rng.uniform(-0.3, 0.3), 0.5]))
        d = render_depth(K, W, H, T, boxes)
        d[rng.random(d.shape) < 0.05] = np.inf  # holes: Unknown
        ref, amb = _ambiguous(spec, d, K, T)
        got = acc.label_view(d, K, T)
        mism = got != ref
        assert not np.any(mism & ~amb), f"trial {trial}: {np.count_nonzero(mism & ~amb)} unexplained mismatches"
        total_mismatch += np.count_nonzero(mism)
        assert len(np.unique(ref)) == 5  # every label occurs
    assert total_mismatch < 1e-4 * 4 * spec.num_voxels
    # inf as a free ray, and a depth band, on the last view
    acc2 = MapAccumulator(spec, _cfg(spec, inf_as_free=True, band_min_m=1.5, band_max_m=3.0))
    ref2 = R.view_labels(spec, d, K, T, band_m=(1.5, 3.0), inf_as_free=True)
    got2 = acc2.label_view(d, K, T)
    assert np.count_nonzero(got2 != ref2) < 1e-4 * spec.num_voxels
    assert not np.any(ref2 == Label.UNKNOWN) and np.any(ref2 == Label.OUT_OF_VIEW)


def test_accumulate_one_rule_table():
    lab, code, want, o0, v0, want_o, want_v = table_arrays()
    packed = pack_state(lab, o0, v0)
    n = len(lab)
    s_in = ti.field(ti.u32, n)
    c_in = ti.field(ti.i32, n)
    s_in.from_numpy(packed)
    c_in.from_numpy(code.astype(np.int32))

    @ti.kernel
    def apply():
        for i in s_in:
            s_in[i] = _accumulate_one(s_in[i], c_in[i])

    apply()
    got_l, got_o, got_v = unpack_state(s_in.to_numpy())
    np.testing.assert_array_equal(got_l, want)
    np.testing.assert_array_equal(got_o, want_o)
    np.testing.assert_array_equal(got_v, want_v)


def test_accumulation_matches_reference_seeded():
    rng = np.random.default_rng(11)
    W, H = 80, 60
    K = intrinsics(W, H, np.radians(45.0))
    spec = GridSpec.from_bounds((-1.0, -1.0, 0.0), (1.0, 1.0, 1.4), 0.05)
    boxes = [SimpleBox((0.0, 0.0, 0.5), (0.4, 0.3, 1.0), rot_z(0.3)), SimpleBox((0.5, 0.5, 0.2), (0.2, 0.2, 0.4))]
    band = (0.5, 3.2)
    cfg = _cfg(spec, band_min_m=band[0], band_max_m=band[1])
    acc = MapAccumulator(spec, cfg)
    ref = R.ReferenceAccumulator(spec, band_m=band)
    amb_any = np.zeros(spec.shape, bool)
    for a in np.radians(np.arange(0, 360, 30)):
        eye = np.array([3.0 * np.cos(a), 3.0 * np.sin(a), 1.0 + 0.3 * rng.random()])
        T = look_at(eye, np.array([0.0, 0.0, 0.5]))
        d = render_depth(K, W, H, T, boxes)
        d = np.where(np.isfinite(d), d + rng.normal(0, 0.02, d.shape).astype(np.float32), d)  # noisy range
        d[rng.random(d.shape) < 0.05] = np.inf
        amb_any |= _ambiguous(spec, d, K, T, band)[1]
        acc.integrate(d, K, T)
        ref.integrate(d, K, T)
    gm = acc.to_gridmap()
    for name, got, want in (("labels", gm.labels, ref.labels), ("cnt_o", gm.cnt_occupied, ref.cnt_o),
                            ("cnt_v", gm.cnt_vacant, ref.cnt_v)):
        mism = got != want
        assert not np.any(mism & ~amb_any), f"{name}: {np.count_nonzero(mism & ~amb_any)} unexplained"
    assert np.count_nonzero(gm.labels != ref.labels) < 1e-3 * spec.num_voxels
    counts = np.bincount(ref.labels.ravel(), minlength=6)
    assert counts[Label.OBSERVED] > 0 and counts[Label.HIDDEN] > 0 and counts[Label.UNKNOWN] > 0
    assert acc.num_frames == 12


def test_kernel_saturation_matches_reference(small_cam):
    K, W, H, T = small_cam
    spec = GridSpec.from_bounds((2.0, -0.2, 0.9), (3.0, 0.2, 1.1), 0.1)
    acc = MapAccumulator(spec, _cfg(spec))
    lab = np.full(spec.shape, Label.OBSERVED, np.uint8)
    o = np.full(spec.shape, R.CNT_MAX, np.uint16)
    v = np.full(spec.shape, R.CNT_MAX - 1, np.uint16)
    acc.set_map(GridMap(spec, lab, o, v))
    d = np.full((H, W), 2.525, np.float32)  # voxels at x = 2.5, 2.6 occupied; 2.0..2.4 vacant
    for _ in range(3):
        acc.integrate(d, K, T)
        R.accumulate(lab, o, v, R.view_labels(spec, d, K, T))
    gm = acc.to_gridmap()
    np.testing.assert_array_equal(gm.cnt_occupied, o)
    np.testing.assert_array_equal(gm.cnt_vacant, v)
    p = gm.probability()
    assert np.all(np.abs(p - 0.5) < 1e-3)  # the 50 % ratio survives saturation
    assert gm.cnt_occupied.max() <= R.CNT_MAX


def test_memory_cap_refused_before_allocation():
    cfg = MapConfig(bounds_min_m=(0, 0, 0), bounds_max_m=(100, 100, 10), resolution_m=0.01, max_memory_mb=512)
    with pytest.raises(VoxwalkError, match="over max_memory_mb"):
        cfg.grid_spec()
    spec = GridSpec.from_bounds((0, 0, 0), (100, 100, 10), 0.01)  # 1e11 voxels: would need 400 GB
    with pytest.raises(VoxwalkError, match="over max_memory_mb"):
        MapAccumulator(spec, MapConfig(render=False))


def test_wrong_size_and_nan_refused(small_cam):
    K, W, H, T = small_cam
    spec = GridSpec.from_bounds((2.0, -0.2, 0.9), (3.0, 0.2, 1.1), 0.1)
    acc = MapAccumulator(spec, _cfg(spec))
    acc.integrate(np.full((H, W), 3.0, np.float32), K, T)
    before = acc.packed().copy()
    with pytest.raises(VoxwalkError, match="expected a 64x48 depth image"):
        acc.integrate(np.full((H + 1, W), 3.0, np.float32), K, T)
    d = np.full((H, W), 3.0, np.float32)
    d[0, 0] = np.nan
    with pytest.raises(VoxwalkError, match="NaN"):
        acc.integrate(d, K, T)
    np.testing.assert_array_equal(acc.packed(), before)  # refused frames change nothing
    assert acc.num_frames == 1


def test_pack_roundtrip_and_gridmap_io(tmp_path):
    rng = np.random.default_rng(3)
    shape = (5, 4, 3)
    lab = rng.integers(0, 6, shape).astype(np.uint8)
    o = rng.integers(0, R.CNT_MAX + 1, shape).astype(np.uint16)
    v = rng.integers(0, R.CNT_MAX + 1, shape).astype(np.uint16)
    l2, o2, v2 = unpack_state(pack_state(lab, o, v))
    np.testing.assert_array_equal(l2, lab)
    np.testing.assert_array_equal(o2, o)
    np.testing.assert_array_equal(v2, v)
    spec = GridSpec((1.0, -2.0, 0.5), 0.05, shape)
    gm = GridMap(spec, lab, o, v, 0.3)
    gm.save(tmp_path / "m.npz")
    back = GridMap.load(tmp_path / "m.npz")
    assert back.spec == spec and back.p_thd == 0.3
    np.testing.assert_array_equal(back.labels, lab)
    np.testing.assert_array_equal(back.cnt_occupied, o)
    with pytest.raises(VoxwalkError, match="<= 16383"):
        pack_state(lab, np.full(shape, R.CNT_MAX + 1, np.uint16), v)
