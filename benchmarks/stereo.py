"""Stereo benchmark: accuracy (motorcycle pair, captured gates frames) and speed vs cv2.StereoBM.

Usage: python benchmarks/stereo.py [--repeats N] [--quick] [--speed-only] [--figures]

Accuracy: density and Middlebury metrics (bad-2.0 over valid pixels, ...) of the paper matcher
(SAD + sub-pixel + the seven filters) against OpenCV BM and SGBM at the same window size, on
``skimage.data.stereo_motorcycle()`` (real, with ground truth) and on the frames of
``datasets/sample_gates`` (simulated, exact depth), when present.

Speed: 616x472 grey pair, w = 15 (31x31 blocks), the default rig's 1-10 m range (f = 1047.4 px,
B = 0.144 m: disparities 15..151, 137 of them), against cv2.StereoBM(blockSize 31,
numDisparities 144) on the same images in the same process after warm-up, interleaved, median
over the repeats. Reported: (a) wall time with all threads (noisy on a shared machine), (b)
CPU time with one thread each (cv2.setNumThreads(1), one Taichi band), the steadier figure.
Taichi compile time (first call) is reported apart. Also timed in turn: the filters fused into
the SAD kernel's row loop (the default) against the SAD kernel + the post kernel, and the SAD
kernel's vector width. Also timed: the trinocular full chain
(Taichi trinocular costs + filters, top camera 70 mm above) and the NumPy trinocular costs it
replaced. The last line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _grey(img):
    import cv2

    return cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)


def accuracy_rows(quick: bool) -> list[dict]:
    from skimage import data

    from voxwalk.formats.dataset import Dataset
    from voxwalk.stereo.config import StereoConfig
    from voxwalk.stereo.metrics import depth_to_disparity, disparity_metrics
    from voxwalk.stereo.pipeline import match, rig_geometry

    rows = []
    l, r, gt = data.stereo_motorcycle()
    l, r = _grey(l), _grey(r)
    for w in ((7,) if quick else (7, 15)):
        for m in ("paper", "opencv-bm", "opencv-sgbm"):
            cfg = StereoConfig(matcher=m, window_half_px=w, min_disparity_px=0, num_disparities=80)
            res = match(l, r, cfg)
            met = disparity_metrics(res.disparity_px, gt)
            rows.append({"data": "motorcycle", "w": w, "matcher": m, **met})
    ds_path = ROOT / "datasets" / "sample_gates"
    if ds_path.is_dir():
        ds = Dataset(ds_path)
        rig = rig_geometry(ds)
        for m in ("paper", "opencv-bm", "opencv-sgbm"):
            cfg = StereoConfig(matcher=m)
            mets = []
            for i in range(len(ds)):
                res = match(ds.image(i, "left"), ds.image(i, "right"), cfg, focal_px=rig["focal_px"],
                            baseline_m=rig["baseline_m"])
                g = depth_to_disparity(ds.depth(i), rig["focal_px"], rig["baseline_m"])
                mets.append(disparity_metrics(res.disparity_px, g))
            avg = {k: float(np.mean([x[k] for x in mets])) for k in mets[0]}
            rows.append({"data": f"sample_gates ({len(ds)} frames)", "w": cfg.window_half_px, "matcher": m, **avg})
    return rows


def speed(repeats: int) -> dict:
    import cv2
    from skimage import data

    from voxwalk.backend import ensure_taichi
    from voxwalk.stereo.config import StereoConfig, disparity_range
    from voxwalk.stereo.pipeline import StereoMatcher
    from voxwalk.stereo.sad import SadMatcher

    ti = ensure_taichi()
    H, W = 472, 616
    l, r, _ = data.stereo_motorcycle()
    l = cv2.resize(_grey(l), (W, H), interpolation=cv2.INTER_AREA)
    r = cv2.resize(_grey(r), (W, H), interpolation=cv2.INTER_AREA)
    f_px, b_m = 1047.4, 0.144
    cfg = StereoConfig()
    dmin, nd = disparity_range(cfg, f_px, b_m)
    # the paper's pair at this scale has smaller disparities; the timing does not depend on content
    t = time.perf_counter()
    full = StereoMatcher(cfg, f_px, b_m)
    full.match(l, r)
    compile_s = time.perf_counter() - t
    bm = cv2.StereoBM_create(numDisparities=(nd + 15) // 16 * 16, blockSize=31)
    bm.setMinDisparity(dmin)
    bm.compute(l, r)
    sad = full._sad
    t_full, t_sad, t_bm = [], [], []
    for _ in range(repeats):
        t = time.perf_counter()
        full.match(l, r)
        t_full.append(time.perf_counter() - t)
        t = time.perf_counter()
        sad.run(l, r)
        ti.sync()
        t_sad.append(time.perf_counter() - t)
        t = time.perf_counter()
        bm.compute(l, r)
        t_bm.append(time.perf_counter() - t)
    # one thread each, CPU time (robust to other processes on a shared machine)
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    one = SadMatcher(H, W, cfg.window_half_px, dmin, nd, bands=1)
    one.run(l, r)
    full1 = StereoMatcher(StereoConfig(bands=1), f_px, b_m)
    full1.match(l, r)
    c_full, c_sad, c_bm = [], [], []
    for _ in range(repeats):
        t = time.process_time()
        full1.match(l, r)
        c_full.append(time.process_time() - t)
        t = time.process_time()
        one.run(l, r)
        ti.sync()
        c_sad.append(time.process_time() - t)
        t = time.process_time()
        bm.compute(l, r)
        c_bm.append(time.process_time() - t)
    # trinocular full chain (Taichi costs + filters), the top camera 70 mm above the left one; the
    # top image is the left one moved down by the vertical disparity of the scene's middle depth
    # (the timing does not depend on content). NumPy costs (the reference) timed twice.
    from voxwalk.stereo.trinocular import trinocular_costs

    top = np.roll(l, 20, axis=0)
    tri_reps = max(3, repeats // 3)
    c_tri = []
    tri1 = StereoMatcher(StereoConfig(bands=1, trinocular=True), f_px, b_m, 0.07)
    tri1.match(l, r, top)
    for _ in range(tri_reps):
        t = time.process_time()
        tri1.match(l, r, top)
        c_tri.append(time.process_time() - t)
    cv2.setNumThreads(threads)
    tri = StereoMatcher(StereoConfig(trinocular=True), f_px, b_m, 0.07)
    t = time.perf_counter()
    tri.match(l, r, top)
    tri_compile_s = time.perf_counter() - t
    t_tri, t_tri_np = [], []
    for _ in range(tri_reps):
        t = time.perf_counter()
        tri.match(l, r, top)
        t_tri.append(time.perf_counter() - t)
    for _ in range(2):
        t = time.perf_counter()
        trinocular_costs(l, r, top, cfg.window_half_px, dmin, nd, 0.07 / b_m)
        t_tri_np.append(time.perf_counter() - t)
    # the SAD kernel's vector width: the default (16 int32 lanes) against 8 lanes, timed in turn
    wide = SadMatcher(H, W, cfg.window_half_px, dmin, nd, lanes=8)
    wide.run(l, r)
    t_l16, t_l8 = [], []
    for _ in range(repeats):
        for m, acc in ((sad, t_l16), (wide, t_l8)):
            t = time.perf_counter()
            m.run(l, r)
            ti.sync()
            acc.append(time.perf_counter() - t)
    # the filters inside the SAD kernel's row loop (the default) against the SAD kernel followed by
    # the post kernel, full matches timed in turn
    unfused = StereoMatcher(cfg, f_px, b_m, fused=False)
    unfused.match(l, r)
    t_fused, t_unfused = [], []
    for _ in range(repeats):
        for m, acc in ((full, t_fused), (unfused, t_unfused)):
            t = time.perf_counter()
            m.match(l, r)
            acc.append(time.perf_counter() - t)
    med = lambda v: float(np.median(v))  # noqa: E731
    return {"size": f"{W}x{H}", "window": 31, "lanes": sad.layout.lanes,
            "wall_fused_ms": 1e3 * med(t_fused), "wall_unfused_ms": 1e3 * med(t_unfused),
            "ratio_fused_vs_unfused": med(t_fused) / med(t_unfused),
            "wall_sad_lanes_ms": 1e3 * med(t_l16), "wall_sad_8_lanes_ms": 1e3 * med(t_l8),
            "ratio_sad_lanes_vs_8": med(t_l16) / med(t_l8), "min_disparity_px": dmin, "num_disparities": nd,
            "compile_and_first_s": compile_s,
            "wall_paper_full_ms": 1e3 * med(t_full), "wall_paper_sad_ms": 1e3 * med(t_sad), "wall_bm_ms": 1e3 * med(t_bm),
            "cpu1_paper_full_ms": 1e3 * med(c_full), "cpu1_paper_sad_ms": 1e3 * med(c_sad), "cpu1_bm_ms": 1e3 * med(c_bm),
            "ratio_wall_full": med(t_full) / med(t_bm), "ratio_cpu1_full": med(c_full) / med(c_bm),
            "ratio_cpu1_sad": med(c_sad) / med(c_bm),
            "wall_min_paper_full_ms": 1e3 * min(t_full), "wall_min_bm_ms": 1e3 * min(t_bm),
            "ratio_wall_min_full": min(t_full) / min(t_bm),
            "wall_trinocular_full_ms": 1e3 * med(t_tri), "cpu1_trinocular_full_ms": 1e3 * med(c_tri),
            "wall_trinocular_numpy_costs_ms": 1e3 * med(t_tri_np), "trinocular_compile_and_first_s": tri_compile_s,
            "load_average_1min": float(open("/proc/loadavg").read().split()[0]) if Path("/proc/loadavg").exists() else None,
            "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}


def figures(out_dir: Path) -> list[Path]:
    """docs/images/stereo_*.png: a gates frame (left, paper, StereoBM) and the horizontal-stripes case."""
    import cv2

    from voxwalk.formats.atomic import atomic_write_image
    from voxwalk.formats.dataset import Dataset
    from voxwalk.stereo.config import StereoConfig
    from voxwalk.stereo.pipeline import colorize, match, rig_geometry

    written = []
    ds_path = ROOT / "datasets" / "sample_gates"
    if ds_path.is_dir():
        ds = Dataset(ds_path)
        rig = rig_geometry(ds)
        i = min(1, len(ds) - 1)
        left, right = ds.image(i, "left"), ds.image(i, "right")
        tiles = [cv2.cvtColor(left, cv2.COLOR_GRAY2RGB)]
        lo = hi = None
        for m in ("paper", "opencv-bm"):
            res = match(left, right, StereoConfig(matcher=m), focal_px=rig["focal_px"], baseline_m=rig["baseline_m"])
            if lo is None:  # one colour scale for both, from the paper matcher's disparities
                lo, hi = np.percentile(res.disparity_px[res.valid], [1, 99])
            tiles.append(colorize(res.disparity_px, lo, hi))
        img = np.concatenate(tiles, axis=1)
        img = cv2.resize(img, (img.shape[1] // 3, img.shape[0] // 3), interpolation=cv2.INTER_AREA)
        written.append(atomic_write_image(out_dir / "stereo_gates.png", img))
    # horizontal stripes: binocular vs trinocular
    rng = np.random.default_rng(0)
    H, W, d, ratio = 120, 160, 12, 0.5
    profile = cv2.GaussianBlur(rng.uniform(0, 255, (H + 40, 1)).astype(np.float32), (1, 0), 1.2).ravel()
    ys = np.arange(H)
    scene = profile[20 + ys][:, None] * np.ones((1, W + 40))
    u8 = lambda a: np.clip(np.rint(a + rng.normal(0, 1.0, a.shape)), 0, 255).astype(np.uint8)  # noqa: E731
    left, right = u8(scene[:, 20:20 + W]), u8(scene[:, 20 + d:20 + d + W])
    top = u8(profile[20 + ys - int(d * ratio)][:, None] * np.ones((1, W)))
    base = dict(window_half_px=4, min_disparity_px=4, num_disparities=20, spike_area_px=50)
    tiles = [cv2.cvtColor(left, cv2.COLOR_GRAY2RGB)]
    for tri in (False, True):
        res = match(left, right, StereoConfig(**base, trinocular=tri), top, baseline_m=0.144, top_offset_m=0.072)
        tiles.append(colorize(res.disparity_px, 4, 23))
    written.append(atomic_write_image(out_dir / "stereo_stripes.png", np.concatenate(tiles, axis=1)))
    return written


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--quick", action="store_true", help="motorcycle at w = 7 only, 5 repeats")
    ap.add_argument("--figures", action="store_true", help="also write docs/images/stereo_*.png")
    ap.add_argument("--speed-only", action="store_true", help="skip the accuracy table")
    args = ap.parse_args()
    if args.figures:
        for p in figures(ROOT / "docs" / "images"):
            print(f"wrote {p}")
    repeats = 5 if args.quick else args.repeats
    rows = [] if args.speed_only else accuracy_rows(args.quick)
    keys = ["density_pct", "bad_2_pct", "bad_1_pct", "invalid_pct", "avgerr_px", "rms_px"]
    print(f"{'data':26s}{'w':>3s}  {'matcher':12s}" + "".join(f"{k:>13s}" for k in keys))
    for row in rows:
        print(f"{row['data']:26s}{row['w']:3d}  {row['matcher']:12s}" + "".join(f"{row[k]:13.2f}" for k in keys))
    sp = speed(repeats)
    print()
    print(f"speed {sp['size']}, 31x31 window, disparities {sp['min_disparity_px']}..{sp['min_disparity_px'] + sp['num_disparities'] - 1}"
          f" ({sp['num_disparities']}), median of {repeats}")
    print(f"{'':28s}{'paper (all filters)':>20s}{'paper SAD+WTA':>15s}{'StereoBM':>10s}{'ratio full/BM':>15s}")
    print(f"{'wall, all threads [ms]':28s}{sp['wall_paper_full_ms']:20.1f}{sp['wall_paper_sad_ms']:15.1f}{sp['wall_bm_ms']:10.1f}"
          f"{sp['ratio_wall_full']:15.2f}")
    print(f"{'CPU, one thread [ms]':28s}{sp['cpu1_paper_full_ms']:20.1f}{sp['cpu1_paper_sad_ms']:15.1f}{sp['cpu1_bm_ms']:10.1f}"
          f"{sp['ratio_cpu1_full']:15.2f}")
    print(f"{'wall, best of the repeats':28s}{sp['wall_min_paper_full_ms']:20.1f}{'':15s}{sp['wall_min_bm_ms']:10.1f}"
          f"{sp['ratio_wall_min_full']:15.2f}")
    print(f"{'trinocular full chain [ms]':28s}{sp['wall_trinocular_full_ms']:20.1f} wall, "
          f"{sp['cpu1_trinocular_full_ms']:.1f} CPU one thread; NumPy trinocular costs alone "
          f"{sp['wall_trinocular_numpy_costs_ms']:.0f} ms wall (Taichi compile + first frame "
          f"{sp['trinocular_compile_and_first_s']:.2f} s)")
    print(f"{'SAD+WTA vector width':28s}{sp['lanes']} lanes {sp['wall_sad_lanes_ms']:.1f} ms against 8 lanes "
          f"{sp['wall_sad_8_lanes_ms']:.1f} ms (ratio {sp['ratio_sad_lanes_vs_8']:.2f}, timed in turn)")
    print(f"{'filters fused in SAD kernel':28s}{sp['wall_fused_ms']:.1f} ms against SAD kernel + post kernel "
          f"{sp['wall_unfused_ms']:.1f} ms (ratio {sp['ratio_fused_vs_unfused']:.2f}, full matches timed in turn)")
    print(f"Taichi compile + first frame: {sp['compile_and_first_s']:.2f} s; peak RSS {sp['peak_rss_mib']:.0f} MiB; "
          f"load average {sp['load_average_1min']}")
    paper = {(r_["data"], r_["w"]): r_ for r_ in rows if r_["matcher"] == "paper"}
    bmrow = {(r_["data"], r_["w"]): r_ for r_ in rows if r_["matcher"] == "opencv-bm"}
    acc = {f"{d}/w{w}": {"paper_density_pct": p["density_pct"], "paper_bad2_pct": p["bad_2_pct"],
                         "bm_density_pct": bmrow[(d, w)]["density_pct"], "bm_bad2_pct": bmrow[(d, w)]["bad_2_pct"]}
           for (d, w), p in paper.items()}
    print(json.dumps({"benchmark": "stereo", "baseline": "cv2.StereoBM", "ratio": sp["ratio_wall_full"],
                      "ratio_cpu_one_thread": sp["ratio_cpu1_full"], "speed": sp, "accuracy": acc}))


if __name__ == "__main__":
    main()
