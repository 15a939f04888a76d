"""Matching one rectified pair: :class:`StereoMatcher` (one config and rig, Taichi fields kept per
image size) and :func:`match` (matchers cached per config, rig and size).

The paper matcher: SAD + winner-take-all (:mod:`voxwalk.stereo.sad` binocular,
:mod:`voxwalk.stereo.trinocular` with the top camera; both on the kernel of
:mod:`voxwalk.stereo.sad_kernel`), then the sub-pixel fit and the filters
(:mod:`voxwalk.stereo.filters`; binocular: inside the SAD kernel's row loop); or OpenCV's
StereoBM / SGBM. Invalid pixels are inf.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field as dc_field

import numpy as np

from ..errors import VoxwalkError
from . import filters as flt
from .config import FILTERS, StereoConfig, disparity_range
from .metrics import disparity_to_depth
from .reference import check_pair


@dataclass
class StereoResult:
    """One matched pair. ``disparity_px``: float32 (H, W) of the left camera, inf = invalid."""

    disparity_px: np.ndarray
    valid: np.ndarray
    code: np.ndarray
    removed: dict[str, int]
    min_disparity_px: int
    num_disparities: int
    timing_s: dict[str, float] = dc_field(default_factory=dict)

    @property
    def density_pct(self) -> float:
        return 100.0 * float(self.valid.mean())

    def depth_m(self, focal_px: float, baseline_m: float) -> np.ndarray:
        """z-depth [m] in the left camera, inf = invalid."""
        return disparity_to_depth(self.disparity_px, focal_px, baseline_m)


def removed_counts(code: np.ndarray) -> dict[str, int]:
    """Pixels removed by each filter. One comparison per filter: ~5x faster than np.bincount on int32 (measured, 616x472).
    The matcher takes them from the filter kernel's counts instead (``Filtered.removed``, the same
    numbers; this function is their reference)."""
    return {name: int(np.count_nonzero(code == flt.CODE[name])) for name in FILTERS}


class StereoMatcher:
    """Matcher for one config and rig; Taichi fields are allocated per image size and reused.

    ``focal_px``/``baseline_m`` give the disparity range from the depth range (unless the config
    sets it); ``top_offset_m`` (the top camera's height above the left one) enables trinocular.
    ``fused``: binocular, the filters run inside the SAD kernel's row loop
    (``SadMatcher.run_fused``); False = the SAD kernel, then :class:`~voxwalk.stereo.filters.PostFilter`
    (the same outputs; kept for the A/B timing in ``benchmarks/stereo.py``).
    """

    def __init__(self, cfg: StereoConfig, focal_px: float | None = None, baseline_m: float | None = None,
                 top_offset_m: float | None = None, *, fused: bool = True):
        self.cfg = cfg
        self.fused = bool(fused)
        self.focal_px = focal_px
        self.baseline_m = baseline_m
        self.top_offset_m = top_offset_m
        self.dmin, self.nd = disparity_range(cfg, focal_px, baseline_m)
        self._sad = None
        self._post = None
        self._shape = None

    @property
    def nearest_depth_m(self) -> float | None:
        """The nearest depth [m] the paper matcher can measure (its largest disparity), None
        without the rig's focal length and baseline."""
        if not self.focal_px or not self.baseline_m:
            return None
        return float(self.focal_px) * float(self.baseline_m) / max(self.dmin + self.nd - 1, 1)

    def check_shape(self, shape: tuple[int, int], where: str = "disparity range") -> None:
        """Refuse an image size that the disparity range and the window do not fit (before any work)."""
        H, W = shape[:2]
        if self.dmin + 2 * self.cfg.window_half_px + 1 > W or 2 * self.cfg.window_half_px + 1 > H:
            raise VoxwalkError(f"{where}: d_min {self.dmin} px with window {2 * self.cfg.window_half_px + 1} px "
                               f"does not fit a {W}x{H} image")

    def _ensure(self, shape: tuple[int, int]) -> None:
        self.check_shape(shape)
        H, W = shape
        if self._shape == shape:
            return
        from .sad import SadMatcher

        self._post = flt.PostFilter(H, W)
        if self.cfg.matcher == "paper" and not self.cfg.trinocular:
            self._sad = SadMatcher(H, W, self.cfg.window_half_px, self.dmin, self.nd, bands=self.cfg.bands)
            # pre-filter + texture map fused with building the SAD kernel's inputs (one Taichi pass)
            self._sad.build_prep(self.cfg.prefilter_size_px, self.cfg.prefilter_cap)
            if self.fused:
                self._sad.build_fused()
        self._tri = None
        if self.cfg.matcher == "paper" and self.cfg.trinocular and self.top_offset_m is not None and self.baseline_m:
            from .trinocular import TrinocularSad

            cap = self.cfg.prefilter_cap
            vmax = 2 * cap if cap > 0 else 255
            if TrinocularSad.fits(self.cfg.window_half_px, self.nd, vmax):  # else: the NumPy costs
                self._tri = TrinocularSad(H, W, self.cfg.window_half_px, self.dmin, self.nd,
                                          self.top_offset_m / self.baseline_m, bands=self.cfg.bands, max_value=vmax)
                # pre-filter fused with building the kernel's inputs (one Taichi pass)
                self._tri.build_prep(self.cfg.prefilter_size_px, self.cfg.prefilter_cap)
        self._shape = shape

    def _pool(self):
        if getattr(self, "_executor", None) is None:
            from concurrent.futures import ThreadPoolExecutor

            self._executor = ThreadPoolExecutor(max_workers=2, thread_name_prefix="voxwalk-stereo")
        return self._executor

    def match(self, left: np.ndarray, right: np.ndarray, top: np.ndarray | None = None) -> StereoResult:
        check_pair(left, right)
        cfg = self.cfg
        t0 = time.perf_counter()
        timing: dict[str, float] = {}
        if cfg.matcher != "paper":
            from .opencv_matchers import opencv_match

            disp, _ = opencv_match(left, right, cfg, self.dmin, self.nd)
            code = np.where(np.isfinite(disp), 0, flt.CODE["border"]).astype(np.int32)
            timing["match_s"] = time.perf_counter() - t0
            disp = np.where(code == 0, disp, np.inf).astype(np.float32)
            return StereoResult(disp, code == 0, code, {"invalid": int((code != 0).sum())}, self.dmin, self.nd, timing)
        self._ensure(left.shape)
        if not cfg.trinocular:
            # binocular: texture map and pre-filter window sums (OpenCV box filters) -> [Taichi:
            # pre-filter into the padded SAD inputs; SAD + WTA with (fused) sub-pixel + filters
            # writing the final arrays] -> spike filter (OpenCV, in place)
            s = self._sad
            # OpenCV work in two worker threads: the texture map (beside the pre-filter kernel) and
            # the right image's pre-filter window sums (beside the left's)
            pool = self._pool()
            tex_job = pool.submit(flt.texture_fast, left, cfg.window_half_px) if cfg.texture else None
            if self.fused:
                s.prepare(left, right, pool)
                texture = tex_job.result() if tex_job is not None else None
                filtered = s.run_fused(texture, cfg)
            else:
                s.run_prepared(left, right, pool)
                texture = tex_job.result() if tex_job is not None else None
                filtered = self._post.run(s.costs, texture, cfg)
            timing["sad_s"] = time.perf_counter() - t0
            t1 = time.perf_counter()
            disp, code = flt.finish(filtered, cfg)
            timing["filters_s"] = time.perf_counter() - t1
            timing["match_s"] = time.perf_counter() - t0
            return StereoResult(disp, code == 0, code, filtered.removed(), self.dmin, self.nd, timing)
        return self._match_trinocular(left, right, top, t0, timing)

    def _match_trinocular(self, left, right, top, t0: float, timing: dict) -> StereoResult:
        cfg = self.cfg
        if top is None:
            raise VoxwalkError("trinocular: no top image given (the input has no top camera)")
        if self.top_offset_m is None or not self.baseline_m:
            raise VoxwalkError("trinocular: the top camera offset and the baseline are needed")
        from .trinocular import SCALE, trinocular_costs

        # the texture map on a worker thread; the right and top images' window sums (or pre-filter)
        # on the other, beside the left's
        pool = self._pool()
        tex_job = pool.submit(flt.texture_fast, left, cfg.window_half_px, True) if cfg.texture else None
        if self._tri is not None:  # Taichi kernels: pre-filter + inputs, SAD (the costs of trinocular_costs)
            self._tri.run_prefiltered(left, right, top, pool)
        else:
            if cfg.prefilter_cap > 0:
                jobs = [pool.submit(flt.prefilter, im, cfg.prefilter_size_px, cfg.prefilter_cap) for im in (right, top)]
                left = flt.prefilter(left, cfg.prefilter_size_px, cfg.prefilter_cap)
                right, top = (j.result() for j in jobs)
            costs = trinocular_costs(left, right, top, cfg.window_half_px, self.dmin, self.nd,
                                     self.top_offset_m / self.baseline_m)
        texture = tex_job.result() if tex_job is not None else None
        timing["sad_s"] = time.perf_counter() - t0
        t1 = time.perf_counter()
        if self._tri is not None:
            filtered = self._post.run(self._tri.costs, texture, cfg)
        else:
            filtered = self._post.run_arrays(costs, texture, self.dmin, cfg, pairs=2 * SCALE)
        disp, code = flt.finish(filtered, cfg)
        timing["filters_s"] = time.perf_counter() - t1
        timing["match_s"] = time.perf_counter() - t0
        return StereoResult(disp, code == 0, code, filtered.removed(), self.dmin, self.nd, timing)


_CACHE: dict = {}


def match(left_u8: np.ndarray, right_u8: np.ndarray, cfg: StereoConfig | None = None, top_u8: np.ndarray | None = None,
          *, focal_px: float | None = None, baseline_m: float | None = None,
          top_offset_m: float | None = None) -> StereoResult:
    """Match one rectified pair (grey uint8 (H, W)); matchers are cached per config, rig and size."""
    cfg = cfg or StereoConfig()
    key = (cfg, focal_px, baseline_m, top_offset_m)
    m = _CACHE.get(key)
    if m is None:
        if len(_CACHE) > 4:
            _CACHE.clear()
        m = _CACHE[key] = StereoMatcher(cfg, focal_px, baseline_m, top_offset_m)
    return m.match(left_u8, right_u8, top_u8)
