"""Taichi SAD + winner-take-all kernel (eq. 1), same definitions as :mod:`voxwalk.stereo.reference`.

Layout (chosen from measurements on a 2-core CPU, see docs/stereo.md): the image is cut into
``bands`` horizontal bands matched in parallel; inside a band the rows are processed in order
with running sums, the way the paper's recursive correlation (Kagami et al.) and StereoBM do:

* ``cs[band, x', k]`` = column sums of |L - R| over the 2w+1 rows of the window, updated per row
  by adding the entering row and subtracting the leaving one (cost independent of w);
* ``S[k]`` = the horizontal running sum of ``cs`` over 2w+1 columns, updated per pixel;
* winner-take-all as a vector ``min`` over ``(S << bits) | k`` (one packed integer gives both
  the minimum and its index, smallest k on ties), so the inner loops are plain vector ops.

Disparities are the lanes of 8-wide int32 vectors. The right image is stored column-reversed
(uint8, edge-clamped) so that the 8 lanes ``R(x - d .. x - d - 7)`` of any pixel are 8 consecutive
bytes (measured: as fast as 8 pre-shifted aligned copies, and 8x less memory). Fields are allocated once per (image size, w, disparity range) in a
:class:`SadMatcher` and reused across frames.
"""


import numpy as np

from ..backend import ensure_taichi
from ..errors import VoxwalkError
from .filters import WtaCosts
from .reference import check_pair

LANES = 8
GRAIN = 512  # iterations per band in the parallel loop (see the sad kernel)
_BIG = 1 << 30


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
        V = LANES
        KB = (nd + V - 1) // V
        bits = max(1, int(np.ceil(np.log2(KB * V))))
        if (2 * w + 1) ** 2 * 255 * (1 << bits) >= _BIG:
            raise VoxwalkError(f"window_half_px {w} with {nd} disparities: the packed SAD would overflow 32 bits")
        NB = int(bands or os.cpu_count() or 1)
        NB = max(1, min(NB, H))
        self.shape = (H, W)
        self.params = dict(w=w, dmin=dmin, nd=nd, bands=NB)
        P = w + 1                      # row padding above and below
        XS = W + 2 * w + 1             # column sums for x' = -w-1 .. W+w-1, index x' + w + 1
        U0 = W - 1 + w                 # u = U0 - x' + k : index into the reversed right image
        UB = (U0 + w + 1 + KB * V) // V + 2
        self._P, self._XS, self._U0, self._UB, self._V, self._KB = P, XS, U0, UB, V, KB
        f = ti.field
        self.Lp = f(ti.i32, shape=(H + 2 * P, XS))
        self.Lraw = f(ti.u8, shape=(H, W))
        self.Rraw = f(ti.u8, shape=(H, W))
        # right image, column-reversed and edge-clamped: Rs[row, u] = R(row, U0 - dmin - u)
        self.Rs = ti.field(ti.u8, shape=(H + 2 * P, UB * V + 2 * V))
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
        ki[ki >= nd] = _BIG
        self.kidx.from_numpy(ki.astype(np.int32))
        kmax = np.minimum(nd - 1, np.arange(W) - dmin)
        self._kmax = np.broadcast_to(np.where(kmax >= 0, kmax, -1), (H, W)).astype(np.int32)
        self.kmax.from_numpy(self._kmax)
        self._build(ti, H, W, w, dmin, nd, NB, P, XS, U0, V, KB, bits)

    def _build(self, ti, H, W, w, dmin, nd, NB, P, XS, U0, V, KB, bits):
        Lp, Rs, cs, Srow, kidx = self.Lp, self.Rs, self.cs, self.Srow, self.kidx
        k_out, s0, sm1, sp1 = self.k_out, self.s0, self.sm1, self.sp1
        mask = (1 << bits) - 1

        Lraw, Rraw = self.Lraw, self.Rraw

        @ti.kernel
        def build_shift():
            # padded left image and the 8 shifted copies of the reversed right image, edge-clamped
            for yp, xi in Lp:
                Lp[yp, xi] = ti.cast(Lraw[ti.min(ti.max(yp - P, 0), H - 1), ti.min(ti.max(xi - w - 1, 0), W - 1)], ti.i32)
            for yp, u in Rs:
                yy = ti.min(ti.max(yp - P, 0), H - 1)
                Rs[yp, u] = Rraw[yy, ti.min(ti.max(U0 - dmin - u, 0), W - 1)]

        @ti.func
        def rvec(yp, u):
            return ti.Vector([ti.cast(Rs[yp, u + j], ti.i32) for j in ti.static(range(V))])

        @ti.func
        def step(b, y, y0, x, xn, kb, ya, yr, u0, la, lr):
            # column x+w enters (updated for this row), column x-w-1 leaves; returns (S << bits) | k
            cn = cs[b, xn, kb]
            if y > y0:
                cn = cn + ti.abs(la - rvec(ya, u0 + kb * V)) - ti.abs(lr - rvec(yr, u0 + kb * V))
                cs[b, xn, kb] = cn
            sv = Srow[b, kb] + cn - cs[b, x, kb]
            Srow[b, kb] = sv
            return (sv << bits) + kidx[kb]

        @ti.func
        def ad(yp, xi, kb):
            # |L(row, x') - R(row, x' - dmin - kb*V - j)|, lanes j; xi = x' + w + 1
            u0 = U0 - (xi - w - 1)
            return ti.abs(Lp[yp, xi] - rvec(yp, u0 + kb * V))

        # NB: no `+=` on fields in these kernels: Taichi turns it into an atomic add that it does
        # not always demote inside this loop nest (measured 20x slower); plain stores instead.
        @ti.kernel
        def sad():
            # Taichi's CPU range-for uses one thread below ~1024 iterations (measured with per-thread
            # CPU ticks): spread the bands over GRAIN iterations each so that they run in parallel.
            ti.loop_config(block_dim=1)
            for t in range(NB * GRAIN):
                if t % GRAIN == 0:
                    b = t // GRAIN
                    y0 = b * H // NB
                    y1 = (b + 1) * H // NB
                    for xi in range(XS):
                        for kb in range(KB):
                            acc = ti.Vector.zero(ti.i32, V)
                            for yy in range(y0 - w, y0 + w + 1):
                                acc += ad(yy + P, xi, kb)
                            cs[b, xi, kb] = acc
                    for y in range(y0, y1):
                        ya = y + w + P
                        yr = y - w - 1 + P
                        # columns x' = -w-1 .. w-1 enter this row's first window
                        for xi in range(2 * w + 1):
                            if y > y0:
                                u0 = U0 - (xi - w - 1)
                                la = Lp[ya, xi]
                                lr = Lp[yr, xi]
                                for kb in range(KB):
                                    cs[b, xi, kb] = cs[b, xi, kb] + ti.abs(la - rvec(ya, u0 + kb * V)) \
                                        - ti.abs(lr - rvec(yr, u0 + kb * V))
                        for kb in range(KB):
                            acc = ti.Vector.zero(ti.i32, V)
                            for xi in range(2 * w + 1):
                                acc += cs[b, xi, kb]
                            Srow[b, kb] = acc
                        for x in range(W):
                            lim = x - dmin
                            xn = x + 2 * w + 1          # column x + w enters the window
                            u0 = U0 - (xn - w - 1)
                            la = Lp[ya, xn]
                            lr = Lp[yr, xn]
                            mv = ti.Vector([_BIG] * V, dt=ti.i32)
                            # two copies of the disparity loop: the branch-free one vectorises (the lane
                            # mask for candidates outside the right image costs ~2x where it is needed)
                            if lim >= KB * V - 1:
                                for kb in range(KB):
                                    mv = ti.min(mv, step(b, y, y0, x, xn, kb, ya, yr, u0, la, lr))
                            else:
                                for kb in range(KB):
                                    pk = step(b, y, y0, x, xn, kb, ya, yr, u0, la, lr)
                                    for j in ti.static(range(V)):
                                        if kb * V + j > lim:
                                            pk[j] = _BIG
                                    mv = ti.min(mv, pk)
                            m = mv[0]
                            for j in ti.static(range(1, V)):
                                m = ti.min(m, mv[j])
                            k = m & mask
                            a = -1
                            c = -1
                            if lim < 0:
                                k = -1
                                m = -1 << bits
                            else:
                                # neighbours of the minimum: Srow now holds S(x, y, k) for every k
                                kmax = ti.min(nd - 1, lim)
                                if k >= 1:
                                    a = Srow[b, (k - 1) // V][(k - 1) % V]
                                if k + 1 <= kmax:
                                    c = Srow[b, (k + 1) // V][(k + 1) % V]
                            k_out[y, x] = k
                            s0[y, x] = m >> bits
                            sm1[y, x] = a
                            sp1[y, x] = c

        self._shift_kernel = build_shift
        self._sad_kernel = sad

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
