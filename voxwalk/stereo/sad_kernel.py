"""The one SAD + winner-take-all kernel, for the horizontal pair and (trinocular) the vertical pair.

:func:`sad_kernel` is a cached factory: one compiled skeleton per :class:`SadLayout` (image size,
window, disparity range, bands, pairs), taking its buffers as ``ti.template()`` arguments (the
fields of a :class:`~voxwalk.stereo.sad.SadMatcher` or
:class:`~voxwalk.stereo.trinocular.TrinocularSad`, which also build its inputs with the kernels of
:mod:`voxwalk.stereo.sad_inputs`). The skeleton
(measured on a 2-core CPU, see docs/stereo.md): the image is cut into ``bands`` horizontal bands
matched in parallel; inside a band the rows are processed in order with running sums, the way the
paper's recursive correlation (Kagami et al.) and StereoBM do:

* ``cs[band, x', k]`` = column sums of |L - R| over the 2w+1 rows of the window, updated per row
  by adding the entering row and subtracting the leaving one (cost independent of w);
* ``S[k]`` = the horizontal running sum of ``cs`` over 2w+1 columns, updated per pixel;
* winner-take-all as a vector ``min`` over ``(S << bits) | k`` (one packed integer gives both
  the minimum and its index, smallest k on ties), so the inner loops are plain vector ops.

Disparities are the lanes of 16-wide int32 vectors (:data:`LANES`; two AVX2 registers: 8 lanes ran
8-20 % slower, 32 no faster, measured in one process on the 616x472 frame; a 16-bit variant, StereoBM's
choice, was slower still: Taichi's scalarised vectors leave its per-pixel argmin to scalar code).
The right image ``Rs`` is stored column-reversed (uint8, edge-clamped) so that the lanes
``R(x - d .. x - d - V + 1)`` of any pixel are consecutive bytes. With the vertical pair, a second set of column and running sums holds the
SAD against 16 x the top image interpolated at rows ``y + d_v(k)`` (``Tt``, stored transposed,
each entry holding two consecutive rows, :data:`TOP_SHIFT`: one load per lane instead of two, and
the interpolation on whole vectors; trinocular inputs + SAD + WTA 105 -> 55 ms on one thread,
616x472, measured in one process), and the cost is ``16 S_h + S_v16`` (``32 S_h`` where the top
pixel is outside the top image).

Outputs (int32 (H, W) fields): ``k`` (-1 = no candidate), ``s0`` its cost, ``sm1`` / ``sp1`` the
costs at k -+ 1 (-1 = none), as :func:`voxwalk.stereo.reference.wta`.
"""

import functools
from dataclasses import dataclass

import numpy as np

from ..backend import ensure_taichi

LANES = 16  # hypotheses per int32 vector (SadLayout.lanes)
GRAIN = 512  # iterations per band in the parallel loop (Taichi's CPU range-for is serial below ~1024)
BIG = 1 << 30       # binocular: masked lanes / hypotheses beyond the range
IMAX = 2147483647   # trinocular: masked lanes
SCALE = 16          # trinocular: the top image interpolated in 1/16 (every cost an exact integer)
TOP_SHIFT = 16      # trinocular: Tt[x', row] = T(row) | T(row + 1) << TOP_SHIFT
TOP_MASK = (1 << TOP_SHIFT) - 1


def packed_bits(num_disparities: int, lanes: int = LANES) -> int:
    """Bits of the hypothesis index in the packed ``(S << bits) | k`` (the disparities rounded up
    to whole vectors of ``lanes``)."""
    return max(1, int(np.ceil(np.log2((num_disparities + lanes - 1) // lanes * lanes))))


@dataclass(frozen=True)
class SadLayout:
    """Sizes of one SAD kernel: image, window half-size, disparity range, row bands, pairs."""

    height_px: int
    width_px: int
    window_half_px: int
    min_disparity_px: int
    num_disparities: int
    bands: int
    vertical: bool = False   # add the vertical (left-top) pair: trinocular
    lanes: int = LANES       # hypotheses per int32 vector

    @property
    def blocks(self) -> int:
        """KB: vectors of ``lanes`` hypotheses."""
        return (self.num_disparities + self.lanes - 1) // self.lanes

    @property
    def bits(self) -> int:
        """Bits of the hypothesis index in the packed ``(S << bits) | k``."""
        return packed_bits(self.num_disparities, self.lanes)

    @property
    def pad_rows(self) -> int:
        """P: rows of padding above and below the padded images."""
        return self.window_half_px + 1

    @property
    def sum_columns(self) -> int:
        """XS: column sums for x' = -w-1 .. W+w-1 (index x' + w + 1)."""
        return self.width_px + 2 * self.window_half_px + 1

    @property
    def u0(self) -> int:
        """U0: ``u = U0 - x' + k`` indexes the reversed right image."""
        return self.width_px - 1 + self.window_half_px

    @property
    def right_columns(self) -> int:
        """Width of the reversed right image ``Rs`` (padded by whole vectors)."""
        V = self.lanes
        ub = (self.u0 + self.window_half_px + 1 + self.blocks * V) // V + 2
        return ub * V + 2 * V


def _pair_funcs(layout: SadLayout):
    """(adh, adv): the absolute differences of the horizontal and the vertical pair, one vector of lanes."""
    ti = ensure_taichi()
    V, w, U0, S16 = layout.lanes, layout.window_half_px, layout.u0, SCALE

    @ti.func
    def rvec(Rs: ti.template(), yp, u):
        return ti.Vector([ti.cast(Rs[yp, u + j], ti.i32) for j in ti.static(range(V))])

    @ti.func
    def adh(Rs: ti.template(), yp, xi, kb, l):
        # |L(row, x') - R(row, x' - dmin - kb*V - j)|, lanes j; xi = x' + w + 1
        return ti.abs(l - rvec(Rs, yp, U0 - (xi - w - 1) + kb * V))

    @ti.func
    def adv(Tt: ti.template(), r0v: ti.template(), av: ti.template(), yp, xi, kb, l):
        # |16 L - 16 x the top image interpolated at rows yp + d_v(k)|, lanes k = kb*V + j
        r = r0v[kb]
        a = av[kb]
        # Tt holds rows yp and yp + 1 in one integer (TOP_SHIFT): one load per lane, then
        # (16 - a) T(yp + r) + a T(yp + r + 1) = 16 lo + a (hi - lo) on whole vectors
        p = ti.Vector([Tt[xi, yp + r[j]] for j in ti.static(range(V))])
        lo = p & TOP_MASK
        return ti.abs(S16 * l - (S16 * lo + a * ((p >> TOP_SHIFT) - lo)))

    return adh, adv


def _halved_min(n: int):
    """A ``ti.func`` giving the minimum of lanes 0 .. n-1 of a vector (n a power of two): the
    halves min'ed, then the same on n/2 lanes."""
    ti = ensure_taichi()
    if n == 1:
        @ti.func
        def first(v):
            return v[0]
        return first
    h, rest = n // 2, _halved_min(n // 2)

    @ti.func
    def halve(v):
        return rest(ti.Vector([ti.min(v[j], v[j + h]) for j in ti.static(range(h))]))
    return halve


def _wta_funcs(layout: SadLayout, adh, adv):
    """(wta1, wta2): one pixel's running sums updated and its packed minimum, for the horizontal
    pair alone and for both pairs."""
    ti = ensure_taichi()
    V, KB, bits, S16 = layout.lanes, layout.blocks, layout.bits, SCALE
    # the lanes' minimum: for a power of two a tree of vector mins on halved vectors (16 -> 8 ->
    # 4 -> 2 -> 1 lanes), else a chain of scalar ones. Measured in one process, one thread,
    # 616x472: the tree 3.5 % faster than a butterfly on full-width vectors (log2 V permuted
    # mins), which was 1.1-1.5 % faster than the chain
    TREE = V & (V - 1) == 0
    tree_min = _halved_min(V) if TREE else None

    @ti.func
    def _hmin(mv):
        m = mv[0]
        if ti.static(TREE):
            m = tree_min(mv)
        else:
            for j in ti.static(range(1, V)):
                m = ti.min(m, mv[j])
        return m

    @ti.func
    def _step1(Rs: ti.template(), cs: ti.template(), S: ti.template(), kidx: ti.template(),
               b, y, y0, x, xn, kb, ya, yr, la, lr):
        # column x+w enters (updated for this row), column x-w-1 leaves; returns (S << bits) | k
        cn = cs[b, xn, kb]
        if y > y0:
            cn = cn + adh(Rs, ya, xn, kb, la) - adh(Rs, yr, xn, kb, lr)
            cs[b, xn, kb] = cn
        sv = S[b, kb] + cn - cs[b, x, kb]
        S[b, kb] = sv
        return (sv << bits) + kidx[kb]

    @ti.func
    def _wta_pair1(Rs: ti.template(), cs: ti.template(), S: ti.template(), kidx: ti.template(),
                   b, y, y0, x, xn, ya, yr, la, lr, lim):
        mv = ti.Vector([BIG] * V, dt=ti.i32)
        # two copies of the disparity loop: without the lane mask for candidates outside the
        # right image where there are none (one masked copy for all pixels: SAD kernel 22 %
        # slower, one thread, 616x472, one process)
        if lim >= KB * V - 1:
            for kb in range(KB):
                mv = ti.min(mv, _step1(Rs, cs, S, kidx, b, y, y0, x, xn, kb, ya, yr, la, lr))
        else:
            for kb in range(KB):
                # the hypotheses beyond the image masked by one vector compare with their
                # indices (per-lane branches: SAD kernel 8 % slower, one thread, 616x472)
                pk = _step1(Rs, cs, S, kidx, b, y, y0, x, xn, kb, ya, yr, la, lr)
                mv = ti.min(mv, ti.select(kidx[kb] > lim, BIG, pk))
        return _hmin(mv)

    @ti.func
    def _wta_pair2(Rs: ti.template(), cs: ti.template(), S: ti.template(), Tt: ti.template(), csv: ti.template(),
                   Sv: ti.template(), Sc: ti.template(), r0v: ti.template(), av: ti.template(), dv16v: ti.template(),
                   kidx: ti.template(), b, y, y0, x, xn, ya, yr, la, lr, lim, lim16):
        mv = ti.Vector([IMAX] * V, dt=ti.i32)
        for kb in range(KB):
            ch = cs[b, xn, kb]
            cv = csv[b, xn, kb]
            if y > y0:
                ch = ch + adh(Rs, ya, xn, kb, la) - adh(Rs, yr, xn, kb, lr)
                cv = cv + adv(Tt, r0v, av, ya, xn, kb, la) - adv(Tt, r0v, av, yr, xn, kb, lr)
                cs[b, xn, kb] = ch
                csv[b, xn, kb] = cv
            sh = S[b, kb] + ch - cs[b, x, kb]
            sv = Sv[b, kb] + cv - csv[b, x, kb]
            S[b, kb] = sh
            Sv[b, kb] = sv
            # top pixel inside the top image: 16 S_h + S_v16, else 32 S_h
            sc = ti.select(dv16v[kb] <= lim16, S16 * sh + sv, 2 * S16 * sh)
            Sc[b, kb] = sc
            k = kidx[kb]
            mv = ti.min(mv, ti.select(k <= lim, (sc << bits) | k, IMAX))
        m = mv[0]
        for j in ti.static(range(1, V)):
            m = ti.min(m, mv[j])
        return m

    return _wta_pair1, _wta_pair2


def _row_func(layout: SadLayout, adh, adv, wta1, wta2, row_lanes: int = 0):
    """One image row of a band: column sums updated, running sums, winner-take-all, neighbours
    (written at row ``y`` of the (H, W) outputs, or with ``row_lanes`` at row ``b`` of one-row
    buffers, vector fields of ``row_lanes`` pixels)."""
    ti = ensure_taichi()
    L = layout
    H, W, w, dmin, nd = L.height_px, L.width_px, L.window_half_px, L.min_disparity_px, L.num_disparities
    V, KB, bits, P = L.lanes, L.blocks, L.bits, L.pad_rows
    mask = (1 << bits) - 1
    TRI = bool(L.vertical)
    S16 = SCALE

    @ti.func
    def _row(Lp: ti.template(), Rs: ti.template(), cs: ti.template(), S: ti.template(), kidx: ti.template(),
             k_out: ti.template(), s0: ti.template(), sm1: ti.template(), sp1: ti.template(), Tt: ti.template(),
             csv: ti.template(), Sv: ti.template(), Sc: ti.template(), r0v: ti.template(), av: ti.template(),
             dv16v: ti.template(), b, y, y0):
        ya = y + w + P          # row entering the window
        yr = y - w - 1 + P      # row leaving it
        lim16 = (H - 1 - y) * S16
        # columns x' = -w-1 .. w-1 enter this row's first window
        if y > y0:
            for xi in range(2 * w + 1):
                la = Lp[ya, xi]
                lr = Lp[yr, xi]
                for kb in range(KB):
                    cs[b, xi, kb] = cs[b, xi, kb] + adh(Rs, ya, xi, kb, la) - adh(Rs, yr, xi, kb, lr)
                    if ti.static(TRI):
                        csv[b, xi, kb] = csv[b, xi, kb] + adv(Tt, r0v, av, ya, xi, kb, la) \
                            - adv(Tt, r0v, av, yr, xi, kb, lr)
        for kb in range(KB):
            ah = ti.Vector.zero(ti.i32, V)
            avv = ti.Vector.zero(ti.i32, V)
            for xi in range(2 * w + 1):
                ah += cs[b, xi, kb]
                if ti.static(TRI):
                    avv += csv[b, xi, kb]
            S[b, kb] = ah
            if ti.static(TRI):
                Sv[b, kb] = avv
        for x in range(W):
            lim = x - dmin
            xn = x + 2 * w + 1          # column x + w enters the window
            la = Lp[ya, xn]
            lr = Lp[yr, xn]
            m = 0
            if ti.static(TRI):
                m = wta2(Rs, cs, S, Tt, csv, Sv, Sc, r0v, av, dv16v, kidx, b, y, y0, x, xn, ya, yr, la, lr,
                               ti.min(lim, nd - 1), lim16)
            else:
                m = wta1(Rs, cs, S, kidx, b, y, y0, x, xn, ya, yr, la, lr, lim)
            k = m & mask
            a = -1
            c = -1
            if lim < 0:
                k = -1
                m = -1 << bits
            else:
                # neighbours of the minimum: the running sums now hold S(x, y, k) for every k
                kmax = ti.min(nd - 1, lim)
                if k >= 1:
                    if ti.static(TRI):
                        a = Sc[b, (k - 1) // V][(k - 1) % V]
                    else:
                        a = S[b, (k - 1) // V][(k - 1) % V]
                if k + 1 <= kmax:
                    if ti.static(TRI):
                        c = Sc[b, (k + 1) // V][(k + 1) % V]
                    else:
                        c = S[b, (k + 1) // V][(k + 1) % V]
            if ti.static(row_lanes):
                k_out[b, x // row_lanes][x % row_lanes] = k
                s0[b, x // row_lanes][x % row_lanes] = m >> bits
                sm1[b, x // row_lanes][x % row_lanes] = a
                sp1[b, x // row_lanes][x % row_lanes] = c
            else:
                k_out[y, x] = k
                s0[y, x] = m >> bits
                sm1[y, x] = a
                sp1[y, x] = c

    return _row


def kmax_table(layout: SadLayout) -> np.ndarray:
    """(H, W) int32: the largest valid hypothesis k at each pixel (its right pixel inside the
    image), -1 where there is none."""
    L = layout
    kmax = np.minimum(L.num_disparities - 1, np.arange(L.width_px) - L.min_disparity_px)
    return np.broadcast_to(np.where(kmax >= 0, kmax, -1), (L.height_px, L.width_px)).astype(np.int32)


def _band_func(layout: SadLayout, adh, adv):
    """A band's rows (y0, y1) and the column sums of its first row."""
    ti = ensure_taichi()
    L = layout
    H, w, NB, V, KB, P, XS = L.height_px, L.window_half_px, L.bands, L.lanes, L.blocks, L.pad_rows, L.sum_columns
    TRI = bool(L.vertical)

    @ti.func
    def _band(Lp: ti.template(), Rs: ti.template(), cs: ti.template(), Tt: ti.template(), csv: ti.template(),
              r0v: ti.template(), av: ti.template(), b):
        y0 = b * H // NB
        y1 = (b + 1) * H // NB
        for xi in range(XS):
            for kb in range(KB):
                ah = ti.Vector.zero(ti.i32, V)
                avv = ti.Vector.zero(ti.i32, V)
                for yy in range(y0 - w, y0 + w + 1):
                    l = Lp[yy + P, xi]
                    ah += adh(Rs, yy + P, xi, kb, l)
                    if ti.static(TRI):
                        avv += adv(Tt, r0v, av, yy + P, xi, kb, l)
                cs[b, xi, kb] = ah
                if ti.static(TRI):
                    csv[b, xi, kb] = avv
        return y0, y1

    return _band


@functools.lru_cache(maxsize=None)
def sad_kernel(layout: SadLayout):
    """The SAD + WTA kernel of ``layout``: ``sad(Lp, Rs, cs, S, kidx, k_out, s0, sm1, sp1, Tt, csv,
    Sv, Sc, r0v, av, dv16v)`` (the last seven only read with ``layout.vertical``; pass any field
    otherwise)."""
    ti = ensure_taichi()
    NB = layout.bands
    adh, adv = _pair_funcs(layout)
    _row = _row_func(layout, adh, adv, *_wta_funcs(layout, adh, adv))
    _band = _band_func(layout, adh, adv)

    # NB: no `+=` on fields in these loops: Taichi turns it into an atomic add that it does not
    # always demote inside this loop nest (measured 20x slower); plain stores instead.
    @ti.kernel
    def sad(Lp: ti.template(), Rs: ti.template(), cs: ti.template(), S: ti.template(), kidx: ti.template(),
            k_out: ti.template(), s0: ti.template(), sm1: ti.template(), sp1: ti.template(), Tt: ti.template(),
            csv: ti.template(), Sv: ti.template(), Sc: ti.template(), r0v: ti.template(), av: ti.template(),
            dv16v: ti.template()):
        ti.loop_config(block_dim=1)
        for t in range(NB * GRAIN):
            if t % GRAIN == 0:
                b = t // GRAIN
                y0, y1 = _band(Lp, Rs, cs, Tt, csv, r0v, av, b)
                for y in range(y0, y1):
                    _row(Lp, Rs, cs, S, kidx, k_out, s0, sm1, sp1, Tt, csv, Sv, Sc, r0v, av, dv16v, b, y, y0)

    return sad


@functools.lru_cache(maxsize=None)
def fused_kernel(layout: SadLayout):
    """The binocular SAD + WTA kernel with the sub-pixel fit and the filters fused into its row
    loop: ``fused(Lp, Rs, cs, S, kidx, k_row, s0_row, sm1_row, sp1_row, kmax_row, cell_s, cell_x,
    tex, dmin, use_comp, use_limit, use_minsad, sad_thd, use_sharp, sharp_thd, use_tex, tex_thd,
    use_sub, disp, code, qd, counts)``. Each band writes a row's WTA costs into its one-row buffers
    (vector fields of ``filters.POST_LANES`` pixels, in cache), then runs :func:`voxwalk.stereo.filters.post_row_func` on
    them, writing the final arrays as :func:`voxwalk.stereo.filters.post_kernel` does (same
    outputs, no (H, W) cost fields written and read back)."""
    from .filters import POST_LANES, post_row_func

    ti = ensure_taichi()
    NB = layout.bands
    adh, adv = _pair_funcs(layout)
    _row = _row_func(layout, adh, adv, *_wta_funcs(layout, adh, adv), row_lanes=POST_LANES)
    _band = _band_func(layout, adh, adv)
    post_row = post_row_func(layout.width_px, rows_vectors=True)

    @ti.kernel
    def fused(Lp: ti.template(), Rs: ti.template(), cs: ti.template(), S: ti.template(), kidx: ti.template(),
              k_row: ti.template(), s0_row: ti.template(), sm1_row: ti.template(), sp1_row: ti.template(),
              kmax_row: ti.template(), cell_s: ti.template(), cell_x: ti.template(),
              tex: ti.types.ndarray(dtype=ti.f32, ndim=2), dmin: ti.i32, use_comp: ti.i32, use_limit: ti.i32,
              use_minsad: ti.i32, sad_thd: ti.f32, use_sharp: ti.i32, sharp_thd: ti.f32, use_tex: ti.i32,
              tex_thd: ti.f32, use_sub: ti.i32, disp: ti.types.ndarray(dtype=ti.f32, ndim=2),
              code: ti.types.ndarray(dtype=ti.i32, ndim=2), qd: ti.types.ndarray(dtype=ti.i16, ndim=2),
              counts: ti.types.ndarray(dtype=ti.i32, ndim=2)):
        ti.loop_config(block_dim=1)
        for t in range(NB * GRAIN):
            if t % GRAIN == 0:
                b = t // GRAIN
                y0, y1 = _band(Lp, Rs, cs, Lp, cs, kidx, kidx, b)
                for y in range(y0, y1):
                    _row(Lp, Rs, cs, S, kidx, k_row, s0_row, sm1_row, sp1_row, Lp, cs, S, S, kidx, kidx, kidx,
                         b, y, y0)
                    post_row(k_row, s0_row, sm1_row, sp1_row, kmax_row, b, y, b, cell_s, cell_x, tex, dmin,
                             use_comp, use_limit, use_minsad, sad_thd, use_sharp, sharp_thd, use_tex, tex_thd,
                             use_sub, disp, code, qd, counts)

    return fused
