"""NumPy reference of the labelling (III-C) and accumulation (III-D) rules.

These functions are the specification the Taichi kernels in :mod:`voxwalk.mapping.kernels` are
tested against. They are written for clarity, not speed (float64, whole-grid temporaries).

Single view (III-C), for every voxel centre ``g_R``:

1. ``g_C = cam_from_world @ g_R``; its depth is ``z = g_C.z`` (OpenCV axes).
2. Project with eq. (3)-(4): ``u = fx x / z + cx``, ``v = fy y / z + cy``; the pixel is the
   nearest pixel centre ``(col, row) = (floor(u + 0.5), floor(v + 0.5))``.
3. Outside the image or behind the camera (``z <= 0``), or outside the depth band: OUT_OF_VIEW.
4. The pixel has a range ``Z`` (finite): OCCUPIED if ``|Z - z| < resolution``, else VACANT if
   ``z < Z`` (the range is farther), else HIDDEN (the range is nearer).
5. The pixel has no range (``inf``): UNKNOWN (or VACANT with ``inf_as_free``, for exact depth
   where ``inf`` means "no surface along this ray"). With a vacancy fill of ``r`` px (not the
   paper's rule, off by default; :func:`vacancy_depth`): VACANT if ``z < F - resolution``, where
   ``F`` is the nearest range among the pixels within ``r`` px (a (2r+1)^2 window) of it, that is
   when the voxel is clear of every surface its neighbouring rays measured; else UNKNOWN. A 2 cm
   voxel covers more than 2 px out to f * 0.02 / 4 m (5.2 m for f = 1047 px), so at r = 2 these
   are rays through the voxel itself: a ray caster (OctoMap) would clear it through them, where the
   centre-pixel rule leaves every voxel whose centre falls on a 1 px line of removed matches
   (the competitive filter's lines on a slanted floor) unknown in every view from about the same
   place.

Accumulation (III-D) of one view code ``c`` into a voxel (label ``l``, counters ``o``, ``v``):

* ``c = OCCUPIED``: ``l = OBSERVED``, ``o += 1``;  ``c = VACANT``: ``l = OBSERVED``, ``v += 1``;
* ``c = HIDDEN``: ``l = HIDDEN`` unless ``l`` is OBSERVED or UNKNOWN;
* ``c = UNKNOWN``: ``l = UNKNOWN`` unless ``l`` is OBSERVED;
* ``c = OUT_OF_VIEW``: nothing changes.

Saturation: a counter holds at most :data:`CNT_MAX`. When an increment would pass it, both
counters are first halved (``c = (c + 1) // 2``), which keeps p = o / (o + v) (eq. 5) to within
one part in 8192, then the increment is applied.
"""

from __future__ import annotations

import numpy as np

from ..errors import VoxwalkError
from ..geometry import invert
from .grid import GridSpec, Label

CNT_BITS = 14
CNT_MAX = (1 << CNT_BITS) - 1  # 16383: the packed state holds a 4-bit label and two 14-bit counters


def check_view_inputs(spec: GridSpec, depth_m: np.ndarray, K: np.ndarray, world_from_cam: np.ndarray,
                      expected_hw: tuple[int, int] | None = None, name: str = "depth") -> tuple:
    """Validate one view's inputs; returns (depth float32 (H, W), K float64 (3, 3), T float64 (4, 4)).

    ``depth_m``: (H, W) z-depth [m], finite > 0 or +inf (no range); NaN, -inf and values <= 0 are
    refused.
    """
    d = np.asarray(depth_m)
    if d.ndim != 2:
        raise VoxwalkError(f"{name}: expected a (H, W) depth image, got shape {d.shape}")
    if expected_hw is not None and d.shape != tuple(expected_hw):
        raise VoxwalkError(f"{name}: expected a {expected_hw[1]}x{expected_hw[0]} depth image "
                           f"(W x H), got {d.shape[1]}x{d.shape[0]}")
    d = d.astype(np.float32, copy=False)
    nan = int(np.count_nonzero(np.isnan(d)))
    if nan:
        raise VoxwalkError(f"{name}: {nan} NaN pixels; expected a finite z-depth [m] or inf (no range)")
    bad = int(np.count_nonzero(~(d > 0)))
    if bad:
        raise VoxwalkError(f"{name}: {bad} pixels <= 0 or -inf; expected a positive z-depth [m] or inf (no range)")
    K = np.asarray(K, dtype=np.float64)
    if K.shape != (3, 3) or not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0:
        raise VoxwalkError(f"{name}: K: expected a finite 3x3 intrinsic matrix with fx, fy > 0, got {K.tolist()}")
    T = np.asarray(world_from_cam, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise VoxwalkError(f"{name}: world_from_cam: expected a finite 4x4 transform, got shape {T.shape}")
    R = T[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-5) or np.linalg.det(R) < 0:
        raise VoxwalkError(f"{name}: world_from_cam: expected a rigid transform (orthonormal rotation)")
    return d, K, T


def voxel_camera_coords(spec: GridSpec, K: np.ndarray, world_from_cam: np.ndarray):
    """(z, col, row) of every voxel centre, each (nx, ny, nz): camera depth [m] and nearest pixel."""
    T = invert(world_from_cam)
    R, t = T[:3, :3], T[:3, 3]
    ax = [spec.axis_centers(a) for a in range(3)]
    X, Y, Z = np.meshgrid(*ax, indexing="ij")
    xc = R[0, 0] * X + R[0, 1] * Y + R[0, 2] * Z + t[0]
    yc = R[1, 0] * X + R[1, 1] * Y + R[1, 2] * Z + t[1]
    zc = R[2, 0] * X + R[2, 1] * Y + R[2, 2] * Z + t[2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = K[0, 0] * xc / zc + K[0, 2]
        v = K[1, 1] * yc / zc + K[1, 2]
    col = np.floor(u + 0.5)
    row = np.floor(v + 0.5)
    return zc, col, row


def vacancy_depth(depth_m: np.ndarray, fill_px: int) -> np.ndarray:
    """float32 (H, W): the nearest finite depth among the pixels within ``fill_px`` px (a square
    window, clipped at the image border) of each pixel; 0 where none has a range (nothing is
    cleared there). Rule 5 of the module docstring."""
    d = np.asarray(depth_m, np.float32)
    r = int(fill_px)
    fin = np.where(np.isfinite(d), d, np.float32(np.inf))
    p = np.pad(fin, r, constant_values=np.inf)
    h, w = d.shape
    out = np.full((h, w), np.inf, np.float32)
    for dy in range(2 * r + 1):
        for dx in range(2 * r + 1):
            out = np.minimum(out, p[dy:dy + h, dx:dx + w])
    return np.where(np.isfinite(out), out, np.float32(0.0)).astype(np.float32)


def view_labels(spec: GridSpec, depth_m: np.ndarray, K: np.ndarray, world_from_cam: np.ndarray,
                band_m: tuple[float, float] = (0.0, np.inf), inf_as_free: bool = False,
                vacancy_fill_px: int = 0) -> np.ndarray:
    """Single-view labels (III-C), uint8 (nx, ny, nz) of :class:`Label` values; ``vacancy_fill_px``
    > 0: rule 5's vacancy fill for pixels without range (0: the paper's rule)."""
    d, K, T = check_view_inputs(spec, depth_m, K, world_from_cam)
    h, w = d.shape
    zc, col, row = voxel_camera_coords(spec, K, T)
    inview = (zc > 0) & (zc >= band_m[0]) & (zc <= band_m[1])
    with np.errstate(invalid="ignore"):
        inview &= (col >= 0) & (col < w) & (row >= 0) & (row < h)
    labels = np.full(spec.shape, Label.OUT_OF_VIEW, np.uint8)
    ci = np.where(inview, col, 0).astype(np.int64)
    ri = np.where(inview, row, 0).astype(np.int64)
    Zr = d[ri, ci].astype(np.float64)
    has = np.isfinite(Zr)
    occ = inview & has & (np.abs(Zr - zc) < spec.resolution_m)
    vac = inview & has & ~occ & (zc < Zr)
    hid = inview & has & ~occ & ~vac
    unk = inview & ~has
    labels[occ] = Label.OCCUPIED
    labels[vac] = Label.VACANT
    labels[hid] = Label.HIDDEN
    labels[unk] = Label.VACANT if inf_as_free else Label.UNKNOWN
    if vacancy_fill_px > 0 and not inf_as_free:
        F = vacancy_depth(d, vacancy_fill_px)[ri, ci].astype(np.float64)
        labels[unk & (zc < F - spec.resolution_m)] = Label.VACANT
    return labels


def _saturating_increment(mine: np.ndarray, other: np.ndarray, mask: np.ndarray) -> None:
    full = mask & (mine >= CNT_MAX)
    if np.any(full):
        mine[full] = (mine[full].astype(np.int64) + 1) // 2
        other[full] = (other[full].astype(np.int64) + 1) // 2
    mine[mask] += 1


def accumulate(labels: np.ndarray, cnt_o: np.ndarray, cnt_v: np.ndarray, view: np.ndarray) -> None:
    """Apply one view's codes (output of :func:`view_labels`) to an accumulated map, in place."""
    if not (labels.shape == cnt_o.shape == cnt_v.shape == view.shape):
        raise VoxwalkError(f"accumulate: expected equal shapes, got {labels.shape}, {cnt_o.shape}, "
                           f"{cnt_v.shape}, {view.shape}")
    occ = view == Label.OCCUPIED
    vac = view == Label.VACANT
    hid = (view == Label.HIDDEN) & (labels != Label.OBSERVED) & (labels != Label.UNKNOWN)
    unk = (view == Label.UNKNOWN) & (labels != Label.OBSERVED)
    _saturating_increment(cnt_o, cnt_v, occ)
    _saturating_increment(cnt_v, cnt_o, vac)
    labels[occ | vac] = Label.OBSERVED
    labels[hid] = Label.HIDDEN
    labels[unk] = Label.UNKNOWN


class ReferenceAccumulator:
    """The accumulator of :class:`voxwalk.mapping.kernels.MapAccumulator` in plain NumPy."""

    def __init__(self, spec: GridSpec, band_m=(0.0, np.inf), inf_as_free: bool = False, vacancy_fill_px: int = 0):
        self.spec = spec
        self.band_m = band_m
        self.inf_as_free = inf_as_free
        self.vacancy_fill_px = vacancy_fill_px
        self.labels = np.zeros(spec.shape, np.uint8)
        self.cnt_o = np.zeros(spec.shape, np.uint16)
        self.cnt_v = np.zeros(spec.shape, np.uint16)

    def integrate(self, depth_m, K, world_from_cam) -> None:
        view = view_labels(self.spec, depth_m, K, world_from_cam, self.band_m, self.inf_as_free, self.vacancy_fill_px)
        accumulate(self.labels, self.cnt_o, self.cnt_v, view)
