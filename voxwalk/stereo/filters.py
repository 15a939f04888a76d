"""Sub-pixel fit and the paper's filters (III-B 1-7) on the WTA result.

Every pixel gets a code: 0 = valid, otherwise the first filter (in :data:`FILTERS` order) that
removed it. Filters are applied in that order; a pixel removed by one is not counted again.

* border (not a paper filter): no candidate has its right pixel inside the image (x < d_min);
* competitive, limit, min_sad, sharpness, texture: one Taichi kernel (:class:`PostFilter`) over
  the matcher's fields, the competitive filter per scan line with a cell per right pixel;
* spike: OpenCV's ``filterSpeckles`` (the same definition: 4-connected regions whose neighbours
  differ by at most Spike_thd, removed when smaller than Spike_area), on disparities quantised
  to 1/16 px; :func:`reference.spike_keep` is its NumPy reference.
"""

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..backend import ensure_taichi
from . import reference as ref
from .config import FILTERS, StereoConfig

CODE = {name: i + 1 for i, name in enumerate(FILTERS)}  # border 1 ... spike 7
SPIKE_SCALE = 16
INT_MAX = 2147483647  # an empty competitive-filter cell
POST_LANES = 8  # pixels per vector in the filter kernel
KERNEL_CODES = CODE["texture"]  # codes 1 .. texture come from the kernel, spike from finish()


@dataclass(frozen=True)
class WtaCosts:
    """The winner-take-all result a matcher hands to the filters: five int32 (H, W) Taichi fields
    (a matcher's own, see ``SadMatcher.costs``) or arrays (:meth:`from_arrays`, for
    :meth:`PostFilter.run_arrays`), as :func:`reference.wta` returns them.

    ``k``: best hypothesis (disparity ``dmin + k``; -1 = no candidate, the border); ``s0``: its
    cost; ``s_m1`` / ``s_p1``: the costs at k - 1 / k + 1 (-1 = none); ``kmax``: the largest
    valid hypothesis. ``pairs`` scales the minimum-SAD threshold to the matcher's costs (number
    of windows x cost scale: 1 binocular, 2 x 16 trinocular).
    """

    k: Any
    s0: Any
    s_m1: Any
    s_p1: Any
    kmax: Any
    dmin: int
    pairs: float = 1.0

    @classmethod
    def from_arrays(cls, costs: dict, dmin: int, pairs: float = 1.0) -> "WtaCosts":
        """From a dict with keys k, s0, s_m1, s_p1, kmax (as :func:`reference.match_costs` returns)."""
        return cls(*(np.ascontiguousarray(costs[key], dtype=np.int32) for key in ("k", "s0", "s_m1", "s_p1", "kmax")),
                   dmin=int(dmin), pairs=float(pairs))


@dataclass
class Filtered:
    """:class:`PostFilter` output before the spike filter, (H, W) each: ``disparity_px`` float32
    (inf where ``code`` != 0), ``code`` int32 (0 = valid, else :data:`CODE`), ``q`` int16 the
    disparity in 1/16 px for the spike filter (``NO_DISP_Q`` where ``code`` != 0)."""

    disparity_px: np.ndarray
    code: np.ndarray
    q: np.ndarray
    # the kernel's counts per row of the codes before the spike filter ((H, KERNEL_CODES) int32:
    # column i = code i + 1), and :func:`finish`'s count of the pixels the spike filter removed
    counts: np.ndarray | None = None
    spiked: int = 0

    @classmethod
    def empty(cls, height_px: int, width_px: int) -> "Filtered":
        """Arrays for a kernel to fill."""
        H, W = int(height_px), int(width_px)
        return cls(np.empty((H, W), dtype=np.float32), np.empty((H, W), dtype=np.int32),
                   np.empty((H, W), dtype=np.int16), np.empty((H, KERNEL_CODES), dtype=np.int32))

    def kernel_outputs(self) -> tuple:
        """The arrays a filter kernel writes, in its argument order."""
        return self.disparity_px, self.code, self.q, self.counts

    def removed(self) -> dict[str, int]:
        """Pixels removed by each filter (as ``matcher.removed_counts(code)`` after :func:`finish`),
        from the kernel's counts: no pass over the code image."""
        total = self.counts.sum(axis=0)
        out = {name: int(total[CODE[name] - 1]) for name in FILTERS if CODE[name] <= KERNEL_CODES}
        out["spike"] = int(self.spiked)
        return out


def filter_args(cfg: StereoConfig, texture: np.ndarray | None, no_texture: np.ndarray, dmin: int,
                pairs: float = 1.0) -> tuple:
    """The filter kernels' inputs after the costs and cells (``post_kernel`` and the fused SAD
    kernel take the same): the texture map (``no_texture`` when unused), d_min, and each
    filter's switch and threshold."""
    use_tex = cfg.texture and texture is not None
    tex = np.ascontiguousarray(texture, dtype=np.float32) if use_tex else no_texture
    sad_thd = float(pairs * cfg.min_sad_thd * (2 * cfg.window_half_px + 1) ** 2)
    return (tex, int(dmin), int(cfg.competitive), int(cfg.limit), int(cfg.min_sad), sad_thd, int(cfg.sharpness),
            float(cfg.sharp_thd_effective), int(use_tex), float(cfg.texture_thd), int(cfg.subpixel))


def texture_fast(left: np.ndarray, w: int, vertical: bool = False) -> np.ndarray:
    """Same as :func:`reference.texture_map` through OpenCV (float32): gradients, then the box filter."""
    import cv2

    p = cv2.copyMakeBorder(left, 1, 1, 1, 1, cv2.BORDER_REPLICATE)
    g = cv2.absdiff(p[1:-1, 2:], p[1:-1, :-2])
    if vertical:
        g = cv2.add(g, cv2.absdiff(p[2:, 1:-1], p[:-2, 1:-1]), dtype=cv2.CV_16U)
    t = cv2.boxFilter(g, cv2.CV_32F, (2 * w + 1, 2 * w + 1), normalize=True, borderType=cv2.BORDER_REPLICATE)
    t *= np.float32(0.5)
    return t


def prefilter(img: np.ndarray, size_px: int, cap: int) -> np.ndarray:
    """clip(I - mean over size x size, -cap, cap) + cap as uint8 (edge replication); cap 0 = unchanged."""
    if cap <= 0:
        return img
    import cv2

    m = cv2.blur(img.astype(np.float32), (size_px, size_px), borderType=cv2.BORDER_REPLICATE)
    return (np.clip(np.rint(img.astype(np.float32) - m), -cap, cap) + cap).astype(np.uint8)


def quantise(disp: np.ndarray) -> np.ndarray:
    """Disparity in 1/16 px as int16, floor(16 d + 0.5) (the filter kernel rounds the same way)."""
    d = np.nan_to_num(np.asarray(disp, dtype=np.float32), nan=0.0, posinf=0.0)
    return np.floor(d * np.float32(SPIKE_SCALE) + np.float32(0.5)).astype(np.int16)


NO_DISP_Q = -1 - SPIKE_SCALE  # never a valid quantised disparity (they are >= 0)


def spike_fast(disp: np.ndarray, valid: np.ndarray, area_px: int, thd_px: float,
               q: np.ndarray | None = None) -> np.ndarray:
    """True where the spike filter keeps the pixel (OpenCV filterSpeckles on 1/16 px disparities).

    ``q``: the quantised disparity with ``NO_DISP_Q`` where invalid, if already computed.
    """
    import cv2

    if q is None:
        q = quantise(disp)
        q[~valid] = NO_DISP_Q
    else:
        q = q.copy()
    cv2.filterSpeckles(q, NO_DISP_Q, area_px - 1, int(round(thd_px * SPIKE_SCALE)))
    return valid & (q != NO_DISP_Q)


def filter_reference(costs: dict, dmin: int, cfg: StereoConfig, texture: np.ndarray | None, pairs: float = 1) -> tuple:
    """NumPy reference of :class:`PostFilter` + the spike filter: (disparity float32, inf where
    invalid; code int32)."""
    k, s0, sm1, sp1, kmax = costs["k"], costs["s0"], costs["s_m1"], costs["s_p1"], costs["kmax"]
    w = cfg.window_half_px
    code = np.zeros(k.shape, dtype=np.int32)

    def mark(cond, name):
        code[(code == 0) & cond] = CODE[name]

    mark(k < 0, "border")
    if cfg.competitive:
        mark(~ref.competitive(k, s0, dmin), "competitive")
    if cfg.limit:
        mark((k == 0) | (k == kmax), "limit")
    if cfg.min_sad:
        mark(s0 > pairs * cfg.min_sad_thd * (2 * w + 1) ** 2, "min_sad")
    if cfg.sharpness:
        mark(ref.sharpness(s0, sm1, sp1) < cfg.sharp_thd_effective, "sharpness")
    if cfg.texture and texture is not None:
        mark(texture < cfg.texture_thd, "texture")
    if cfg.subpixel:
        disp = ref.subpixel(k, s0, sm1, sp1, dmin)
    else:
        disp = np.where(k >= 0, dmin + k, np.inf).astype(np.float32)
    if cfg.spike:
        q = quantise(disp).astype(np.float64) / SPIKE_SCALE
        keep = ref.spike_keep(q, code == 0, cfg.spike_area_px, cfg.spike_thd_px)
        mark(~keep, "spike")
    disp = np.where(code == 0, disp, np.inf).astype(np.float32)
    return disp, code


class PostFilter:
    """Taichi kernel: sub-pixel fit, competitive, limit, min-SAD, sharpness and texture filters.

    Works on a matcher's :class:`WtaCosts` (its Taichi fields, :meth:`run`) or on arrays
    (:meth:`run_arrays`); allocated once per image size.
    """

    def __init__(self, height_px: int, width_px: int):
        ti = ensure_taichi()
        H, W = int(height_px), int(width_px)
        self.shape = (H, W)
        self.k, self.s0, self.sm1, self.sp1, self.kmax = (ti.field(ti.i32, shape=(H, W)) for _ in range(5))
        self._no_tex = np.zeros((H, W), dtype=np.float32)
        NBP, G = min(8, H), 128  # row bands x iterations each (Taichi's CPU range-for needs >= ~1024)
        # competitive-filter cells, one row per band (stays in cache)
        self.cell_s = ti.field(ti.i32, shape=(NBP, W))
        self.cell_x = ti.field(ti.i32, shape=(NBP, W))
        self._post = post_kernel(H, W, NBP, G)

    def run(self, costs: WtaCosts, texture: np.ndarray | None, cfg: StereoConfig) -> Filtered:
        """Filter a matcher's costs (Taichi fields), before the spike filter (:func:`finish`).
        The kernel writes the outputs straight into NumPy arrays."""
        H, W = self.shape
        out = Filtered.empty(H, W)
        self._post(costs.k, costs.s0, costs.s_m1, costs.s_p1, costs.kmax, self.cell_s, self.cell_x,
                   *filter_args(cfg, texture, self._no_tex, int(costs.dmin), costs.pairs), *out.kernel_outputs())
        return out

    def run_arrays(self, costs: dict | WtaCosts, texture, dmin: int, cfg: StereoConfig, pairs: float = 1) -> Filtered:
        """Same as :meth:`run` from NumPy arrays (a dict as :func:`reference.match_costs` returns,
        or :meth:`WtaCosts.from_arrays`), uploaded into this filter's own fields."""
        c = costs if isinstance(costs, WtaCosts) else WtaCosts.from_arrays(costs, dmin, pairs)
        mine = WtaCosts(self.k, self.s0, self.sm1, self.sp1, self.kmax, c.dmin, c.pairs)
        for f, a in ((self.k, c.k), (self.s0, c.s0), (self.sm1, c.s_m1), (self.sp1, c.s_p1), (self.kmax, c.kmax)):
            f.from_numpy(np.ascontiguousarray(a, dtype=np.int32))
        return self.run(mine, texture, cfg)


@functools.lru_cache(maxsize=None)
def post_row_func(W: int, rows_vectors: bool = False):
    """``post_row(...)`` (a ``ti.func``): the sub-pixel fit and the filters of one image row ``y``
    of W pixels, writing ``disp`` / ``code`` / ``qd`` (NumPy arrays) and ``counts`` (the row's
    pixels per code, :attr:`Filtered.counts`) at row ``y``. The WTA costs
    are read at row ``r`` of ``k`` / ``s0`` / ``sm1`` / ``sp1`` / ``kmaxf``: (H, W) fields
    (``r = y``), or with ``rows_vectors`` the fused SAD kernel's one-row buffers, vector fields of
    :data:`POST_LANES` pixels (``r`` = the band). The competitive filter's cells are row ``band``
    of ``cell_s`` / ``cell_x``. Shared by :func:`post_kernel` and
    :func:`voxwalk.stereo.sad_kernel.fused_kernel`.

    The filters run on vectors of :data:`POST_LANES` pixels, branch-free: Taichi's scalar loop
    over pixels reloaded its array pointers after every store and did not vectorise (measured, one
    thread, 616x472: 8.3 ms scalar with branches, the same branch-free)."""
    ti = ensure_taichi()
    C = CODE
    SQ, NOQ, PL, NK = float(SPIKE_SCALE), NO_DISP_Q, POST_LANES, KERNEL_CODES
    XB = (W + PL - 1) // PL

    @ti.func
    def at(f: ti.template(), r, x):
        v = 0
        if ti.static(rows_vectors):
            v = f[r, x // PL][x % PL]
        else:
            v = f[r, x]
        return v

    @ti.func
    def lanes(f: ti.template(), r, xb):
        v = ti.Vector.zero(ti.i32, PL)
        if ti.static(rows_vectors):
            v = f[r, xb]
        else:
            v = ti.Vector([f[r, ti.min(xb * PL + j, W - 1)] for j in ti.static(range(PL))])
        return v

    @ti.func
    def post_row(k: ti.template(), s0: ti.template(), sm1: ti.template(), sp1: ti.template(), kmaxf: ti.template(),
                 r, y, band, cell_s: ti.template(), cell_x: ti.template(), tex: ti.template(),
                 dmin, use_comp, use_limit, use_minsad, sad_thd, use_sharp, sharp_thd, use_tex, tex_thd, use_sub,
                 disp: ti.template(), code: ti.template(), qd: ti.template(), counts: ti.template()):
        # competitive filter: cell per right pixel holds the best (smallest SAD, first x)
        for x in range(W):
            cell_s[band, x] = INT_MAX
            cell_x[band, x] = -1
        for x in range(W):
            kk = at(k, r, x)
            if kk >= 0:
                xr = x - dmin - kk
                sv = at(s0, r, x)
                if sv < cell_s[band, xr]:
                    cell_s[band, xr] = sv
                    cell_x[band, xr] = x
        acc = ti.Matrix.zero(ti.i32, NK, PL)   # pixels of this row per code 1 .. NK, per lane
        for xb in range(XB):
            xs = ti.Vector([xb * PL + j for j in ti.static(range(PL))])
            kk, a, b, e = lanes(k, r, xb), lanes(sm1, r, xb), lanes(s0, r, xb), lanes(sp1, r, xb)
            fa, fb, fe = ti.cast(a, ti.f32), ti.cast(b, ti.f32), ti.cast(e, ti.f32)
            ha, he = a >= 0, e >= 0
            # eq. (2): the mean of the existing neighbours (0.0 + S = S exactly, as the reference
            # sums; over two as a product by 0.5: the same float, one division less)
            mean = ti.select(ha, fa, 0.0) + ti.select(he, fe, 0.0)
            mean = mean * ti.select(ha & he, 0.5, 1.0)
            sharp = ti.select((ha | he) & (mean > 0.0), 1.0 - fb / mean, 0.0)
            tx = ti.Vector([tex[y, ti.min(xb * PL + j, W - 1)] for j in ti.static(range(PL))])
            # the cell of each lane's right pixel (clamped: lanes past the row end hold stale costs)
            xr = ti.min(ti.max(xs - dmin - kk, 0), W - 1)
            owner = ti.Vector([cell_x[band, xr[j]] for j in ti.static(range(PL))])
            c = ti.select((tx < tex_thd) & (use_tex != 0), C["texture"], 0)
            c = ti.select((sharp < sharp_thd) & (use_sharp != 0), C["sharpness"], c)
            c = ti.select((fb > sad_thd) & (use_minsad != 0), C["min_sad"], c)
            c = ti.select(((kk == 0) | (kk == lanes(kmaxf, r, xb))) & (use_limit != 0), C["limit"], c)
            c = ti.select((owner != xs) & (use_comp != 0), C["competitive"], c)
            c = ti.select(kk < 0, C["border"], c)
            den = fa - 2.0 * fb + fe
            fit = ha & he & (den > 0.0) & (use_sub != 0)
            d = ti.cast(dmin + kk, ti.f32) + ti.select(fit, (fa - fe) / (2.0 * den), 0.0)
            dv = ti.select(c == 0, d, ti.math.inf)
            q = ti.select(c == 0, ti.cast(ti.floor(d * SQ + 0.5), ti.i32), NOQ)
            cm = ti.select(xs < W, c, 0)
            for i in ti.static(range(NK)):
                for j in ti.static(range(PL)):
                    acc[i, j] += ti.select(cm[j] == i + 1, 1, 0)
            for j in ti.static(range(PL)):
                if xs[j] < W:
                    code[y, xs[j]] = c[j]
                    disp[y, xs[j]] = dv[j]
                    qd[y, xs[j]] = ti.cast(q[j], ti.i16)
        for i in ti.static(range(NK)):
            counts[y, i] = acc[i, :].sum()

    return post_row


@functools.lru_cache(maxsize=None)
def post_kernel(H: int, W: int, NBP: int, G: int):
    """The filter kernel for (H, W) images in NBP row bands of G iterations each (cached; the
    costs and the competitive filter's cells ``cell_s`` / ``cell_x`` (NBP, W) are arguments)."""
    ti = ensure_taichi()
    post_row = post_row_func(W)

    @ti.kernel
    def post(k: ti.template(), s0: ti.template(), sm1: ti.template(), sp1: ti.template(), kmaxf: ti.template(),
             cell_s: ti.template(), cell_x: ti.template(), tex: ti.types.ndarray(dtype=ti.f32, ndim=2),
             dmin: ti.i32, use_comp: ti.i32, use_limit: ti.i32, use_minsad: ti.i32, sad_thd: ti.f32,
             use_sharp: ti.i32, sharp_thd: ti.f32, use_tex: ti.i32, tex_thd: ti.f32, use_sub: ti.i32,
             disp: ti.types.ndarray(dtype=ti.f32, ndim=2), code: ti.types.ndarray(dtype=ti.i32, ndim=2),
             qd: ti.types.ndarray(dtype=ti.i16, ndim=2), counts: ti.types.ndarray(dtype=ti.i32, ndim=2)):
        # outputs straight into NumPy arrays (one pass; no field -> NumPy copies): the disparity
        # where valid, inf elsewhere. Bands of rows, each spread over G iterations: Taichi's CPU
        # range-for is single-threaded below ~1024 iterations; the band's rows run in order with
        # its cells in cache
        ti.loop_config(block_dim=1)
        for t in range(NBP * G):
            band = t // G
            lo = band * H // NBP
            hi = (band + 1) * H // NBP
            if t % G != 0:
                hi = lo
            for y in range(lo, hi):
                post_row(k, s0, sm1, sp1, kmaxf, y, y, band, cell_s, cell_x, tex, dmin, use_comp, use_limit,
                         use_minsad, sad_thd, use_sharp, sharp_thd, use_tex, tex_thd, use_sub, disp, code, qd, counts)

    return post


def finish(f: Filtered, cfg: StereoConfig) -> tuple[np.ndarray, np.ndarray]:
    """Spike filter in place on :meth:`PostFilter.run`'s outputs (inf = invalid; ``f.q`` is
    overwritten; ``f.spiked`` set): (disparity float32, code int32)."""
    disp, code, q = f.disparity_px, f.code, f.q
    f.spiked = 0
    if cfg.spike:
        import cv2

        cv2.filterSpeckles(q, NO_DISP_Q, cfg.spike_area_px - 1, int(round(cfg.spike_thd_px * SPIKE_SCALE)))
        gone = q == NO_DISP_Q
        gone &= code == 0
        np.copyto(code, CODE["spike"], where=gone)
        np.copyto(disp, np.inf, where=gone)
        f.spiked = int(np.count_nonzero(gone))
    return disp, code
