"""Taichi kernels against the NumPy reference (seeded scenes, hand-made rule tables)."""

import numpy as np
import pytest
import taichi as ti

from voxwalk.errors import VoxwalkError
from voxwalk.geometry import camera_pose, intrinsics, look_at
from voxwalk.mapping import reference as R
from voxwalk.mapping.config import MapConfig
from voxwalk.mapping.grid import GridMap, GridSpec, Label
from voxwalk.mapping.kernels import (MapAccumulator, _OOV, _accumulate_one, _column_range, _view_code, pack_state,
                                     unpack_state)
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
    # a 20 m x 20 m x 2 m map at 2 cm fits the default cap (checked, not allocated)
    from voxwalk.mapping.config import state_bytes

    big = MapConfig(bounds_min_m=(-10, -10, 0), bounds_max_m=(10, 10, 2), resolution_m=0.02).grid_spec()
    assert big.shape == (1001, 1001, 101) and 380 < state_bytes(big) / 2**20 < MapConfig().max_memory_mb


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


# -- the frustum window: a grid much larger than the view ------------------------------------------

_BIG = GridSpec.from_bounds((-3.0, -3.0, 0.0), (3.0, 3.0, 1.5), 0.05)  # 121 x 121 x 31, 6 m x 6 m


def _big_scene():
    rng = np.random.default_rng(21)
    boxes = []
    for _ in range(14):
        c = (rng.uniform(-3.2, 3.2), rng.uniform(-3.2, 3.2), rng.uniform(0.1, 1.2))
        boxes.append(SimpleBox(c, tuple(rng.uniform(0.1, 0.7, 3)), rot_z(rng.uniform(-np.pi, np.pi))))
    return boxes


def _big_poses(rng, n):
    """Seeded views of _BIG: random yaw / pitch / roll from inside and outside the grid, plus
    cameras at the grid's edges looking along them, outwards (nothing in view) and inwards."""
    poses = []
    for _ in range(n):
        eye = np.array([rng.uniform(-4.0, 4.0), rng.uniform(-4.0, 4.0), rng.uniform(0.2, 2.2)])
        poses.append(camera_pose(eye, rng.uniform(-np.pi, np.pi), rng.uniform(-0.7, 0.9), rng.uniform(-0.3, 0.3)))
    poses += [camera_pose(np.array([3.0, 0.5, 1.0]), 0.0, 0.1),                # at the +x edge, looking out
              camera_pose(np.array([-3.5, 2.9, 1.2]), 0.0, 0.2),               # outside, along the +y edge
              camera_pose(np.array([2.9, -3.4, 0.8]), np.pi / 2, -0.3),        # outside, along the +x edge, up
              camera_pose(np.array([0.0, 0.0, 1.2]), np.radians(45.0), 1.2),   # centre, steep down, diagonal
              camera_pose(np.array([-2.9, -2.9, 1.0]), np.pi, 0.0),            # corner, looking out
              camera_pose(np.array([0.0, -5.0, 3.0]), np.pi / 2, 0.5)]         # above and outside, looking in
    return poses


@pytest.mark.parametrize("band,inf_free", [((0.5, 2.0), False), ((0.0, np.inf), False), ((1.0, 3.0), True)])
def test_frustum_window_bit_identical_to_full_grid_seeded(band, inf_free):
    """The windowed update equals the every-column update bit for bit, view after view, and the
    window holds only a small part of a grid much larger than the view."""
    rng = np.random.default_rng(5)
    W, H = 80, 60
    K = intrinsics(W, H, np.radians(45.0))
    cfg = _cfg(_BIG, band_min_m=band[0], band_max_m=None if np.isinf(band[1]) else band[1], inf_as_free=inf_free)
    win = MapAccumulator(_BIG, cfg)
    full = MapAccumulator(_BIG, cfg, frustum_window=False)
    boxes = _big_scene()
    cols, touched, empty = [], 0, 0
    for n, T in enumerate(_big_poses(rng, 24)):
        d = render_depth(K, W, H, T, boxes)
        d[rng.random(d.shape) < 0.03] = np.inf
        before = win.packed()
        win.integrate(d, K, T)
        full.integrate(d, K, T)
        got = win.packed()
        np.testing.assert_array_equal(got, full.packed(), err_msg=f"view {n}")
        np.testing.assert_array_equal(win.label_view(d, K, T), full.label_view(d, K, T), err_msg=f"view {n}")
        changed = got != before
        if win.last_window is None:
            empty += 1
            assert not np.any(changed)
            continue
        i0, i1, j0, j1 = win.last_window
        assert not np.any(np.delete(changed, np.s_[i0:i1], axis=0))  # nothing changes outside it
        assert not np.any(np.delete(changed[i0:i1], np.s_[j0:j1], axis=1))
        touched += bool(np.any(changed))
        cols.append((i1 - i0) * (j1 - j0) / (_BIG.shape[0] * _BIG.shape[1]))
    assert win.num_frames == full.num_frames == 30
    assert empty >= 2 and touched >= 15  # the outward views see nothing, most others do
    if np.isfinite(band[1]):
        assert np.median(cols) < 0.2
    i0, i1, j0, j1 = win.seen_window
    seen = win.packed()
    assert not np.any(np.delete(seen, np.s_[i0:i1], axis=0)) and not np.any(np.delete(seen[i0:i1], np.s_[j0:j1], axis=1))


@ti.kernel
def _pre_window_kernel(state: ti.template(), depth: ti.template(), A: ti.types.matrix(3, 3, ti.f32),
                       b: ti.types.vector(3, ti.f32), fx: ti.f32, fy: ti.f32, cx: ti.f32, cy: ti.f32,
                       res: ti.f32, zmin: ti.f32, zmax: ti.f32, inf_free: ti.i32):
    """The accumulation kernel as it was before the frustum window (every column), verbatim."""
    h, w = depth.shape
    fw = ti.cast(w, ti.f32)
    fh = ti.cast(h, ti.f32)
    step = ti.Vector([A[0, 2], A[1, 2], A[2, 2]])
    for i, j in ti.ndrange(state.shape[0], state.shape[1]):
        p0 = A @ ti.Vector([ti.cast(i, ti.f32), ti.cast(j, ti.f32), 0.0]) + b
        k0, k1 = _column_range(p0, step, state.shape[2], fw, fh, fx, fy, cx, cy, zmin, zmax)
        for k in range(k0, k1 + 1):
            p = p0 + ti.cast(k, ti.f32) * step
            code = _view_code(depth, p, fw, fh, fx, fy, cx, cy, res, zmin, zmax, inf_free, depth, False)
            if code != _OOV:
                state[i, j, k] = _accumulate_one(state[i, j, k], code)


def test_frustum_window_bit_identical_to_pre_window_kernel():
    """The windowed kernel against the every-column kernel it replaced (verbatim above): the same
    bits on the seeded large-grid views; where a voxel's depth is within float32 rounding of a band
    limit (band limits placed at voxels' float32 depths, 120 views), LLVM's fast math may round
    the two compiled loops differently, and only such voxels may differ."""
    from voxwalk.geometry import invert
    from voxwalk.mapping.kernels import accumulate_kernel, view_window

    rng = np.random.default_rng(5)
    W, H = 80, 60
    K = intrinsics(W, H, np.radians(45.0))
    boxes = _big_scene()
    poses = _big_poses(rng, 24)
    for band, inf_free in (((0.5, 2.0), False), ((0.0, np.inf), True)):
        cfg = _cfg(_BIG, band_min_m=band[0], band_max_m=None if np.isinf(band[1]) else band[1], inf_as_free=inf_free)
        acc = MapAccumulator(_BIG, cfg)
        old = ti.field(ti.u32, shape=_BIG.shape)
        for T in poses:
            d = render_depth(K, W, H, T, boxes)
            d[rng.random(d.shape) < 0.03] = np.inf
            acc.integrate(d, K, T)
            _pre_window_kernel(old, acc.depth, *acc._prepare(d, K, T, "depth"))
        np.testing.assert_array_equal(acc.packed(), old.to_numpy(), err_msg=f"band {band}")
    # ties: band limits at the float32 depth of random voxels
    acc = MapAccumulator(_BIG, _cfg(_BIG))
    old = ti.field(ti.u32, shape=_BIG.shape)
    d = np.full((H, W), 10.0, np.float32)
    tie_views = differing = 0
    for _ in range(120):
        eye = np.array([rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(0.2, 1.4)])
        T = camera_pose(eye, rng.uniform(-np.pi, np.pi), rng.uniform(-0.7, 0.9), rng.uniform(-0.3, 0.3))
        args = list(acc._prepare(d, K, T, "depth"))
        cw = invert(T)
        a = (cw[:3, :3] * _BIG.resolution_m).astype(np.float32)
        b = (cw[:3, :3] @ np.asarray(_BIG.origin_m) + cw[:3, 3]).astype(np.float32)
        q = np.stack([rng.integers(0, n, 200) for n in _BIG.shape], axis=1).astype(np.float32)
        z = np.sort((q @ a[2] + b[2]).astype(np.float32))
        z = z[z > 0.3]
        if len(z) < 2:
            continue
        args[7], args[8] = float(z[0]), float(z[-1])  # zmin, zmax
        win = view_window(_BIG, K, T, d.shape, (args[7], args[8]))
        if win is None:
            continue
        acc.reset()
        old.fill(0)
        accumulate_kernel(acc.state, acc.depth, *args, win[0], win[1] - win[0], win[2], win[3] - win[2])
        _pre_window_kernel(old, acc.depth, *args)
        diff = np.argwhere(acc.packed() != old.to_numpy())
        tie_views += 1
        if len(diff):
            differing += len(diff)
            zc = R.voxel_camera_coords(_BIG, K, T)[0][tuple(diff.T)]
            near = np.minimum(np.abs(zc - args[7]), np.abs(zc - args[8]))
            assert np.all(near < 2e-6), f"voxels off the band-limit ties differ: {near.max():.2e} m"
    assert tie_views >= 100 and differing <= 10


def test_frustum_window_matches_reference_large_grid():
    """Seeded accumulation on the large grid, yawed / pitched / edge views, against the NumPy
    reference (float32 ties excepted, as in test_accumulation_matches_reference_seeded)."""
    rng = np.random.default_rng(13)
    W, H = 80, 60
    K = intrinsics(W, H, np.radians(45.0))
    band = (0.3, 2.5)
    acc = MapAccumulator(_BIG, _cfg(_BIG, band_min_m=band[0], band_max_m=band[1]))
    ref = R.ReferenceAccumulator(_BIG, band_m=band)
    boxes = _big_scene()
    amb_any = np.zeros(_BIG.shape, bool)
    for T in _big_poses(rng, 6):
        d = render_depth(K, W, H, T, boxes)
        d = np.where(np.isfinite(d), d + rng.normal(0, 0.02, d.shape).astype(np.float32), d)
        d[rng.random(d.shape) < 0.05] = np.inf
        amb_any |= _ambiguous(_BIG, d, K, T, band)[1]
        acc.integrate(d, K, T)
        ref.integrate(d, K, T)
    gm = acc.to_gridmap()
    for name, got, want in (("labels", gm.labels, ref.labels), ("cnt_o", gm.cnt_occupied, ref.cnt_o),
                            ("cnt_v", gm.cnt_vacant, ref.cnt_v)):
        mism = got != want
        assert not np.any(mism & ~amb_any), f"{name}: {np.count_nonzero(mism & ~amb_any)} unexplained"
    counts = np.bincount(ref.labels.ravel(), minlength=6)
    assert counts[Label.OBSERVED] > 1000 and counts[Label.HIDDEN] > 0 and counts[Label.UNKNOWN] > 0
    assert counts[Label.OUT_OF_VIEW] > 0.5 * _BIG.num_voxels  # the views see a small part of the grid


def test_view_window_holds_every_in_view_voxel_and_is_tight():
    """view_window against the reference's in-view voxels (float64): a superset, at most a few
    voxels wider than their bounding box; None for the cameras looking out of the grid (a band from 0
    leaves the camera's own corner of columns). (A view
    that grazes the grid within the one-voxel margin may get a window with nothing in it.)"""
    from voxwalk.mapping.kernels import view_window

    rng = np.random.default_rng(17)
    W, H = 64, 48
    nothing = 0
    for vfov, band in ((40.0, (0.5, 2.0)), (70.0, (0.0, np.inf)), (25.0, (2.0, 2.3))):
        K = intrinsics(W, H, np.radians(vfov))
        poses = _big_poses(rng, 12)
        for n, T in enumerate(poses):
            inview = R.view_labels(_BIG, np.full((H, W), np.inf, np.float32), K, T, band) != Label.OUT_OF_VIEW
            win = view_window(_BIG, K, T, (H, W), band)
            cols = np.argwhere(inview.any(axis=2))
            if n in (12, 16) and len(cols) == 0:  # at the +x edge / a corner, looking out (wide lenses see the corner)
                assert win is None or (band[0] == 0 and (win[1] - win[0]) * (win[3] - win[2]) <= 36), (vfov, n, win)
                nothing += 1
            if len(cols) == 0:
                continue
            assert win is not None, (vfov, n)
            lo, hi = cols.min(axis=0), cols.max(axis=0) + 1
            assert win[0] <= lo[0] and win[1] >= hi[0] and win[2] <= lo[1] and win[3] >= hi[1], (vfov, n, win)
            slack = max(lo[0] - win[0], win[1] - hi[0], lo[1] - win[2], win[3] - hi[1])
            assert slack <= 8, (vfov, n, win, lo, hi)
    assert nothing >= 4


def test_to_gridmap_window_and_grid_window():
    rng = np.random.default_rng(2)
    spec = GridSpec((1.0, -2.0, 0.5), 0.05, (9, 7, 4))
    lab = rng.integers(0, 6, spec.shape).astype(np.uint8)
    o = rng.integers(0, R.CNT_MAX + 1, spec.shape).astype(np.uint16)
    v = rng.integers(0, R.CNT_MAX + 1, spec.shape).astype(np.uint16)
    acc = MapAccumulator(spec, _cfg(spec, p_thd=0.3))
    acc.set_map(GridMap(spec, lab, o, v))
    assert acc.seen_window == (0, 9, 0, 7)
    full = acc.to_gridmap()
    assert full.spec == spec and full.p_thd == 0.3
    np.testing.assert_array_equal(full.labels, lab)
    np.testing.assert_array_equal(full.cnt_occupied, o)
    np.testing.assert_array_equal(full.cnt_vacant, v)
    np.testing.assert_array_equal(acc.packed(), pack_state(lab, o, v))
    sub = acc.to_gridmap(window=(2, 5, 1, 7))
    assert sub.spec.shape == (3, 6, 4)
    np.testing.assert_allclose(sub.spec.origin_m, (1.1, -1.95, 0.5))
    np.testing.assert_allclose(sub.spec.axis_centers(0), spec.axis_centers(0)[2:5])
    np.testing.assert_array_equal(sub.labels, lab[2:5, 1:7])
    np.testing.assert_array_equal(sub.cnt_occupied, o[2:5, 1:7])
    np.testing.assert_array_equal(sub.cnt_vacant, v[2:5, 1:7])
    for bad in ((0, 10, 0, 7), (3, 3, 0, 7), (-1, 2, 0, 1), (0, 2, 0), (0.5, 2, 0, 1)):
        with pytest.raises(VoxwalkError, match="window"):
            acc.to_gridmap(window=bad)
    # world rectangle -> column window: centres x 1.10..1.20, y -1.95..-1.70
    assert spec.window_of((1.08, -1.96), (1.2, -1.7)) == (2, 5, 1, 7)
    assert spec.window_of((-5, -5), (5, 5)) == (0, 9, 0, 7)
    assert spec.window_of((3.0, 0.0), (4.0, 1.0)) is None
    acc.reset()
    assert acc.seen_window is None
