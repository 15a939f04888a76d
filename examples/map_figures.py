"""Reproduce the paper's Fig. 6 (one view of the gates scene on the paper's grid) and Fig. 7 (map
accumulation around a standing robot, p_thd 10 / 50 / 90 %).

    .venv/bin/python examples/map_figures.py fig6 --out runs/fig6
    .venv/bin/python examples/map_figures.py fig7 --out runs/fig7 [--dataset DIR] [--stereo DIR]

fig6: frame 0 of datasets/sample_gates (or --dataset), single-view labels (III-C) on
configs/map/paper.yaml; prints the voxel count, memory and time, writes map.npz and renders.

fig7: the around_robot scene (24 views every 15 deg on a 3 m circle; captured into OUT/dataset
unless --dataset is given), accumulated (III-D) on configs/map/around_robot.yaml; for p_thd in
10, 50, 90 % prints occupied-voxel counts and scores against the voxelised robot, renders each,
and the unknown / occupied counts after every 45 deg of the walk. Writes OUT/fig7.json and
OUT/fig7.md (the table).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _small_copy(src: Path, dst: Path, width_px: int = 480) -> None:
    import cv2

    img = cv2.imread(str(src))
    h, w = img.shape[:2]
    cv2.imwrite(str(dst), cv2.resize(img, (width_px, int(h * width_px / w)), interpolation=cv2.INTER_AREA))


def fig6(args) -> dict:
    from voxwalk.config import resolve
    from voxwalk.formats.dataset import Dataset
    from voxwalk.mapping.config import MapConfig
    from voxwalk.mapping.export import class_counts
    from voxwalk.mapping.grid import GridMap
    from voxwalk.mapping.kernels import MapAccumulator
    from voxwalk.mapping.render import render_map_subprocess

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    ds = Dataset(args.dataset or ROOT / "datasets" / "sample_gates")
    cfg = resolve(MapConfig, ROOT / "configs" / "map" / "paper.yaml", {"render": False})
    spec = cfg.grid_spec()
    acc = MapAccumulator(spec, cfg, image_size=ds.image_size("left"))
    d, K, T = ds.depth(args.frame), ds.K("left"), ds.world_from_cam(args.frame, "left")
    acc.label_view(d, K, T)  # compile
    ts = []
    for _ in range(10):
        t0 = time.perf_counter()
        labels = acc.label_view(d, K, T)
        ts.append(time.perf_counter() - t0)
    z = np.zeros(spec.shape, np.uint16)
    gm = GridMap(spec, labels, z, z, cfg.p_thd)
    gm.save(out / "map.npz")
    res = {"dataset": str(ds.root), "frame": args.frame, "grid_shape": list(spec.shape),
           "voxels": spec.num_voxels, "bytes_per_voxel": acc.bytes_per_voxel,
           "memory_mib": spec.num_voxels * acc.bytes_per_voxel / 2**20,
           "single_view_ms_median": 1e3 * float(np.median(ts)), "paper_s": 1.3, "classes": class_counts(gm)}
    print(f"Fig. 6: grid {'x'.join(map(str, spec.shape))} = {spec.num_voxels:,} voxels x "
          f"{acc.bytes_per_voxel} B = {res['memory_mib']:.1f} MiB (paper: 2,560,451 voxels, ~10 MB); "
          f"single-view map in {res['single_view_ms_median']:.1f} ms (paper: 1.3 s)")
    print("  " + "  ".join(f"{k.lower()} {v:,}" for k, v in res["classes"].items()))
    if not args.no_render:
        r = render_map_subprocess(out / "map.npz", out, prefix="fig6")
        res["render"] = r
        if r.get("ok") and args.docs:
            _small_copy(out / "fig6_paper_iso.png", ROOT / "docs" / "images" / "mapping_fig6_paper.png")
            _small_copy(out / "fig6_occupied_iso.png", ROOT / "docs" / "images" / "mapping_fig6_occupied.png")
    (out / "fig6.json").write_text(json.dumps(res, indent=2))
    return res


def fig7(args) -> dict:
    from voxwalk.config import resolve
    from voxwalk.evaluation.groundtruth import scene_occupancy
    from voxwalk.evaluation.map_eval import evaluate_map
    from voxwalk.formats.dataset import Dataset, is_dataset
    from voxwalk.mapping.config import MapConfig
    from voxwalk.mapping.kernels import MapAccumulator
    from voxwalk.mapping.pipeline import DepthReader
    from voxwalk.mapping.render import render_map_subprocess
    from voxwalk.scene import load_scene

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    scene = load_scene("around_robot")
    ds_path = Path(args.dataset) if args.dataset else out / "dataset"
    if not is_dataset(ds_path):
        from voxwalk.capture.pipeline import CaptureConfig, capture_dataset
        from voxwalk.robot.config import load_robot

        print(f"capturing the around_robot views into {ds_path} ...")
        capture_dataset(scene, load_robot("talos"), CaptureConfig(trajectory="circle"), ds_path, progress=True)
    ds = Dataset(ds_path)
    cfg = resolve(MapConfig, ROOT / "configs" / "map" / "around_robot.yaml", {"render": False})
    spec = cfg.grid_spec()
    reader = DepthReader(ds, "stereo" if args.stereo else "gt", args.stereo)
    acc = MapAccumulator(spec, cfg, image_size=ds.image_size("left"))
    truth = scene_occupancy(spec, scene)
    snapshots = []
    step = max(1, round(45.0 / scene.trajectory.step_deg))
    for i in range(len(ds)):
        acc.integrate(reader(i), ds.K("left"), ds.world_from_cam(i, "left"))
        if (i + 1) % step == 0 or i + 1 == len(ds):
            gm = acc.to_gridmap()
            e = evaluate_map(gm, scene, 0.5, truth=truth)
            snapshots.append({"frames": i + 1, "walked_deg": (i + 1) * scene.trajectory.step_deg,
                              "occupied": e["occupied_voxels"], "unknown_or_unseen":
                              int(((gm.labels == 0) | (gm.labels == 1) | (gm.labels == 2)).sum()),
                              "iou": e["iou"], "recall_tol": e["recall_tol"]})
    gm = acc.to_gridmap()
    gm.save(out / "map.npz")
    rows = []
    for thd in (0.1, 0.5, 0.9):
        e = evaluate_map(gm, scene, thd, truth=truth)
        rows.append(e)
        if not args.no_render:
            r = render_map_subprocess(out / "map.npz", out, p_thd=thd, prefix=f"fig7_p{int(round(thd * 100))}")
            e["render"] = r
            if r.get("ok") and args.docs:
                _small_copy(out / f"fig7_p{int(round(thd * 100))}_occupied_iso.png",
                            ROOT / "docs" / "images" / f"mapping_fig7_p{int(round(thd * 100))}.png", 320)
    head = ("| p_thd | occupied voxels | truly solid | precision | recall | IoU | IoU (surface) | "
            "precision (1 vox) | surface recall (1 vox) | free called occupied |")
    lines = [head, "|" + "---|" * 10]
    for e in rows:
        lines.append(f"| {e['p_thd'] * 100:.0f} % | {e['occupied_voxels']:,} | {e['truth_voxels']:,} | "
                     f"{e['precision']:.3f} | {e['recall']:.3f} | {e['iou']:.3f} | {e['iou_surface']:.3f} | "
                     f"{e['precision_tol']:.3f} | {e['recall_tol']:.3f} | {e['free_share']['OCCUPIED']:.4f} |")
    lines += ["", "| walked | frames | occupied (p_thd 50 %) | OutOfView+Unknown+Hidden | IoU | surface recall |",
              "|---|---|---|---|---|---|"]
    for s in snapshots:
        lines.append(f"| {s['walked_deg']:.0f} deg | {s['frames']} | {s['occupied']:,} | {s['unknown_or_unseen']:,} | "
                     f"{s['iou']:.3f} | {s['recall_tol']:.3f} |")
    table = "\n".join(lines)
    print(f"Fig. 7: {len(ds)} views ({reader.source} depth) of {ds_path}, grid "
          f"{'x'.join(map(str, spec.shape))} at {spec.resolution_m} m")
    print(table)
    (out / "fig7.md").write_text(table + "\n")
    res = {"dataset": str(ds_path), "depth": reader.source, "grid_shape": list(spec.shape),
           "p_thd_rows": rows, "snapshots": snapshots}
    (out / "fig7.json").write_text(json.dumps(res, indent=2, default=float))
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("figure", choices=["fig6", "fig7"])
    ap.add_argument("--out", required=True)
    ap.add_argument("--dataset", help="dataset folder (fig6: default datasets/sample_gates; fig7: captured)")
    ap.add_argument("--stereo", help="fig7: a `voxwalk stereo` output folder to map from instead of exact depth")
    ap.add_argument("--frame", type=int, default=0, help="fig6: frame index")
    ap.add_argument("--no-render", action="store_true")
    ap.add_argument("--docs", action="store_true", help="also write small PNGs to docs/images/mapping_*.png")
    args = ap.parse_args()
    {"fig6": fig6, "fig7": fig7}[args.figure](args)


if __name__ == "__main__":
    main()
