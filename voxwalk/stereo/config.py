"""StereoConfig: every option of ``voxwalk stereo`` (defaults = the paper's values where it gives them).

Units are in the names: ``_px`` pixels, ``_m`` metres. Thresholds that the paper leaves open
(sharpness, minimum SAD, texture) are set from the motorcycle pair and the simulated rig (see
docs/stereo.md) and stated per window pixel so that they do not change meaning with ``w``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from ..config import check, field

MATCHERS = ("paper", "opencv-bm", "opencv-sgbm")
FILTERS = ("border", "competitive", "limit", "min_sad", "sharpness", "texture", "spike")


@dataclass(frozen=True)
class StereoConfig:
    matcher: Literal["paper", "opencv-bm", "opencv-sgbm"] = field(
        "paper", "paper = SAD + sub-pixel + the seven filters in Taichi; opencv-bm / opencv-sgbm = OpenCV's matchers")
    window_half_px: int = field(15, "half window size w: SAD over a (2w+1)x(2w+1) window [px] (paper: 15)")
    min_depth_m: float = field(1.0, "nearest depth searched [m] (paper: 1 m); sets the largest disparity")
    max_depth_m: float = field(10.0, "farthest depth searched [m] (paper: 10 m); sets the smallest disparity")
    min_disparity_px: int | None = field(None, "smallest disparity searched [px]; overrides max_depth_m")
    num_disparities: int | None = field(None, "number of disparities searched; overrides min_depth_m")
    prefilter_cap: int = field(31, "pre-filter both images like StereoBM: clip(I - local mean, -cap, cap); 0 = raw intensities as in the paper")
    prefilter_size_px: int = field(15, "window of the pre-filter's local mean [px] (odd)")
    subpixel: bool = field(True, "quadratic (parabola) fit around the SAD minimum (paper III-B-1)")
    competitive: bool = field(True, "competitive filter: per scan line keep only the best left pixel for each right pixel")
    limit: bool = field(True, "limit filter: drop minima at the ends of the disparity range")
    min_sad: bool = field(True, "minimum-SAD filter: drop matches whose SAD is too large")
    min_sad_thd: float = field(9.5, "minimum-SAD threshold: mean absolute difference per window pixel [grey levels, after the pre-filter]")
    sharpness: bool = field(True, "sharpness filter, eq. (2): drop flat minima")
    sharp_thd: float = field(0.1, "Sharp_thd of eq. (2): minimum sharpness 1 - S(d)/mean(S(d-1), S(d+1)), for a "
                                  "window of sharp_ref_window_px (see sharp_thd_effective)")
    sharp_ref_window_px: int | None = field(
        15, "window side [px] for which sharp_thd holds; for a (2w+1) window the threshold is scaled by "
        "sharp_ref_window_px / (2w+1), since larger windows give flatter SAD minima (null = sharp_thd as it is)")
    texture: bool = field(True, "texture mask filter: drop pixels whose window has too little intensity variation")
    texture_thd: float = field(0.3, "texture threshold: mean |intensity gradient| along the epipolar line(s) in the window [grey levels/px]")
    spike: bool = field(True, "spike filter: drop small regions bounded by disparity jumps")
    spike_area_px: int = field(300, "Spike_area: regions with fewer pixels are removed (paper: 300)")
    spike_thd_px: float = field(5.0, "Spike_thd: disparity jump that bounds a region [px] (paper: 5)")
    trinocular: bool = field(False, "add the top camera: sum the horizontal and vertical pairs' SAD per depth hypothesis")
    bands: int | None = field(None, "row bands matched in parallel by the Taichi kernel (default: number of CPU threads)")
    write_cloud: bool = field(False, "also write a PLY point cloud per frame (Open3D)")
    max_range_m: float | None = field(None, "depth beyond this is written as inf [m] (default: no limit)")

    def __post_init__(self) -> None:
        check(self.matcher in MATCHERS, "matcher", f"one of {', '.join(MATCHERS)}", self.matcher)
        check(1 <= self.window_half_px <= 40, "window_half_px", "an integer in 1..40", self.window_half_px)
        check(self.min_depth_m > 0, "min_depth_m", "> 0", self.min_depth_m)
        check(self.max_depth_m > self.min_depth_m, "max_depth_m", f"> min_depth_m ({self.min_depth_m})", self.max_depth_m)
        if self.min_disparity_px is not None:
            check(self.min_disparity_px >= 0, "min_disparity_px", ">= 0", self.min_disparity_px)
        if self.num_disparities is not None:
            check(2 <= self.num_disparities <= 1024, "num_disparities", "an integer in 2..1024", self.num_disparities)
        check(0 <= self.prefilter_cap <= 127, "prefilter_cap", "an integer in 0..127", self.prefilter_cap)
        check(self.prefilter_size_px >= 3 and self.prefilter_size_px % 2 == 1, "prefilter_size_px", "an odd integer >= 3",
              self.prefilter_size_px)
        check(self.min_sad_thd > 0, "min_sad_thd", "> 0", self.min_sad_thd)
        check(0 <= self.sharp_thd < 1, "sharp_thd", "in [0, 1)", self.sharp_thd)
        check(self.sharp_ref_window_px is None or self.sharp_ref_window_px >= 1, "sharp_ref_window_px",
              "null or a window side >= 1 px", self.sharp_ref_window_px)
        check(self.texture_thd >= 0, "texture_thd", ">= 0", self.texture_thd)
        check(self.spike_area_px >= 1, "spike_area_px", ">= 1", self.spike_area_px)
        check(self.spike_thd_px > 0, "spike_thd_px", "> 0", self.spike_thd_px)
        if self.bands is not None:
            check(1 <= self.bands <= 256, "bands", "an integer in 1..256", self.bands)
        if self.max_range_m is not None:
            check(self.max_range_m > 0, "max_range_m", "> 0", self.max_range_m)

    @property
    def sharp_thd_effective(self) -> float:
        """The sharpness threshold applied at this window size (eq. 2)."""
        if self.sharp_ref_window_px is None:
            return self.sharp_thd
        return self.sharp_thd * self.sharp_ref_window_px / (2 * self.window_half_px + 1)


def disparity_range(cfg: StereoConfig, focal_px: float | None, baseline_m: float | None) -> tuple[int, int]:
    """(min_disparity_px, num_disparities) from the config, or from the depth range and the rig.

    d = f B / Z: the farthest depth gives the smallest disparity (rounded down), the nearest the
    largest (rounded up).
    """
    import math

    from ..errors import VoxwalkError

    dmin = cfg.min_disparity_px
    nd = cfg.num_disparities
    if dmin is None or nd is None:
        if focal_px is None or baseline_m is None:
            raise VoxwalkError("disparity range: give --min-disparity and --num-disparities (no rig to derive it from)")
        fb = float(focal_px) * float(baseline_m)
        if dmin is None:
            dmin = int(math.floor(fb / cfg.max_depth_m))
        if nd is None:
            nd = int(math.ceil(fb / cfg.min_depth_m)) - dmin + 1
    return int(dmin), int(nd)
