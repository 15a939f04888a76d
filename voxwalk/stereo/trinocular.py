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

from . import reference as ref
from .filters import WtaCosts

SCALE = 16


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

    Layout of :class:`~voxwalk.stereo.sad.SadMatcher`: row bands matched in parallel, column sums
    updated per row by the entering and leaving rows, a horizontal running sum per pixel, 8
    hypotheses per int32 vector, winner-take-all as a vector ``min`` over ``(S << bits) | k``.
    Two column sums per hypothesis (horizontal pair ``S_h``, vertical pair ``S_v16``); the top
    image is stored transposed so that the 8 lanes' rows ``y + d_v(k)`` of one column are close
    together. Results stay in the fields ``k_out, s0, sm1, sp1, kmax`` (for
    :class:`~voxwalk.stereo.filters.PostFilter`); :meth:`compute` returns them as arrays.
    ``max_value`` bounds the image values (255, or 2 x the pre-filter cap): the kernel refuses
    sizes whose packed costs would not fit 31 bits (:meth:`fits`).
    """

    def __init__(self, height_px: int, width_px: int, window_half_px: int, min_disparity_px: int,
                 num_disparities: int, ratio: float, bands: int | None = None, max_value: int = 255):
        import os

        from ..backend import ensure_taichi
        from ..errors import VoxwalkError
        from .sad import GRAIN, LANES

        ti = ensure_taichi()
        H, W, w, dmin, nd = int(height_px), int(width_px), int(window_half_px), int(min_disparity_px), int(num_disparities)
        if not self.fits(w, nd, max_value):
            raise VoxwalkError(f"window_half_px {w} with {nd} disparities: the packed trinocular SAD would overflow 32 bits")
        if dmin >= W or nd < 2:
            raise VoxwalkError(f"disparity range: min {dmin} px, {nd} disparities does not fit a {W} px wide image")
        V = LANES
        KB = (nd + V - 1) // V
        bits = self._bits(nd)
        NB = max(1, min(int(bands or os.cpu_count() or 1), H))
        rows, frac = vertical_shift(dmin, nd, ratio)
        dv16 = rows * SCALE + frac
        dvmax = int(rows.max(initial=0))
        P = w + 1
        XS = W + 2 * w + 1
        U0 = W - 1 + w
        UB = (U0 + w + 1 + KB * V) // V + 2
        TR = H + 2 * P + dvmax + 2
        self.shape = (H, W)
        self.params = dict(w=w, dmin=dmin, nd=nd, bands=NB, ratio=float(ratio))
        f = ti.field
        self.Lp = f(ti.i32, shape=(H + 2 * P, XS))
        self.Rs = f(ti.u8, shape=(H + 2 * P, UB * V + 2 * V))
        self.Tt = f(ti.i32, shape=(XS, TR))            # transposed top image, rows edge-clamped
        self.csh = ti.Vector.field(V, ti.i32, shape=(NB, XS, KB))
        self.csv = ti.Vector.field(V, ti.i32, shape=(NB, XS, KB))
        self.Sh = ti.Vector.field(V, ti.i32, shape=(NB, KB + 4))
        self.Sv = ti.Vector.field(V, ti.i32, shape=(NB, KB + 4))
        self.Sc = ti.Vector.field(V, ti.i32, shape=(NB, KB + 4))
        self.kvec = ti.Vector.field(V, ti.i32, shape=KB)
        self.r0v = ti.Vector.field(V, ti.i32, shape=KB)
        self.av = ti.Vector.field(V, ti.i32, shape=KB)
        self.dv16v = ti.Vector.field(V, ti.i32, shape=KB)
        self.k_out = f(ti.i32, shape=(H, W))
        self.s0 = f(ti.i32, shape=(H, W))
        self.sm1 = f(ti.i32, shape=(H, W))
        self.sp1 = f(ti.i32, shape=(H, W))
        self.kmax = f(ti.i32, shape=(H, W))
        pad = lambda a: np.concatenate([a, np.zeros(KB * V - nd, dtype=np.int64)]).reshape(KB, V).astype(np.int32)  # noqa: E731
        self.kvec.from_numpy(np.arange(KB * V, dtype=np.int32).reshape(KB, V))
        self.r0v.from_numpy(pad(rows))
        self.av.from_numpy(pad(frac))
        self.dv16v.from_numpy(pad(dv16))
        kmax = np.minimum(nd - 1, np.arange(W) - dmin)
        self._kmax = np.broadcast_to(np.where(kmax >= 0, kmax, -1), (H, W)).astype(np.int32)
        self.kmax.from_numpy(self._kmax)

        Lp, Rs, Tt, csh, csv, Sh, Sv, Sc = self.Lp, self.Rs, self.Tt, self.csh, self.csv, self.Sh, self.Sv, self.Sc
        kvec, r0v, av, dv16v = self.kvec, self.r0v, self.av, self.dv16v
        k_out, s0, sm1, sp1 = self.k_out, self.s0, self.sm1, self.sp1
        mask = (1 << bits) - 1
        IMAX = 2147483647
        S16 = SCALE

        @ti.kernel
        def build(lim: ti.types.ndarray(dtype=ti.u8, ndim=2), rim: ti.types.ndarray(dtype=ti.u8, ndim=2),
                  tim: ti.types.ndarray(dtype=ti.u8, ndim=2)):
            for yp, xi in Lp:
                Lp[yp, xi] = ti.cast(lim[ti.min(ti.max(yp - P, 0), H - 1), ti.min(ti.max(xi - w - 1, 0), W - 1)], ti.i32)
            for yp, u in Rs:
                Rs[yp, u] = rim[ti.min(ti.max(yp - P, 0), H - 1), ti.min(ti.max(U0 - dmin - u, 0), W - 1)]
            for xi, yp in Tt:
                Tt[xi, yp] = ti.cast(tim[ti.min(ti.max(yp - P, 0), H - 1), ti.min(ti.max(xi - w - 1, 0), W - 1)], ti.i32)

        @ti.func
        def rvec(yp, u):
            return ti.Vector([ti.cast(Rs[yp, u + j], ti.i32) for j in ti.static(range(V))])

        @ti.func
        def tvec(xi, yp, kb):
            # 16 x the top image interpolated at rows yp + d_v(k), lanes k = kb*V + j
            r = r0v[kb]
            a = av[kb]
            return ti.Vector([(S16 - a[j]) * Tt[xi, yp + r[j]] + a[j] * Tt[xi, yp + r[j] + 1]
                              for j in ti.static(range(V))])

        @ti.func
        def adh(yp, xi, kb, l):
            return ti.abs(l - rvec(yp, U0 - (xi - w - 1) + kb * V))

        @ti.func
        def adv(yp, xi, kb, l):
            return ti.abs(S16 * l - tvec(xi, yp, kb))

        @ti.kernel
        def sad():
            ti.loop_config(block_dim=1)
            for t in range(NB * GRAIN):
                if t % GRAIN == 0:
                    b = t // GRAIN
                    y0 = b * H // NB
                    y1 = (b + 1) * H // NB
                    for xi in range(XS):
                        for kb in range(KB):
                            ah = ti.Vector.zero(ti.i32, V)
                            avv = ti.Vector.zero(ti.i32, V)
                            for yy in range(y0 - w, y0 + w + 1):
                                l = Lp[yy + P, xi]
                                ah += adh(yy + P, xi, kb, l)
                                avv += adv(yy + P, xi, kb, l)
                            csh[b, xi, kb] = ah
                            csv[b, xi, kb] = avv
                    for y in range(y0, y1):
                        ya = y + w + P
                        yr = y - w - 1 + P
                        lim16 = (H - 1 - y) * S16
                        if y > y0:
                            for xi in range(2 * w + 1):
                                la = Lp[ya, xi]
                                lr = Lp[yr, xi]
                                for kb in range(KB):
                                    csh[b, xi, kb] = csh[b, xi, kb] + adh(ya, xi, kb, la) - adh(yr, xi, kb, lr)
                                    csv[b, xi, kb] = csv[b, xi, kb] + adv(ya, xi, kb, la) - adv(yr, xi, kb, lr)
                        for kb in range(KB):
                            ah = ti.Vector.zero(ti.i32, V)
                            avv = ti.Vector.zero(ti.i32, V)
                            for xi in range(2 * w + 1):
                                ah += csh[b, xi, kb]
                                avv += csv[b, xi, kb]
                            Sh[b, kb] = ah
                            Sv[b, kb] = avv
                        for x in range(W):
                            lim = ti.min(x - dmin, nd - 1)
                            xn = x + 2 * w + 1
                            la = Lp[ya, xn]
                            lr = Lp[yr, xn]
                            mv = ti.Vector([IMAX] * V, dt=ti.i32)
                            for kb in range(KB):
                                ch = csh[b, xn, kb]
                                cv = csv[b, xn, kb]
                                if y > y0:
                                    ch = ch + adh(ya, xn, kb, la) - adh(yr, xn, kb, lr)
                                    cv = cv + adv(ya, xn, kb, la) - adv(yr, xn, kb, lr)
                                    csh[b, xn, kb] = ch
                                    csv[b, xn, kb] = cv
                                sh = Sh[b, kb] + ch - csh[b, x, kb]
                                sv = Sv[b, kb] + cv - csv[b, x, kb]
                                Sh[b, kb] = sh
                                Sv[b, kb] = sv
                                # top pixel inside the top image: 16 S_h + S_v16, else 32 S_h
                                tin = dv16v[kb] <= lim16
                                sc = ti.select(tin, S16 * sh + sv, 2 * S16 * sh)
                                Sc[b, kb] = sc
                                k = kvec[kb]
                                mv = ti.min(mv, ti.select(k <= lim, (sc << bits) | k, IMAX))
                            m = mv[0]
                            for j in ti.static(range(1, V)):
                                m = ti.min(m, mv[j])
                            kk = m & mask
                            a = -1
                            c = -1
                            if lim < 0:
                                kk = -1
                                m = -1 << bits
                            else:
                                if kk >= 1:
                                    a = Sc[b, (kk - 1) // V][(kk - 1) % V]
                                if kk + 1 <= lim:
                                    c = Sc[b, (kk + 1) // V][(kk + 1) % V]
                            k_out[y, x] = kk
                            s0[y, x] = m >> bits
                            sm1[y, x] = a
                            sp1[y, x] = c

        self._build_kernel = build
        self._sad_kernel = sad

    @staticmethod
    def _bits(nd: int) -> int:
        from .sad import LANES

        return max(1, int(np.ceil(np.log2((nd + LANES - 1) // LANES * LANES))))

    @classmethod
    def fits(cls, window_half_px: int, num_disparities: int, max_value: int = 255) -> bool:
        """Whether the packed costs (S << bits) | k fit a signed 32-bit integer."""
        s_max = 2 * SCALE * (2 * window_half_px + 1) ** 2 * int(max_value)
        return s_max < (1 << (31 - cls._bits(num_disparities)))

    @property
    def costs(self) -> WtaCosts:
        """The last match's winner-take-all costs (this matcher's fields, in 1/16 grey levels of
        two windows) for :class:`~voxwalk.stereo.filters.PostFilter`."""
        return WtaCosts(self.k_out, self.s0, self.sm1, self.sp1, self.kmax, self.params["dmin"], pairs=2 * SCALE)

    def run(self, left: np.ndarray, right: np.ndarray, top: np.ndarray) -> None:
        """Match; the results stay in the fields (:attr:`costs`)."""
        from ..errors import VoxwalkError

        ref.check_pair(left, right)
        ref.check_pair(left, top, ("left", "top"))
        if left.shape != self.shape:
            raise VoxwalkError(f"left image: expected {self.shape[1]}x{self.shape[0]} (this matcher's size), "
                               f"got {left.shape[1]}x{left.shape[0]}")
        self._build_kernel(*(np.ascontiguousarray(a) for a in (left, right, top)))
        self._sad_kernel()

    def compute(self, left: np.ndarray, right: np.ndarray, top: np.ndarray) -> dict:
        """k, s0, s_m1, s_p1, kmax as int32 arrays, as :func:`trinocular_costs`."""
        self.run(left, right, top)
        return {"k": self.k_out.to_numpy(), "s0": self.s0.to_numpy(), "s_m1": self.sm1.to_numpy(),
                "s_p1": self.sp1.to_numpy(), "kmax": self._kmax.copy()}
