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

import numpy as np

from ..backend import ensure_taichi
from . import reference as ref
from .config import FILTERS, StereoConfig

CODE = {name: i + 1 for i, name in enumerate(FILTERS)}  # border 1 ... spike 7
SPIKE_SCALE = 16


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
    """NumPy reference of :class:`PostFilter` + the spike filter: (disparity float32, code int32)."""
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
        disp = np.where(k >= 0, dmin + k, np.nan).astype(np.float32)
    if cfg.spike:
        q = quantise(disp).astype(np.float64) / SPIKE_SCALE
        keep = ref.spike_keep(q, code == 0, cfg.spike_area_px, cfg.spike_thd_px)
        mark(~keep, "spike")
    disp = np.where(code == 0, disp, np.nan).astype(np.float32)
    return disp, code


class PostFilter:
    """Taichi kernel: sub-pixel fit, competitive, limit, min-SAD, sharpness and texture filters.

    Works on the fields of a :class:`~voxwalk.stereo.sad.SadMatcher` (or arrays uploaded with
    :meth:`run_arrays`); allocated once per image size.
    """

    def __init__(self, height_px: int, width_px: int):
        ti = ensure_taichi()
        H, W = int(height_px), int(width_px)
        self.shape = (H, W)
        self.k = ti.field(ti.i32, shape=(H, W))
        self.s0 = ti.field(ti.i32, shape=(H, W))
        self.sm1 = ti.field(ti.i32, shape=(H, W))
        self.sp1 = ti.field(ti.i32, shape=(H, W))
        self._no_tex = np.zeros((H, W), dtype=np.float32)
        self.kmax = ti.field(ti.i32, shape=(H, W))
        NBP, G = min(8, H), 128  # row bands x iterations each (Taichi's CPU range-for needs >= ~1024)
        # competitive-filter cells, one row per band (stays in cache)
        self.cell_s = ti.field(ti.i32, shape=(NBP, W))
        self.cell_x = ti.field(ti.i32, shape=(NBP, W))
        self.last_q = None
        cell_s, cell_x = self.cell_s, self.cell_x
        C = CODE
        SQ, NOQ = float(SPIKE_SCALE), NO_DISP_Q

        @ti.kernel
        def post(k: ti.template(), s0: ti.template(), sm1: ti.template(), sp1: ti.template(), kmaxf: ti.template(),
                 tex: ti.types.ndarray(dtype=ti.f32, ndim=2),
                 dmin: ti.i32, nd: ti.i32, use_comp: ti.i32, use_limit: ti.i32, use_minsad: ti.i32, sad_thd: ti.f32,
                 use_sharp: ti.i32, sharp_thd: ti.f32, use_tex: ti.i32, tex_thd: ti.f32, use_sub: ti.i32,
                 disp: ti.types.ndarray(dtype=ti.f32, ndim=2), code: ti.types.ndarray(dtype=ti.i32, ndim=2),
                 qd: ti.types.ndarray(dtype=ti.i16, ndim=2), final: ti.i32):
            # outputs straight into NumPy arrays (one pass; no field -> NumPy copies). final = 0: disparity
            # wherever k >= 0 (NaN at the border); final = 1: disparity only where valid, inf elsewhere
            # bands of rows, each spread over G iterations: Taichi's CPU range-for is single-threaded
            # below ~1024 iterations; the band's rows run in order with its cells in cache
            ti.loop_config(block_dim=1)
            for t in range(NBP * G):
                band = t // G
                lo = band * H // NBP
                hi = (band + 1) * H // NBP
                if t % G != 0:
                    hi = lo
                for y in range(lo, hi):
                    # competitive filter: cell per right pixel holds the best (smallest SAD, first x)
                    for x in range(W):
                        cell_s[band, x] = 2147483647
                        cell_x[band, x] = -1
                    for x in range(W):
                        kk = k[y, x]
                        if kk >= 0:
                            xr = x - dmin - kk
                            if s0[y, x] < cell_s[band, xr]:
                                cell_s[band, xr] = s0[y, x]
                                cell_x[band, xr] = x
                    for x in range(W):
                        kk = k[y, x]
                        c = 0
                        d = ti.cast(dmin + kk, ti.f32)
                        if kk < 0:
                            c = C["border"]
                        else:
                            a = sm1[y, x]
                            b = s0[y, x]
                            e = sp1[y, x]
                            kmax = kmaxf[y, x]
                            if use_comp and cell_x[band, x - dmin - kk] != x:
                                c = C["competitive"]
                            elif use_limit and (kk == 0 or kk == kmax):
                                c = C["limit"]
                            elif use_minsad and ti.cast(b, ti.f32) > sad_thd:
                                c = C["min_sad"]
                            else:
                                n = 0.0
                                mean = 0.0
                                if a >= 0:
                                    n += 1.0
                                    mean += ti.cast(a, ti.f32)
                                if e >= 0:
                                    n += 1.0
                                    mean += ti.cast(e, ti.f32)
                                sharp = 0.0
                                if n > 0.0 and mean > 0.0:
                                    sharp = 1.0 - ti.cast(b, ti.f32) / (mean / n)
                                if use_sharp and sharp < sharp_thd:
                                    c = C["sharpness"]
                                elif use_tex and tex[y, x] < tex_thd:
                                    c = C["texture"]
                            if use_sub and a >= 0 and e >= 0:
                                den = ti.cast(a, ti.f32) - 2.0 * ti.cast(b, ti.f32) + ti.cast(e, ti.f32)
                                if den > 0.0:
                                    d += (ti.cast(a, ti.f32) - ti.cast(e, ti.f32)) / (2.0 * den)
                        code[y, x] = c
                        if final:
                            disp[y, x] = d if c == 0 else ti.math.inf
                        else:
                            disp[y, x] = d if kk >= 0 else ti.math.nan
                        qd[y, x] = ti.cast(ti.floor(d * SQ + 0.5), ti.i16) if c == 0 else ti.cast(NOQ, ti.i16)

        self._post = post

    def run(self, k, s0, sm1, sp1, kmax, texture: np.ndarray | None, dmin: int, nd: int, cfg: StereoConfig,
            pairs: float = 1, final: bool = False):
        """Filter from Taichi fields (k, s0, sm1, sp1, kmax): (disparity float32, code int32), before spike.

        ``pairs`` multiplies the minimum-SAD threshold (number of windows x cost scale).
        ``final``: the disparity is inf wherever the code is not 0 (else NaN only at the border).
        The outputs are written by the kernel straight into NumPy arrays; ``self.last_q`` gets the
        1/16 px disparities for the spike filter (``NO_DISP_Q`` where the code is not 0).
        """
        w = cfg.window_half_px
        use_tex = cfg.texture and texture is not None
        tex = np.ascontiguousarray(texture, dtype=np.float32) if use_tex else self._no_tex
        H, W = self.shape
        disp = np.empty((H, W), dtype=np.float32)
        code = np.empty((H, W), dtype=np.int32)
        q = np.empty((H, W), dtype=np.int16)
        self._post(k, s0, sm1, sp1, kmax, tex, int(dmin), int(nd), int(cfg.competitive), int(cfg.limit),
                   int(cfg.min_sad), float(pairs * cfg.min_sad_thd * (2 * w + 1) ** 2), int(cfg.sharpness),
                   float(cfg.sharp_thd_effective), int(use_tex), float(cfg.texture_thd), int(cfg.subpixel),
                   disp, code, q, int(final))
        self.last_q = q
        return disp, code

    def run_arrays(self, costs: dict, texture, dmin: int, nd: int, cfg: StereoConfig, pairs: float = 1):
        """Same as :meth:`run` from NumPy arrays (used by the trinocular matcher and the tests)."""
        for f, key in ((self.k, "k"), (self.s0, "s0"), (self.sm1, "s_m1"), (self.sp1, "s_p1"), (self.kmax, "kmax")):
            f.from_numpy(np.ascontiguousarray(costs[key], dtype=np.int32))
        return self.run(self.k, self.s0, self.sm1, self.sp1, self.kmax, texture, dmin, nd, cfg, pairs)


def finish(disp: np.ndarray, code: np.ndarray, cfg: StereoConfig,
           q: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Spike filter, then invalid pixels set to NaN: (disparity float32, code int32)."""
    code = code.copy()
    if cfg.spike:
        keep = spike_fast(disp, code == 0, cfg.spike_area_px, cfg.spike_thd_px, q)
        code[(code == 0) & ~keep] = CODE["spike"]
    out = np.where(code == 0, disp, np.nan).astype(np.float32)
    return out, code


def finish_final(disp: np.ndarray, code: np.ndarray, q: np.ndarray, cfg: StereoConfig) -> tuple[np.ndarray, np.ndarray]:
    """Spike filter in place on :meth:`PostFilter.run` ``final=True`` outputs (inf = invalid): (disparity, code).

    Same result as :func:`finish` (with inf instead of NaN), without copies: ``q`` is overwritten.
    """
    if cfg.spike:
        import cv2

        cv2.filterSpeckles(q, NO_DISP_Q, cfg.spike_area_px - 1, int(round(cfg.spike_thd_px * SPIKE_SCALE)))
        gone = q == NO_DISP_Q
        gone &= code == 0
        np.copyto(code, CODE["spike"], where=gone)
        np.copyto(disp, np.inf, where=gone)
    return disp, code
