"""Binocular SAD + winner-take-all (eq. 1), same definitions as :mod:`voxwalk.stereo.reference`.

:class:`SadMatcher` holds the fields of one image size and disparity range and builds the
inputs of the SAD kernel (the padded left image, the column-reversed right image; optionally
pre-filtered, :meth:`SadMatcher.build_prep`); the kernel itself is the shared skeleton of
:mod:`voxwalk.stereo.sad_kernel` (row bands, running column and row sums, 8-lane packed
winner-take-all). Fields are allocated once per (image size, w, disparity range) and reused
across frames.
"""

import numpy as np

from ..backend import ensure_taichi
from ..errors import VoxwalkError
from .filters import WtaCosts
from .reference import check_pair
from .sad_kernel import BIG, GRAIN, LANES, SadLayout, kmax_table, sad_kernel

__all__ = ["GRAIN", "LANES", "SadMatcher"]


class SadMatcher:
    """SAD + WTA for one image size and disparity range; call :meth:`compute` per frame."""

    def __init__(self, height_px: int, width_px: int, window_half_px: int, min_disparity_px: int,
                 num_disparities: int, bands: int | None = None):
        import os

        ti = ensure_taichi()
        H, W, w, dmin, nd = int(height_px), int(width_px), int(window_half_px), int(min_disparity_px), int(num_disparities)
        if H < 1 or W < 1:
            raise VoxwalkError(f"image size: expected at least 1x1 pixels, got {W}x{H}")
        if dmin < 0 or nd < 2:
            raise VoxwalkError(f"disparity range: expected min >= 0 and at least 2 disparities, got min {dmin}, {nd}")
        if dmin >= W:
            raise VoxwalkError(f"disparity range: the smallest disparity {dmin} px does not fit a {W} px wide image")
        NB = int(bands or os.cpu_count() or 1)
        NB = max(1, min(NB, H))
        layout = SadLayout(H, W, w, dmin, nd, NB)
        V, KB, bits = LANES, layout.blocks, layout.bits
        if (2 * w + 1) ** 2 * 255 * (1 << bits) >= BIG:
            raise VoxwalkError(f"window_half_px {w} with {nd} disparities: the packed SAD would overflow 32 bits")
        self.shape = (H, W)
        self.params = dict(w=w, dmin=dmin, nd=nd, bands=NB)
        P, XS, U0 = layout.pad_rows, layout.sum_columns, layout.u0
        self._P, self._XS, self._U0, self._V, self._KB = P, XS, U0, V, KB
        f = ti.field
        self.Lp = f(ti.i32, shape=(H + 2 * P, XS))
        self.Lraw = f(ti.u8, shape=(H, W))
        self.Rraw = f(ti.u8, shape=(H, W))
        # right image, column-reversed and edge-clamped: Rs[row, u] = R(row, U0 - dmin - u)
        self.Rs = ti.field(ti.u8, shape=(H + 2 * P, layout.right_columns))
        self.cs = ti.Vector.field(V, ti.i32, shape=(NB, XS, KB))
        # padded by 4 vectors (128 B) so that the bands never write the same cache line
        self.Srow = ti.Vector.field(V, ti.i32, shape=(NB, KB + 4))
        self.kidx = ti.Vector.field(V, ti.i32, shape=KB)
        self.k_out = f(ti.i32, shape=(H, W))
        self.s0 = f(ti.i32, shape=(H, W))
        self.sm1 = f(ti.i32, shape=(H, W))
        self.sp1 = f(ti.i32, shape=(H, W))
        self.kmax = f(ti.i32, shape=(H, W))
        ki = np.arange(KB * V, dtype=np.int64).reshape(KB, V)
        ki[ki >= nd] = BIG
        self.kidx.from_numpy(ki.astype(np.int32))
        self._kmax = kmax_table(layout)
        self.kmax.from_numpy(self._kmax)
        self._shift_kernel = self._build_shift(ti, H, W, w, dmin, P, U0)
        sad = sad_kernel(layout)
        # the vertical pair's buffers are not read: any fields stand in for them
        args = (self.Lp, self.Rs, self.cs, self.Srow, self.kidx, self.k_out, self.s0, self.sm1, self.sp1,
                self.Lp, self.cs, self.Srow, self.Srow, self.kidx, self.kidx, self.kidx)
        self._sad_kernel = lambda: sad(*args)

    def _build_shift(self, ti, H, W, w, dmin, P, U0):
        Lp, Rs, Lraw, Rraw = self.Lp, self.Rs, self.Lraw, self.Rraw

        @ti.kernel
        def build_shift():
            # padded left image and the reversed right image, edge-clamped
            for yp, xi in Lp:
                Lp[yp, xi] = ti.cast(Lraw[ti.min(ti.max(yp - P, 0), H - 1), ti.min(ti.max(xi - w - 1, 0), W - 1)], ti.i32)
            for yp, u in Rs:
                yy = ti.min(ti.max(yp - P, 0), H - 1)
                Rs[yp, u] = Rraw[yy, ti.min(ti.max(U0 - dmin - u, 0), W - 1)]

        return build_shift

    def build_prep(self, prefilter_size_px: int, prefilter_cap: int) -> None:
        """Compile :meth:`run_prepared`'s kernel: pre-filter + the padded SAD inputs in one pass.

        Same definition as :func:`reference.prefilter` in exact integers: rint(I - S/N) =
        floor((2 (N I - S) + N) / 2N) (no ties since N is odd), S = the window sum given by the
        caller (OpenCV's integer box filter, SIMD). Each row is written straight into the padded
        left image and the reversed right image (edge-replicated), rows spread over the threads.
        """
        ti = ensure_taichi()
        H, W = self.shape
        w, dmin = self.params["w"], self.params["dmin"]
        P, XS, U0 = self._P, self._XS, self._U0
        RW = self.Rs.shape[1]
        rp = int(prefilter_size_px) // 2
        Np = (2 * rp + 1) ** 2
        cap = int(prefilter_cap)
        Lp, Rs = self.Lp, self.Rs
        G = 4  # iterations per row: Taichi's CPU range-for runs on one thread below ~1024 iterations

        @ti.func
        def pre(v, s):
            out = v
            if ti.static(cap > 0):
                # floor division of a number made positive (+ 2N * 256): a plain truncating one
                out = ti.min(ti.max(ti.raw_div(2 * (v * Np - s) + Np + 2 * Np * 256, 2 * Np) - 256, -cap), cap) + cap
            return out

        @ti.kernel
        def prep(lim: ti.types.ndarray(dtype=ti.u8, ndim=2), rim: ti.types.ndarray(dtype=ti.u8, ndim=2),
                 lsum: ti.types.ndarray(dtype=ti.i32, ndim=2), rsum: ti.types.ndarray(dtype=ti.i32, ndim=2)):
            for t in range(H * G):
                if t % G == 0:
                    y = t // G
                    lo = y + P
                    hi = y + P
                    if y == 0:
                        lo = 0
                    if y == H - 1:
                        hi = H + 2 * P - 1
                    for yp in range(lo, hi + 1):
                        for xi in range(XS):
                            x = ti.min(ti.max(xi - w - 1, 0), W - 1)
                            Lp[yp, xi] = pre(ti.cast(lim[y, x], ti.i32), lsum[y, x])
                        for u in range(RW):
                            x = ti.min(ti.max(U0 - dmin - u, 0), W - 1)
                            Rs[yp, u] = ti.cast(pre(ti.cast(rim[y, x], ti.i32), rsum[y, x]), ti.u8)

        self._prep_kernel = prep
        self._prep_size = (2 * rp + 1, cap)

    def run_prepared(self, left: np.ndarray, right: np.ndarray, pool=None) -> None:
        """Pre-filter and match from the raw images (see :meth:`build_prep`); results in the fields.

        ``pool``: an executor; the right image's window sums are then computed beside the left's.
        """
        import cv2

        check_pair(left, right)
        if left.shape != self.shape:
            raise VoxwalkError(f"left image: expected {self.shape[1]}x{self.shape[0]} (this matcher's size), "
                               f"got {left.shape[1]}x{left.shape[0]}")
        n, cap = self._prep_size
        left, right = np.ascontiguousarray(left), np.ascontiguousarray(right)
        if cap > 0:
            box = lambda im: cv2.boxFilter(im, cv2.CV_32S, (n, n), normalize=False,  # noqa: E731
                                           borderType=cv2.BORDER_REPLICATE)
            job = pool.submit(box, right) if pool is not None else None
            ls = box(left)
            rs = job.result() if job is not None else box(right)
        else:
            ls = rs = np.zeros(self.shape, dtype=np.int32)
        self._prep_kernel(left, right, ls, rs)
        self._sad_kernel()

    def upload(self, left: np.ndarray, right: np.ndarray) -> None:
        check_pair(left, right)
        if left.shape != self.shape:
            raise VoxwalkError(f"left image: expected {self.shape[1]}x{self.shape[0]} (this matcher's size), "
                               f"got {left.shape[1]}x{left.shape[0]}")
        self.Lraw.from_numpy(np.ascontiguousarray(left))
        self.Rraw.from_numpy(np.ascontiguousarray(right))

    def compute(self, left: np.ndarray, right: np.ndarray) -> dict[str, np.ndarray]:
        """k (-1 = border), s0, s_m1, s_p1 (int32 (H, W)), as :func:`reference.match_costs` (plus kmax)."""
        self.upload(left, right)
        self._shift_kernel()
        self._sad_kernel()
        return {"k": self.k_out.to_numpy(), "s0": self.s0.to_numpy(), "s_m1": self.sm1.to_numpy(),
                "s_p1": self.sp1.to_numpy(), "kmax": self._kmax.copy()}

    @property
    def costs(self) -> WtaCosts:
        """The last match's winner-take-all costs (this matcher's fields) for :class:`PostFilter`."""
        return WtaCosts(self.k_out, self.s0, self.sm1, self.sp1, self.kmax, self.params["dmin"])

    def run(self, left: np.ndarray, right: np.ndarray) -> None:
        """Match and leave the result in the fields (:attr:`costs`) for :class:`PostFilter`."""
        self.upload(left, right)
        self._shift_kernel()
        self._sad_kernel()
