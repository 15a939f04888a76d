"""Taichi kernels of single-view labelling (III-C) and accumulation (III-D).

The rules are those of :mod:`voxwalk.mapping.reference` (the NumPy specification these kernels
are tested against). The accumulated map lives in one ``uint32`` field, 4 bytes per voxel as in
the paper: bits 0-3 the :class:`~voxwalk.mapping.grid.Label`, bits 4-17 CNT_o, bits 18-31 CNT_v
(14-bit counters that saturate by halving both, see :data:`~voxwalk.mapping.reference.CNT_MAX`).

Coordinates are computed in float32: the camera coordinates of voxel ``(i, j, k)`` are
``A @ (i, j, k) + b`` with ``A = R_cam_from_world * resolution`` and
``b = cam_from_world @ origin`` prepared in float64 on the host.
"""

# no "from __future__ import annotations": Taichi reads the kernels' annotations at definition

import numpy as np
import taichi as ti

from ..backend import ensure_taichi
from ..errors import VoxwalkError
from ..geometry import invert
from .config import MapConfig, STATE_BYTES_PER_VOXEL, check_memory
from .grid import GridMap, GridSpec, Label
from .reference import CNT_BITS, CNT_MAX, check_view_inputs

_OOV = int(Label.OUT_OF_VIEW)
_UNK = int(Label.UNKNOWN)
_HID = int(Label.HIDDEN)
_VAC = int(Label.VACANT)
_OCC = int(Label.OCCUPIED)
_OBS = int(Label.OBSERVED)
_CMASK = CNT_MAX
_VSHIFT = 4 + CNT_BITS
_BIG = 3.0e38  # depth at or above this is "no range" (inf)


@ti.func
def _view_code(depth, p, fw, fh, fx, fy, cx, cy, res, zmin, zmax, inf_free, fill, use_fill: ti.template()):
    """Eq. (3)-(4) and the III-C rule for one voxel at camera coordinates ``p`` [m]; ``use_fill``:
    a pixel without range clears the voxel when it is clear of ``fill`` (the vacancy depth of
    :func:`voxwalk.mapping.reference.vacancy_depth`, 0 where none) by a voxel."""
    code = _OOV
    z = p[2]
    if z > 0.0 and z >= zmin and z <= zmax:
        iz = 1.0 / z
        col = ti.floor(fx * p[0] * iz + cx + 0.5)
        row = ti.floor(fy * p[1] * iz + cy + 0.5)
        if col >= 0.0 and col < fw and row >= 0.0 and row < fh:
            ri = ti.cast(row, ti.i32)
            ci = ti.cast(col, ti.i32)
            Z = depth[ri, ci]
            if Z >= _BIG:
                code = _VAC if inf_free else _UNK
                if ti.static(use_fill):
                    if not inf_free and z < fill[ri, ci] - res:
                        code = _VAC
            elif ti.abs(Z - z) < res:
                code = _OCC
            elif z < Z:
                code = _VAC
            else:
                code = _HID
    return code


@ti.func
def _accumulate_one(s, code):
    """III-D update of one packed voxel state ``s`` (u32) by a view code; saturating counters."""
    lab = ti.cast(s & ti.u32(15), ti.i32)
    o = (s >> ti.u32(4)) & ti.u32(_CMASK)
    v = s >> ti.u32(_VSHIFT)
    if code == _OCC or code == _VAC:
        lab = _OBS
        if code == _OCC:
            if o >= ti.u32(_CMASK):
                o = (o + ti.u32(1)) >> ti.u32(1)
                v = (v + ti.u32(1)) >> ti.u32(1)
            o += ti.u32(1)
        else:
            if v >= ti.u32(_CMASK):
                o = (o + ti.u32(1)) >> ti.u32(1)
                v = (v + ti.u32(1)) >> ti.u32(1)
            v += ti.u32(1)
    elif code == _HID:
        if lab != _OBS and lab != _UNK:
            lab = _HID
    elif code == _UNK:
        if lab != _OBS:
            lab = _UNK
    return ti.cast(lab, ti.u32) | (o << ti.u32(4)) | (v << ti.u32(_VSHIFT))


@ti.func
def _clip(lo, hi, a, b):
    """Restrict [lo, hi] to the k with a + b k >= 0."""
    if b > 0.0:
        lo = ti.max(lo, -a / b)
    elif b < 0.0:
        hi = ti.min(hi, -a / b)
    elif a < 0.0:
        lo = hi + 1.0  # never true: empty
    return lo, hi


@ti.func
def _column_range(p0, s, nz, fw, fh, fx, fy, cx, cy, zmin, zmax):
    """The k range of column p(k) = p0 + k s that can be in view: every condition of
    :func:`_view_code` (depth band, 0 <= u + 0.5 < W, 0 <= v + 0.5 < H) is linear in k once
    multiplied by z > 0. Widened by one voxel on each side; the per-voxel test still decides."""
    lo = 0.0
    hi = ti.cast(nz - 1, ti.f32)
    zlo = ti.max(zmin, 1e-6)
    lo, hi = _clip(lo, hi, p0[2] - zlo, s[2])
    lo, hi = _clip(lo, hi, zmax - p0[2], -s[2])
    lo, hi = _clip(lo, hi, fx * p0[0] + (cx + 0.5) * p0[2], fx * s[0] + (cx + 0.5) * s[2])
    lo, hi = _clip(lo, hi, (fw - 0.5 - cx) * p0[2] - fx * p0[0], (fw - 0.5 - cx) * s[2] - fx * s[0])
    lo, hi = _clip(lo, hi, fy * p0[1] + (cy + 0.5) * p0[2], fy * s[1] + (cy + 0.5) * s[2])
    lo, hi = _clip(lo, hi, (fh - 0.5 - cy) * p0[2] - fy * p0[1], (fh - 0.5 - cy) * s[2] - fy * s[1])
    k0 = 0
    k1 = -1
    if lo <= hi:
        k0 = ti.max(ti.cast(ti.floor(lo), ti.i32) - 1, 0)
        k1 = ti.min(ti.cast(ti.ceil(hi), ti.i32) + 1, nz - 1)
    return k0, k1


# Both kernels run one thread per (i, j) column of a window (:func:`view_window`) and walk k
# serially, stepping the camera coordinates incrementally (about 3x faster on a CPU than a 3D
# struct-for). The accumulation kernel visits only the part of each column that can be in view
# (:func:`_column_range`), so a narrow depth band or a grid larger than the view costs little.
# The window is a ``ti.ndrange((i0, i1), (j0, j1))`` with the grid indices as loop variables.
# Under Taichi's fast math, LLVM may round the camera coordinates of a differently written loop
# differently in the last bit: written as ``i = i0 + ii``, the kernel moved 4 of 4.5 M voxels of
# the online gates run by one count against the every-column kernel it replaced; as written here
# that run's map is identical, and only voxels within float32 rounding of a band limit can differ
# (test_frustum_window_bit_identical_to_pre_window_kernel). With the window set to the whole grid
# (``frustum_window=False``) the same kernel gives the same bits by construction.

@ti.kernel
def _view_kernel(dst: ti.template(), depth: ti.template(), A: ti.types.matrix(3, 3, ti.f32),
                 b: ti.types.vector(3, ti.f32), fx: ti.f32, fy: ti.f32, cx: ti.f32, cy: ti.f32,
                 res: ti.f32, zmin: ti.f32, zmax: ti.f32, inf_free: ti.i32,
                 i0: ti.i32, ni: ti.i32, j0: ti.i32, nj: ti.i32, fill: ti.template(), use_fill: ti.template(),
                 accumulate: ti.template()):
    """One view over the columns of the window: with ``accumulate`` the III-D update of the packed
    ``dst`` state over each column's in-view range, else the III-C single-view labels of every
    voxel into ``dst`` (u8)."""
    h, w = depth.shape
    fw = ti.cast(w, ti.f32)
    fh = ti.cast(h, ti.f32)
    step = ti.Vector([A[0, 2], A[1, 2], A[2, 2]])
    for i, j in ti.ndrange((i0, i0 + ni), (j0, j0 + nj)):
        p0 = A @ ti.Vector([ti.cast(i, ti.f32), ti.cast(j, ti.f32), 0.0]) + b
        if ti.static(accumulate):
            k0, k1 = _column_range(p0, step, dst.shape[2], fw, fh, fx, fy, cx, cy, zmin, zmax)
            for k in range(k0, k1 + 1):
                p = p0 + ti.cast(k, ti.f32) * step
                code = _view_code(depth, p, fw, fh, fx, fy, cx, cy, res, zmin, zmax, inf_free, fill, use_fill)
                if code != _OOV:
                    dst[i, j, k] = _accumulate_one(dst[i, j, k], code)
        else:
            for k in range(dst.shape[2]):
                p = p0 + ti.cast(k, ti.f32) * step
                dst[i, j, k] = ti.cast(_view_code(depth, p, fw, fh, fx, fy, cx, cy, res, zmin, zmax, inf_free, fill,
                                                  use_fill), ti.u8)


def vacancy_depth_fast(depth_m: np.ndarray, fill_px: int) -> np.ndarray:
    """:func:`voxwalk.mapping.reference.vacancy_depth` through OpenCV's min filter (the same values:
    a minimum is exact)."""
    import cv2

    r = int(fill_px)
    m = cv2.erode(np.ascontiguousarray(depth_m, dtype=np.float32), np.ones((2 * r + 1, 2 * r + 1), np.uint8),
                  borderType=cv2.BORDER_CONSTANT, borderValue=float("inf"))
    m[~np.isfinite(m)] = 0.0
    return m


def accumulate_kernel(state, depth, *args, fill=None) -> None:
    """The III-D update of one view on an explicit column window (``args``: the camera terms of
    :meth:`MapAccumulator._prepare`, then i0, ni, j0, nj), for tests and benchmarks that time or
    compare windows; ``fill``: the vacancy depth field (None: the paper's rule)."""
    _view_kernel(state, depth, *args, depth if fill is None else fill, fill is not None, True)


@ti.kernel
def _set_state_kernel(state: ti.template(), packed: ti.types.ndarray(dtype=ti.u32, ndim=3)):
    for i, j, k in state:
        state[i, j, k] = packed[i, j, k]


@ti.kernel
def _unpack_window_kernel(state: ti.template(), labels: ti.types.ndarray(dtype=ti.u8, ndim=3),
                          cnt_o: ti.types.ndarray(dtype=ti.u16, ndim=3),
                          cnt_v: ti.types.ndarray(dtype=ti.u16, ndim=3), i0: ti.i32, j0: ti.i32):
    """:func:`unpack_state` of the columns [i0, i0 + ni) x [j0, j0 + nj) straight into NumPy arrays
    (one thread per column: 4-5x faster on a CPU than a 3D loop or ``field.to_numpy()``)."""
    for ii, jj in ti.ndrange(labels.shape[0], labels.shape[1]):
        for k in range(labels.shape[2]):
            s = state[i0 + ii, j0 + jj, k]
            labels[ii, jj, k] = ti.cast(s & ti.u32(15), ti.u8)
            cnt_o[ii, jj, k] = ti.cast((s >> ti.u32(4)) & ti.u32(_CMASK), ti.u16)
            cnt_v[ii, jj, k] = ti.cast(s >> ti.u32(_VSHIFT), ti.u16)


@ti.kernel
def _copy_out_kernel(src: ti.template(), out: ti.types.ndarray(ndim=3)):
    """``src.to_numpy()`` into ``out`` (same shape and dtype), one thread per column (faster)."""
    for i, j in ti.ndrange(out.shape[0], out.shape[1]):
        for k in range(out.shape[2]):
            out[i, j, k] = src[i, j, k]


def view_window(spec: GridSpec, K: np.ndarray, world_from_cam: np.ndarray, image_hw: tuple[int, int],
                band_m: tuple[float, float] = (0.0, np.inf), margin_vox: float = 1.0):
    """Column window ``(i0, i1, j0, j1)`` (half-open) holding every voxel one view can reach, or
    None when none can.

    The voxels in view lie in a convex set: the camera's pyramid through the image's outer pixel
    edges (``0 <= u + 0.5 < W``, ``0 <= v + 0.5 < H``, exactly the conditions of the rules), cut by
    the depth band ``band_m[0] <= z <= band_m[1]`` (z > 0) and by the grid's box of voxel centres.
    The camera's planes are pushed out by ``margin_vox`` voxels (far more than the float32 rounding
    of the kernels, so no voxel the kernels see in view is left out), the
    vertices of that polytope are enumerated (every three planes; at most 12 planes) and the
    window is their grid-index bounding box, clipped to the grid. A band without a far limit is
    bounded by the grid itself. Host code, float64, about 0.2 ms.
    """
    K = np.asarray(K, dtype=np.float64)
    h, w = image_hw
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    T = invert(np.asarray(world_from_cam, dtype=np.float64))
    R, t = T[:3, :3], T[:3, 3]
    res = float(spec.resolution_m)
    A = R * res                                  # camera coordinates p = A q + b of grid index q
    b = R @ np.asarray(spec.origin_m, dtype=np.float64) + t
    zmin, zmax = float(band_m[0]), float(band_m[1])
    # half-spaces n . p + c >= 0 in camera coordinates [m]
    cam = [([0.0, 0.0, 1.0], -max(zmin, 0.0)),
           ([fx, 0.0, cx + 0.5], 0.0), ([-fx, 0.0, w - 0.5 - cx], 0.0),
           ([0.0, fy, cy + 0.5], 0.0), ([0.0, -fy, h - 0.5 - cy], 0.0)]
    if np.isfinite(zmax):
        cam.append(([0.0, 0.0, -1.0], zmax))
    G, c = [], []
    for n, c0 in cam:                             # -> (A^T n) . q + (n . b + c0) >= 0, in voxels
        g = A.T @ np.asarray(n)
        G.append(g)
        c.append(float(np.asarray(n) @ b + c0) + margin_vox * float(np.linalg.norm(g)))
    shape = np.asarray(spec.shape)
    for a in range(3):                           # 0 <= q_a <= n_a - 1 (exact: voxel centres)
        e = np.zeros(3)
        e[a] = 1.0
        G += [e, -e]
        c += [0.0, shape[a] - 1.0]
    G, c = np.asarray(G), np.asarray(c)
    tri = np.array([(p, q, r) for p in range(len(G)) for q in range(p + 1, len(G)) for r in range(q + 1, len(G))])
    M = G[tri]                                   # (n, 3, 3)
    ok = np.abs(np.linalg.det(M)) > 1e-9 * np.prod(np.linalg.norm(M, axis=2), axis=1)
    if not np.any(ok):
        return None
    V = np.linalg.solve(M[ok], -c[tri[ok]][..., None])[..., 0]
    scale = np.linalg.norm(G, axis=1) * (1.0 + np.abs(V).max(axis=1, keepdims=True))
    inside = np.all(V @ G.T + c >= -1e-7 * scale, axis=1)
    if not np.any(inside):
        return None
    V = V[inside]
    lo = np.maximum(np.floor(V.min(axis=0)), 0).astype(int)
    hi = np.minimum(np.ceil(V.max(axis=0)), shape - 1).astype(int)
    if np.any(lo > hi):
        return None
    return int(lo[0]), int(hi[0]) + 1, int(lo[1]), int(hi[1]) + 1


def pack_state(labels: np.ndarray, cnt_o: np.ndarray, cnt_v: np.ndarray) -> np.ndarray:
    """(labels, CNT_o, CNT_v) -> uint32 packed state (counters must be <= CNT_MAX)."""
    if cnt_o.max(initial=0) > CNT_MAX or cnt_v.max(initial=0) > CNT_MAX:
        raise VoxwalkError(f"map counters: expected values <= {CNT_MAX} (14 bits)")
    return (labels.astype(np.uint32) | (cnt_o.astype(np.uint32) << 4)
            | (cnt_v.astype(np.uint32) << _VSHIFT))


def unpack_state(packed: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """uint32 packed state -> labels uint8, CNT_o uint16, CNT_v uint16."""
    p = np.asarray(packed, dtype=np.uint32)
    return ((p & 15).astype(np.uint8), ((p >> 4) & CNT_MAX).astype(np.uint16),
            (p >> _VSHIFT).astype(np.uint16))


class MapAccumulator:
    """An accumulated 3D grid map (III-D) in Taichi fields, allocated once.

    ``integrate(depth_m, K, world_from_cam)`` adds one view: ``depth_m`` (H, W) z-depth [m] of the
    camera (inf = no range), ``K`` its 3x3 intrinsics [px], ``world_from_cam`` its 4x4 pose
    (OpenCV camera axes). ``to_gridmap()`` returns the NumPy :class:`GridMap`, of the whole grid
    or of a column window (``to_gridmap(window=(i0, i1, j0, j1))``, e.g. :attr:`seen_window`).
    The image size is fixed by ``image_size=(W, H)`` or by the first frame.

    Each view visits only the voxel columns of :func:`view_window` (frustum x depth band x grid),
    so its cost follows what the camera sees, not the map's area; ``frustum_window=False`` visits
    every column (the same result, bit for bit; kept for tests and benchmarks).
    """

    bytes_per_voxel = STATE_BYTES_PER_VOXEL

    def __init__(self, spec: GridSpec, cfg: MapConfig | None = None, image_size: tuple[int, int] | None = None,
                 frustum_window: bool = True):
        self.cfg = cfg or MapConfig()
        # The spec is authoritative for the grid; cfg gives the rules (band, p_thd, inf_as_free).
        check_memory(spec, self.cfg.max_memory_mb)  # before allocating anything
        ti = ensure_taichi()
        self.spec = spec
        self.state = ti.field(ti.u32, shape=spec.shape)
        self._labels_out = None
        self.depth = None
        self.num_frames = 0
        self.frustum_window = bool(frustum_window)
        #: column window (i0, i1, j0, j1) the last view could reach (None: none; after label_view too)
        self.last_window: tuple[int, int, int, int] | None = None
        #: union of the windows of all views integrated since the start, reset() or set_map()
        #: (set_map: the whole grid); outside it every voxel is OUT_OF_VIEW with zero counters
        self.seen_window: tuple[int, int, int, int] | None = None
        if image_size is not None:
            self._alloc_depth(image_size[1], image_size[0])

    # -- helpers --------------------------------------------------------------------------------
    def _alloc_depth(self, h: int, w: int) -> None:
        ti = ensure_taichi()
        self.depth = ti.field(ti.f32, shape=(h, w))
        use = self.cfg.vacancy_fill_px > 0 and not self.cfg.inf_as_free  # inf_as_free clears them all anyway
        self.fill = ti.field(ti.f32, shape=(h, w)) if use else None

    def _prepare(self, depth_m, K, world_from_cam, name: str):
        hw = None if self.depth is None else self.depth.shape
        d, K, T = check_view_inputs(self.spec, depth_m, K, world_from_cam, expected_hw=hw, name=name)
        if self.depth is None:
            self._alloc_depth(*d.shape)
        self.depth.from_numpy(np.ascontiguousarray(d))
        if self.fill is not None:
            self.fill.from_numpy(vacancy_depth_fast(d, self.cfg.vacancy_fill_px))
        cam_from_world = invert(T)
        R, t = cam_from_world[:3, :3], cam_from_world[:3, 3]
        A = (R * self.spec.resolution_m).astype(np.float32)
        b = (R @ np.asarray(self.spec.origin_m) + t).astype(np.float32)
        zmin, zmax = self.cfg.band_m
        nx, ny, _ = self.spec.shape
        if self.frustum_window:
            self.last_window = view_window(self.spec, K, T, d.shape, (zmin, zmax))
        else:
            self.last_window = (0, nx, 0, ny)
        zmax = min(zmax, 3.0e38)
        return (ti.Matrix(A.tolist()), ti.Vector(b.tolist()), float(K[0, 0]), float(K[1, 1]), float(K[0, 2]),
                float(K[1, 2]), float(self.spec.resolution_m), float(zmin), float(zmax), int(self.cfg.inf_as_free))

    def _fill_args(self) -> tuple:
        """The kernel's (fill field, use it): the depth field stands in when there is no fill."""
        return (self.depth, False) if self.fill is None else (self.fill, True)

    def _window_args(self) -> tuple[int, int, int, int] | None:
        w = self.last_window
        return None if w is None else (w[0], w[1] - w[0], w[2], w[3] - w[2])

    def _check_window(self, window) -> tuple[int, int, int, int]:
        nx, ny, _ = self.spec.shape
        try:
            i0, i1, j0, j1 = (int(v) for v in window)
            ok = 0 <= i0 < i1 <= nx and 0 <= j0 < j1 <= ny and all(int(v) == v for v in window)
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise VoxwalkError(f"to_gridmap window: expected (i0, i1, j0, j1) with 0 <= i0 < i1 <= {nx} and "
                               f"0 <= j0 < j1 <= {ny} (column indices, end excluded), got {window!r}")
        return i0, i1, j0, j1

    # -- API ------------------------------------------------------------------------------------
    def integrate(self, depth_m: np.ndarray, K: np.ndarray, world_from_cam: np.ndarray, name: str = "depth") -> None:
        args = self._prepare(depth_m, K, world_from_cam, name)
        win = self._window_args()
        if win is not None:
            _view_kernel(self.state, self.depth, *args, *win, *self._fill_args(), True)
            w, u = self.last_window, self.seen_window
            self.seen_window = w if u is None else (min(w[0], u[0]), max(w[1], u[1]), min(w[2], u[2]), max(w[3], u[3]))
        self.num_frames += 1

    def label_view(self, depth_m: np.ndarray, K: np.ndarray, world_from_cam: np.ndarray,
                   name: str = "depth") -> np.ndarray:
        """Single-view labels (III-C) of one view, uint8 (nx, ny, nz); the accumulated state is unchanged."""
        args = self._prepare(depth_m, K, world_from_cam, name)
        if self._labels_out is None:
            self._labels_out = ensure_taichi().field(ti.u8, shape=self.spec.shape)
        win = self._window_args()
        if win != (0, self.spec.shape[0], 0, self.spec.shape[1]):
            self._labels_out.fill(_OOV)
        if win is not None:
            _view_kernel(self._labels_out, self.depth, *args, *win, *self._fill_args(), False)
        out = np.empty(self.spec.shape, np.uint8)
        _copy_out_kernel(self._labels_out, out)
        return out

    def sync(self) -> None:
        ensure_taichi().sync()

    def reset(self) -> None:
        self.state.fill(0)
        self.num_frames = 0
        self.seen_window = None

    def set_map(self, gm: GridMap) -> None:
        """Load an existing map's labels and counters (e.g. to continue accumulating)."""
        if tuple(gm.spec.shape) != tuple(self.spec.shape):
            raise VoxwalkError(f"set_map: expected a map of shape {self.spec.shape}, got {gm.spec.shape}")
        _set_state_kernel(self.state, np.ascontiguousarray(pack_state(gm.labels, gm.cnt_occupied, gm.cnt_vacant)))
        self.seen_window = (0, self.spec.shape[0], 0, self.spec.shape[1])

    def packed(self) -> np.ndarray:
        """The uint32 packed state (a new array; a column kernel, faster than ``field.to_numpy()``)."""
        out = np.empty(self.spec.shape, np.uint32)
        _copy_out_kernel(self.state, out)
        return out

    def to_gridmap(self, p_thd: float | None = None, window: tuple[int, int, int, int] | None = None) -> GridMap:
        """The map as NumPy arrays (new arrays, 5 B per voxel: labels, CNT_o, CNT_v).

        ``window=(i0, i1, j0, j1)``: only the columns ``[i0, i1) x [j0, j1)`` (all k), as a
        :class:`GridMap` on :meth:`GridSpec.window` (its origin moved to voxel (i0, j0, 0)), so a
        caller that needs the part of a large map around the robot, or :attr:`seen_window`, does
        not copy the whole grid each view. Unpacked by a Taichi kernel straight into the arrays.
        """
        nx, ny, nz = self.spec.shape
        i0, i1, j0, j1 = (0, nx, 0, ny) if window is None else self._check_window(window)
        sub = (i1 - i0, j1 - j0, nz)
        labels, o, v = np.empty(sub, np.uint8), np.empty(sub, np.uint16), np.empty(sub, np.uint16)
        _unpack_window_kernel(self.state, labels, o, v, i0, j0)
        spec = self.spec if window is None else self.spec.window((i0, i1, j0, j1))
        return GridMap(spec, labels, o, v, self.cfg.p_thd if p_thd is None else p_thd)

    @property
    def memory_bytes(self) -> int:
        n = self.spec.num_voxels * self.bytes_per_voxel
        if self.depth is not None:
            n += self.depth.shape[0] * self.depth.shape[1] * 4
        return n
