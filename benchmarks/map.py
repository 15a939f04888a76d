"""Per-frame map update on the paper's grid vs OctoMap, same frame, same process.

Grid: configs/map/paper.yaml (2 cm, 251 x 101 x 101 = 2,560,451 voxels, the paper's Fig. 6
space). Frame: a 616 x 472 exact depth image of the gates scene (frame 0 of datasets/sample_gates
when present, otherwise the same view ray-cast in NumPy). Timed after warm-up:

* voxwalk ``MapAccumulator.integrate`` (input checks + depth upload + Taichi kernel + sync);
* the NumPy reference of the same rules (:mod:`voxwalk.mapping.reference`);
* OctoMap (octomap-python) ``OcTree(0.02).insertPointCloud`` of the same frame's points (every
  finite pixel back-projected to the world), with full rays, and limited to the grid's bounding
  box (``useBBXLimit``);
* the walking map of configs/map/gates.yaml (band 2-4 m);
* a 20 m x 20 m x 2 m map at 2 cm around the camera (x, y -10..10 m, z 0..2 m: 1001 x 1001 x 101 =
  101,202,101 voxels, 386 MiB), the same frame: ``integrate`` with the frustum window (band 2-4 m
  and the online loop's 2-5 m), the same with ``frustum_window=False`` (every column: the cost
  before the window), and ``to_gridmap()`` of the whole grid vs of ``seen_window``.

Usage: ``.venv/bin/python benchmarks/map.py [--repeats 30] [--octomap-repeats 2] [--no-big-map]``.
The last line printed is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def load_frame():
    from voxwalk.formats.dataset import Dataset, is_dataset

    ds_path = ROOT / "datasets" / "sample_gates"
    if is_dataset(ds_path):
        ds = Dataset(ds_path)
        return ds.depth(0), ds.K("left"), ds.world_from_cam(0, "left"), f"{ds_path.relative_to(ROOT)} frame 0"
    from voxwalk.geometry import camera_pose, intrinsics, view_pitch_rad
    from voxwalk.mapping.synthetic import render_depth
    from voxwalk.scene import load_scene, scene_boxes

    K = intrinsics(616, 472, np.radians(25.4))
    pitch, _ = view_pitch_rad(1.69, 1.55, np.radians(25.4))
    T = camera_pose(np.array([0.0, 0.0, 1.55]), 0.0, pitch)
    return render_depth(K, 616, 472, T, scene_boxes(load_scene("gates"))), K, T, "gates scene, NumPy ray cast"


CPU_TIMES: dict[int, np.ndarray] = {}


def timed(fn, n):
    """Wall times [s] of n calls; the process CPU times go to CPU_TIMES[id(result)]."""
    ts, cs = [], []
    for _ in range(n):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        ts.append(time.perf_counter() - t0)
        cs.append(time.process_time() - c0)
    out = np.asarray(ts)
    CPU_TIMES[id(out)] = np.asarray(cs)
    return out


def cpu_ms(t: np.ndarray) -> float:
    return 1e3 * float(np.median(CPU_TIMES[id(t)]))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--octomap-repeats", type=int, default=2)
    ap.add_argument("--no-big-map", action="store_true", help="skip the 20 m x 20 m map rows (386 MiB + 483 MiB)")
    args = ap.parse_args()

    from voxwalk.backend import ensure_taichi
    from voxwalk.config import resolve
    from voxwalk.geometry import backproject, transform_points
    from voxwalk.mapping.config import MapConfig
    from voxwalk.mapping.kernels import MapAccumulator, accumulate_kernel
    from voxwalk.mapping.reference import ReferenceAccumulator

    ti = ensure_taichi()
    cfg = resolve(MapConfig, ROOT / "configs" / "map" / "paper.yaml", {"render": False})
    spec = cfg.grid_spec()
    depth, K, T, source = load_frame()
    h, w = depth.shape

    acc = MapAccumulator(spec, cfg, image_size=(w, h))
    t0 = time.perf_counter()
    acc.integrate(depth, K, T)
    acc.sync()
    first_ms = 1e3 * (time.perf_counter() - t0)
    for _ in range(3):
        acc.integrate(depth, K, T)
    acc.sync()

    def update():
        acc.integrate(depth, K, T)
        acc.sync()

    vox = timed(update, args.repeats)
    paper_window = acc.last_window

    facc = MapAccumulator(spec, cfg, image_size=(w, h), frustum_window=False)  # the cost before the window
    facc.integrate(depth, K, T)
    facc.sync()

    def fupdate():
        facc.integrate(depth, K, T)
        facc.sync()

    vox_full = timed(fupdate, args.repeats)
    del facc
    kargs = acc._prepare(depth, K, T, "depth")
    kwin = acc._window_args()

    def kernel_only():
        accumulate_kernel(acc.state, acc.depth, *kargs, *kwin)
        ti.sync()

    kern = timed(kernel_only, args.repeats)

    # reading the map back (the online loop does it every view)
    from voxwalk.mapping.grid import GridMap
    from voxwalk.mapping.kernels import unpack_state

    def previous_to_gridmap():  # what to_gridmap() did before the column kernel
        labels, o, v = unpack_state(acc.state.to_numpy())
        return GridMap(spec, labels, o, v, cfg.p_thd)

    tg_new = timed(acc.to_gridmap, max(3, args.repeats // 3))
    tg_old = timed(previous_to_gridmap, max(3, args.repeats // 3))

    # the walking map of configs/map/gates.yaml (7 m deep, accumulated 2-4 m in front only)
    wcfg = resolve(MapConfig, ROOT / "configs" / "map" / "gates.yaml", {"render": False})
    wspec = wcfg.grid_spec()
    wacc = MapAccumulator(wspec, wcfg, image_size=(w, h))
    wacc.integrate(depth, K, T)
    wacc.sync()

    def wupdate():
        wacc.integrate(depth, K, T)
        wacc.sync()

    walk = timed(wupdate, args.repeats)
    del wacc

    # a 20 m x 20 m x 2 m map at 2 cm around the camera: the cost follows the view, not the area
    big_rows, big = [], {}
    if not args.no_big_map:
        for band in ((2.0, 4.0), (2.0, 5.0)):
            bcfg = MapConfig(bounds_min_m=(-10.0, -10.0, 0.0), bounds_max_m=(10.0, 10.0, 2.0), resolution_m=0.02,
                             band_min_m=band[0], band_max_m=band[1], render=False)
            bspec = bcfg.grid_spec()
            for window in (True, False):
                if not window and band[1] != 4.0:
                    continue
                bacc = MapAccumulator(bspec, bcfg, image_size=(w, h), frustum_window=window)
                bacc.integrate(depth, K, T)
                bacc.sync()

                def bupdate():
                    bacc.integrate(depth, K, T)
                    bacc.sync()

                key = f"{band[0]:g}-{band[1]:g}" + ("" if window else " every column")
                big[key] = timed(bupdate, args.repeats)
                big_rows.append((f"20 m map {'x'.join(map(str, bspec.shape))}, band {band[0]:g}-{band[1]:g} m, "
                                 + ("frustum window" if window else "every column"), big[key]))
                if window and band[1] == 4.0:
                    # the same frame seen from elsewhere: the camera yawed 45 deg and moved to (5, 5)
                    from voxwalk.geometry import make_transform, rot_z

                    Ty = make_transform(rot_z(np.radians(45.0)), [5.0, 5.0, 0.0]) @ T
                    bacc.integrate(depth, K, Ty)

                    def bupdate_yaw():
                        bacc.integrate(depth, K, Ty)
                        bacc.sync()

                    big["2-4 yaw 45"] = timed(bupdate_yaw, args.repeats)
                    yw = bacc.last_window
                    big_rows.append((f"  same, camera yawed 45 deg at (5, 5) m: {yw[1] - yw[0]}x{yw[3] - yw[2]} columns",
                                     big["2-4 yaw 45"]))
                    bacc.reset()  # seen_window: the one view's again
                    bacc.integrate(depth, K, T)
                    big_window, seen = bacc.last_window, bacc.seen_window
                    big["to_gridmap seen_window"] = timed(lambda: bacc.to_gridmap(window=seen), 5)
                    big["to_gridmap whole"] = timed(lambda: bacc.to_gridmap(), 3)
                    big_rows.append((f"  to_gridmap(window=seen_window) {seen[1] - seen[0]}x"
                                     f"{seen[3] - seen[2]} columns", big["to_gridmap seen_window"]))
                    big_rows.append(("  to_gridmap() whole 20 m map (483 MiB of arrays)", big["to_gridmap whole"]))
                del bacc

    ref = ReferenceAccumulator(spec, cfg.band_m)
    ref.integrate(depth, K, T)
    ref_t = timed(lambda: ref.integrate(depth, K, T), 2)

    import octomap

    pts_cam = backproject(K, depth).reshape(-1, 3)
    pts_cam = pts_cam[np.isfinite(pts_cam[:, 2])]
    pts = np.ascontiguousarray(transform_points(T, pts_cam), dtype=np.float64)
    origin = np.ascontiguousarray(T[:3, 3], dtype=np.float64)

    tree = octomap.OcTree(spec.resolution_m)
    tree.insertPointCloud(pts, origin)  # warm-up (and allocates the touched nodes)
    octo = timed(lambda: tree.insertPointCloud(pts, origin), args.octomap_repeats)
    octo_leaves = tree.getNumLeafNodes()
    octo_bytes = tree.memoryUsage()

    tree_b = octomap.OcTree(spec.resolution_m)
    lo = np.asarray(spec.origin_m) - spec.resolution_m / 2
    hi = spec.bounds_max_m + spec.resolution_m / 2
    tree_b.setBBXMin(lo.astype(np.float64))
    tree_b.setBBXMax(hi.astype(np.float64))
    tree_b.useBBXLimit(True)
    tree_b.insertPointCloud(pts, origin)
    octo_bbx = timed(lambda: tree_b.insertPointCloud(pts, origin), args.octomap_repeats)

    v_ms = 1e3 * np.median(vox)
    rows = [
        ("voxwalk integrate (checks+upload+kernel)", vox),
        (f"  frustum window {paper_window[1] - paper_window[0]}x{paper_window[3] - paper_window[2]} of "
         f"{spec.shape[0]}x{spec.shape[1]} columns; every column:", vox_full),
        ("voxwalk Taichi kernel only", kern),
        ("to_gridmap() (column-kernel unpack into NumPy)", tg_new),
        ("  field.to_numpy() + unpack_state (previous to_gridmap)", tg_old),
        ("NumPy reference (same rules)", ref_t),
        ("OctoMap insertPointCloud, full rays", octo),
        ("OctoMap insertPointCloud, grid BBX limit", octo_bbx),
        (f"walking map gates.yaml {'x'.join(map(str, wspec.shape))}, band 2-4 m", walk),
    ] + big_rows
    print(f"frame: {source}, {w}x{h} px, {len(pts):,} points; grid {'x'.join(map(str, spec.shape))} = "
          f"{spec.num_voxels:,} voxels at {spec.resolution_m} m; Taichi {ti.__version__} on "
          f"{ti.lang.impl.current_cfg().arch.name}")
    import os

    load = os.getloadavg()[0]
    print(f"machine: {os.cpu_count()} cores, 1-min load average {load:.2f} at the end (other processes slow "
          f"every row alike; the min column is the least disturbed run)")
    ncpu = os.cpu_count() or 1
    print(f"{'what':<62}{'median ms':>10}{'min ms':>9}{'max ms':>9}{'CPU ms':>9}{'x voxwalk':>10}")
    for name, t in rows:
        med = 1e3 * float(np.median(t))
        print(f"{name:<62}{med:>10.1f}{1e3 * t.min():>9.1f}{1e3 * t.max():>9.1f}{cpu_ms(t):>9.1f}{med / v_ms:>10.1f}")
    print(f"(CPU ms: process CPU time per call, all threads; divided by the {ncpu} cores it is what a "
          f"quiet machine would take: voxwalk update {cpu_ms(vox) / ncpu:.1f} ms, OctoMap is single-threaded)")
    print(f"first update (compile + run): {first_ms:.0f} ms; paper (Pentium4 3.06 GHz x2): 1300 ms")
    print(f"memory: voxwalk {MapAccumulator.bytes_per_voxel} B/voxel = {spec.num_voxels * 4 / 2**20:.1f} MiB "
          f"(paper: 4 B, ~10 MB); OctoMap {octo_bytes / 2**20:.1f} MiB for {octo_leaves:,} leaves "
          f"({octo_bytes / max(octo_leaves, 1):.1f} B/leaf)")
    if big:
        b4 = big["2-4"]
        b_ms = 1e3 * float(np.median(b4))
        print(f"20 m x 20 m x 2 m map at 2 cm, band 2-4 m: < 20 ms per update: wall {'met' if b_ms < 20 else 'NOT met'}"
              f" ({b_ms:.1f} ms at load {os.getloadavg()[0]:.1f}), CPU {'met' if cpu_ms(b4) < 20 else 'NOT met'} "
              f"({cpu_ms(b4):.1f} ms, all threads); window {big_window[1] - big_window[0]}x"
              f"{big_window[3] - big_window[2]} of 1001x1001 columns; every column: "
              f"{1e3 * float(np.median(big['2-4 every column'])):.1f} ms wall, {cpu_ms(big['2-4 every column']):.1f} ms CPU)")
    speedup = float(np.median(octo) / np.median(vox))
    speedup_bbx = float(np.median(octo_bbx) / np.median(vox))
    print(f"goals: < 20 ms per update: {'met' if v_ms < 20 else 'NOT met'} ({v_ms:.1f} ms); "
          f">= 20x faster than OctoMap: {'met' if speedup >= 20 else 'NOT met'} ({speedup:.1f}x full rays, "
          f"{speedup_bbx:.1f}x BBX-limited; in CPU time {cpu_ms(octo) / cpu_ms(vox):.0f}x and "
          f"{cpu_ms(octo_bbx) / cpu_ms(vox):.0f}x)")
    print(json.dumps({
        "benchmark": "map", "frame": source, "image_px": [w, h], "points": int(len(pts)),
        "grid_shape": list(spec.shape), "voxels": spec.num_voxels, "resolution_m": spec.resolution_m,
        "update_ms_median": v_ms, "update_ms_min": 1e3 * float(vox.min()), "update_cpu_ms": cpu_ms(vox),
        "update_cpu_ms_per_core": cpu_ms(vox) / ncpu, "walking_map_shape": list(wspec.shape),
        "walking_map_update_ms_median": 1e3 * float(np.median(walk)), "walking_map_cpu_ms": cpu_ms(walk),
        "octomap_cpu_ms": cpu_ms(octo), "octomap_bbx_cpu_ms": cpu_ms(octo_bbx),
        "ratio_vs_octomap_cpu": cpu_ms(octo) / cpu_ms(vox), "ratio_vs_octomap_bbx_cpu": cpu_ms(octo_bbx) / cpu_ms(vox),
        "update_ms_p90": 1e3 * float(np.percentile(vox, 90)),
        "update_every_column_ms_median": 1e3 * float(np.median(vox_full)), "update_every_column_cpu_ms": cpu_ms(vox_full),
        "paper_grid_window_columns": list(paper_window), "load_average_1min": load,
        "kernel_ms_median": 1e3 * float(np.median(kern)), "first_update_ms": first_ms,
        "numpy_reference_ms": 1e3 * float(np.median(ref_t)),
        "octomap_ms_median": 1e3 * float(np.median(octo)), "octomap_bbx_ms_median": 1e3 * float(np.median(octo_bbx)),
        "to_gridmap_ms_median": 1e3 * float(np.median(tg_new)), "to_gridmap_cpu_ms": cpu_ms(tg_new),
        "previous_to_gridmap_ms_median": 1e3 * float(np.median(tg_old)), "previous_to_gridmap_cpu_ms": cpu_ms(tg_old),
        "bytes_per_voxel": MapAccumulator.bytes_per_voxel, "octomap_bytes": int(octo_bytes),
        "octomap_leaves": int(octo_leaves), "paper_ms": 1300.0,
        "ratio_vs_octomap": speedup, "ratio_vs_octomap_bbx": speedup_bbx,
        "ratio_vs_paper": 1300.0 / v_ms, "repeats": args.repeats,
        **({} if not big else {
            "big_map_shape": [1001, 1001, 101], "big_map_window_columns": list(big_window),
            **{f"big_map_{k.replace(' ', '_').replace('-', '_')}_ms_median": 1e3 * float(np.median(t)) for k, t in big.items()},
            **{f"big_map_{k.replace(' ', '_').replace('-', '_')}_cpu_ms": cpu_ms(t) for k, t in big.items()}}),
    }))


if __name__ == "__main__":
    main()
