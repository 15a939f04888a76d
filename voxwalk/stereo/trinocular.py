"""Trinocular matching: the top camera (above the left one) adds a vertical pair.

For the depth hypothesis of horizontal disparity d the top image shows the point
``d_v = d * Bv / B`` rows *lower*; ``d_v`` is generally fractional, so the top image is
interpolated linearly between rows (weights quantised to 1/16, which keeps every cost an exact
integer). The two pairs' SAD are summed per hypothesis::

    S(x, y, d) = 16 * S_h(x, y, d) + S_v16(x, y, d_v)      (S_v16: SAD against 16 x the interpolated top)

(``32 * S_h`` where the top pixel falls below the top image), so edges parallel to the horizontal epipolar lines, invisible to the horizontal pair, still give
a sharp minimum through the vertical pair. Costs are computed one hypothesis at a time with a
running winner-take-all (memory: a few images); the filters are shared with the binocular
matcher, the minimum-SAD threshold scaled to two windows and the factor 16 (:data:`SCALE`).
"""

import numpy as np

from ..backend import ensure_taichi
from ..errors import VoxwalkError
from . import reference as ref
from .filters import WtaCosts
from .sad_inputs import check_size, input_kernel, prefilter_input_kernel, prefilter_size, window_sums
from .sad_kernel import LANES, SCALE, SadLayout, kmax_table, packed_bits, sad_kernel


def vertical_shift(dmin: int, nd: int, ratio: float) -> tuple[np.ndarray, np.ndarray]:
    """(whole rows, sixteenths) of the top camera's vertical disparity for each hypothesis."""
    dv16 = np.rint((dmin + np.arange(nd)) * float(ratio) * SCALE).astype(np.int64)
    return dv16 // SCALE, dv16 % SCALE


def vertical_rows(dmin: int, nd: int, ratio: float) -> np.ndarray:
    """Vertical disparity [rows, rounded] of the top camera for each horizontal disparity hypothesis."""
    return np.rint((dmin + np.arange(nd)) * float(ratio)).astype(np.int64)


def streaming_wta(cost, nd: int, shape: tuple[int, int]) -> dict:
    """WTA over hypotheses k = 0..nd-1 where ``cost(k)`` gives an (H, W) int64 image (``BIG`` = invalid).

    Same output and tie rule as :func:`reference.wta`, without holding the volume.
    """
    best_s = np.full(shape, ref.BIG, dtype=np.int64)
    best_k = np.full(shape, -1, dtype=np.int64)
    sm1 = np.full(shape, -1, dtype=np.int64)
    sp1 = np.full(shape, -1, dtype=np.int64)
    kmax = np.full(shape, -1, dtype=np.int64)
    prev = None
    for k in range(nd):
        s = cost(k)
        valid = s < ref.BIG
        kmax[valid] = k
        nxt = valid & (best_k == k - 1) & (best_k >= 0)
        sp1[nxt] = s[nxt]
        better = valid & (s < best_s)
        best_s[better] = s[better]
        best_k[better] = k
        sm1[better] = prev[better] if prev is not None else -1
        sp1[better] = -1
        prev = s
    s0 = np.where(best_k >= 0, best_s, -1)
    return {"k": best_k, "s0": s0, "s_m1": sm1, "s_p1": sp1, "kmax": kmax}


def _padded(left, right, top, w, dmax, dv_max):
    lp = np.pad(left, w, mode="edge").astype(np.int64)
    rp = np.pad(right, ((w, w), (w + dmax, w)), mode="edge").astype(np.int64)
    tp = np.pad(top, ((w, w + dv_max + 1), (w, w)), mode="edge").astype(np.int64)
    return lp, rp, tp


def trinocular_costs(left, right, top, w: int, dmin: int, nd: int, ratio: float) -> dict:
    """k, s0, s_m1, s_p1, kmax of the summed costs (see the module doc; costs in 1/16 grey levels).

    ``ratio`` = Bv / B (top offset over the horizontal baseline). A hypothesis is valid where the
    right pixel is inside the image (d <= x); where the top pixel is not (y + d_v > H - 1) the
    horizontal cost counts twice instead.
    """
    import cv2

    ref.check_pair(left, right)
    ref.check_pair(left, top, ("left", "top"))
    H, W = left.shape
    rows, frac = vertical_shift(dmin, nd, ratio)
    dmax = dmin + nd - 1
    dv_max = int(rows.max(initial=0))
    lp = np.pad(left, w, mode="edge")
    rp = np.pad(right, ((w, w), (w + dmax, w)), mode="edge")
    tp = np.pad(top, ((w, w + dv_max + 1), (w, w)), mode="edge").astype(np.int16)
    l16 = lp.astype(np.int16) * SCALE
    n = 2 * w + 1
    # box sums in float32 are exact below 2^24; larger windows use float64
    depth = cv2.CV_32F if n * n * 2 * SCALE * 255 < (1 << 24) else cv2.CV_64F
    ftype = np.float32 if depth == cv2.CV_32F else np.float64
    xs = np.arange(W)[None, :]
    ys = np.arange(H)[:, None]

    def box(img):
        return cv2.boxFilter(img.astype(ftype), depth, (n, n), normalize=False, anchor=(w, w),
                             borderType=cv2.BORDER_CONSTANT)[w:-w, w:-w]

    def cost(k: int) -> np.ndarray:
        d = dmin + k
        r0, a = int(rows[k]), int(frac[k])
        sh = box(cv2.absdiff(lp, rp[:, dmax - d: dmax - d + W + 2 * w]))
        t16 = (SCALE - a) * tp[r0: r0 + H + 2 * w, :] + a * tp[r0 + 1: r0 + 1 + H + 2 * w, :]
        sv = box(cv2.absdiff(l16, t16))
        top_in = ys * SCALE + rows[k] * SCALE + frac[k] <= (H - 1) * SCALE
        s = np.where(top_in, SCALE * sh + sv, 2 * SCALE * sh)
        return np.where(xs >= d, np.rint(s).astype(np.int64), ref.BIG)

    return streaming_wta(cost, nd, (H, W))


def trinocular_reference(left, right, top, w: int, dmin: int, nd: int, ratio: float) -> dict:
    """Plain reference: the full int64 cost volume with exact cumulative-sum box sums, then :func:`reference.wta`."""
    H, W = left.shape
    rows, frac = vertical_shift(dmin, nd, ratio)
    dmax = dmin + nd - 1
    lp, rp, tp = _padded(left, right, top, w, dmax, int(rows.max(initial=0)))
    vol = np.empty((nd, H, W), dtype=np.int64)
    for k in range(nd):
        d = dmin + k
        r0, a = int(rows[k]), int(frac[k])
        t16 = (SCALE - a) * tp[r0: r0 + H + 2 * w, :] + a * tp[r0 + 1: r0 + 1 + H + 2 * w, :]
        ad = SCALE * np.abs(lp - rp[:, dmax - d: dmax - d + W + 2 * w]) + np.abs(SCALE * lp - t16)
        vol[k] = ref.box_sum(ad, w)
        out = np.arange(H) * SCALE + rows[k] * SCALE + frac[k] > (H - 1) * SCALE
        vol[k][out, :] = ref.box_sum(2 * SCALE * np.abs(lp - rp[:, dmax - d: dmax - d + W + 2 * w]), w)[out, :]
        vol[k][:, np.arange(W) < d] = ref.BIG
    return ref.wta(vol, dmin)


class TrinocularSad:
    """Taichi kernel of :func:`trinocular_costs` (same costs, same WTA, exact integers) for one image size.

    The SAD kernel of :mod:`voxwalk.stereo.sad_kernel` with the vertical pair: row bands matched
    in parallel, column sums updated per row by the entering and leaving rows, a horizontal
    running sum per pixel, 16 hypotheses per int32 vector, winner-take-all as a vector ``min`` over
    ``(S << bits) | k``. Two column sums per hypothesis (horizontal pair ``S_h``, vertical pair
    ``S_v16``); the top image is stored transposed so that the lanes' rows ``y + d_v(k)`` of one
    column are close together, each entry holding two consecutive rows (one load per lane for the
    interpolation). Results stay in the fields (:attr:`costs`, for
    :class:`~voxwalk.stereo.filters.PostFilter`); :meth:`compute` returns them as arrays.
    ``max_value`` bounds the image values (255, or 2 x the pre-filter cap): the kernel refuses
    sizes whose packed costs would not fit 31 bits (:meth:`fits`).
    """

    def __init__(self, height_px: int, width_px: int, window_half_px: int, min_disparity_px: int,
                 num_disparities: int, ratio: float, bands: int | None = None, max_value: int = 255,
                 lanes: int = LANES):
        import os

        ti = ensure_taichi()
        H, W, w, dmin, nd = int(height_px), int(width_px), int(window_half_px), int(min_disparity_px), int(num_disparities)
        if not self.fits(w, nd, max_value, int(lanes)):
            raise VoxwalkError(f"window_half_px {w} with {nd} disparities: the packed trinocular SAD would overflow 32 bits")
        if dmin >= W or nd < 2:
            raise VoxwalkError(f"disparity range: min {dmin} px, {nd} disparities does not fit a {W} px wide image")
        NB = max(1, min(int(bands or os.cpu_count() or 1), H))
        layout = SadLayout(H, W, w, dmin, nd, NB, vertical=True, lanes=int(lanes))
        V, KB = layout.lanes, layout.blocks
        rows, frac = vertical_shift(dmin, nd, ratio)
        dv16 = rows * SCALE + frac
        dvmax = int(rows.max(initial=0))
        P, XS = layout.pad_rows, layout.sum_columns
        TR = H + 2 * P + dvmax + 2
        self.shape = (H, W)
        self.params = dict(w=w, dmin=dmin, nd=nd, bands=NB, ratio=float(ratio))
        f = ti.field
        self.Lp = f(ti.i32, shape=(H + 2 * P, XS))
        self.Rs = f(ti.u8, shape=(H + 2 * P, layout.right_columns))
        self.Tt = f(ti.i32, shape=(XS, TR))            # transposed top image, rows edge-clamped
        self.csh, self.csv = (ti.Vector.field(V, ti.i32, shape=(NB, XS, KB)) for _ in range(2))
        self.Sh, self.Sv, self.Sc = (ti.Vector.field(V, ti.i32, shape=(NB, KB + 4)) for _ in range(3))
        self.kvec, self.r0v, self.av, self.dv16v = (ti.Vector.field(V, ti.i32, shape=KB) for _ in range(4))
        self.k_out, self.s0, self.sm1, self.sp1, self.kmax = (f(ti.i32, shape=(H, W)) for _ in range(5))
        pad = lambda a: np.concatenate([a, np.zeros(KB * V - nd, dtype=np.int64)]).reshape(KB, V).astype(np.int32)  # noqa: E731
        self.kvec.from_numpy(np.arange(KB * V, dtype=np.int32).reshape(KB, V))
        self.r0v.from_numpy(pad(rows))
        self.av.from_numpy(pad(frac))
        self.dv16v.from_numpy(pad(dv16))
        self._kmax = kmax_table(layout)
        self.kmax.from_numpy(self._kmax)
        self._layout, self._top_rows = layout, TR
        inputs = input_kernel(layout)
        self._build_kernel = lambda left, right, top: inputs(self.Lp, self.Rs, self.Tt, left, right, top)
        sad = sad_kernel(layout)
        args = (self.Lp, self.Rs, self.csh, self.Sh, self.kvec, self.k_out, self.s0, self.sm1, self.sp1,
                self.Tt, self.csv, self.Sv, self.Sc, self.r0v, self.av, self.dv16v)
        self._sad_kernel = lambda: sad(*args)

    @staticmethod
    def fits(window_half_px: int, num_disparities: int, max_value: int = 255, lanes: int = LANES) -> bool:
        """Whether the packed costs (S << bits) | k fit a signed 32-bit integer."""
        s_max = 2 * SCALE * (2 * window_half_px + 1) ** 2 * int(max_value)
        return s_max < (1 << (31 - packed_bits(num_disparities, lanes)))

    @property
    def costs(self) -> WtaCosts:
        """The last match's winner-take-all costs (this matcher's fields, in 1/16 grey levels of
        two windows) for :class:`~voxwalk.stereo.filters.PostFilter`."""
        return WtaCosts(self.k_out, self.s0, self.sm1, self.sp1, self.kmax, self.params["dmin"], pairs=2 * SCALE)

    def run(self, left: np.ndarray, right: np.ndarray, top: np.ndarray) -> None:
        """Match; the results stay in the fields (:attr:`costs`)."""
        ref.check_pair(left, right)
        ref.check_pair(left, top, ("left", "top"))
        check_size(left, self.shape)
        self._build_kernel(*(np.ascontiguousarray(a) for a in (left, right, top)))
        self._sad_kernel()

    def build_prep(self, prefilter_size_px: int, prefilter_cap: int) -> None:
        """Compile :meth:`run_prefiltered`'s kernel: the pre-filter and the SAD kernel's three
        inputs in one pass (:func:`~voxwalk.stereo.sad_inputs.prefilter_input_kernel`)."""
        self._prep_size = prefilter_size(prefilter_size_px, prefilter_cap)
        prep = prefilter_input_kernel(self._layout, *self._prep_size, self._top_rows)
        self._prep_kernel = lambda *arrays: prep(self.Lp, self.Rs, self.Tt, *arrays)

    def run_prefiltered(self, left: np.ndarray, right: np.ndarray, top: np.ndarray, pool=None) -> None:
        """Pre-filter (as :func:`~voxwalk.stereo.filters.prefilter`, see :meth:`build_prep`) and
        match the raw images; the results stay in the fields (:attr:`costs`). ``pool``: an
        executor, for the right and top images' window sums beside the left's."""
        ref.check_pair(left, right)
        ref.check_pair(left, top, ("left", "top"))
        check_size(left, self.shape)
        images = tuple(np.ascontiguousarray(a) for a in (left, right, top))
        self._prep_kernel(*images, *window_sums(images, *self._prep_size, pool))
        self._sad_kernel()

    def compute(self, left: np.ndarray, right: np.ndarray, top: np.ndarray) -> dict:
        """k, s0, s_m1, s_p1, kmax as int32 arrays, as :func:`trinocular_costs`."""
        self.run(left, right, top)
        return {"k": self.k_out.to_numpy(), "s0": self.s0.to_numpy(), "s_m1": self.sm1.to_numpy(),
                "s_p1": self.sp1.to_numpy(), "kmax": self._kmax.copy()}
