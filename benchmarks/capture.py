"""Frames per second of `voxwalk capture` for the trinocular rig at 616x472 on the gates scene.

Baseline: one PyBullet ER_TINY_RENDERER image at the same size (the capture renders three plus
depth and writes PNG/PFM files). Prints a table, then one JSON line.

    .venv/bin/python benchmarks/capture.py [--frames 6]
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--frames", type=int, default=6)
    args = ap.parse_args()

    from voxwalk.capture.pipeline import CaptureConfig, capture_dataset
    from voxwalk.geometry import camera_pose
    from voxwalk.robot.config import load_robot
    from voxwalk.scene import load_scene
    from voxwalk.sim.camera import render_view
    from voxwalk.sim.world import build_world

    scene, robot = load_scene("gates"), load_robot("talos")
    world = build_world(scene)
    T = camera_pose(np.array([0.0, 0.0, 1.6]), 0.0, 0.2)
    render_view(world.client_id, robot.rig.camera, T)  # warm-up
    n = 10
    t0 = time.perf_counter()
    for _ in range(n):
        render_view(world.client_id, robot.rig.camera, T)
    single_s = (time.perf_counter() - t0) / n
    world.close()

    tmp = Path(tempfile.mkdtemp())
    try:
        cfg = CaptureConfig(trajectory="straight", frames=args.frames)
        t0 = time.perf_counter()
        capture_dataset(scene, robot, cfg, tmp / "ds", progress=False)
        total_s = time.perf_counter() - t0
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    frame_s = total_s / args.frames  # includes world building once, amortised
    rows = [("single image render (baseline)", single_s * 1e3, 1.0 / single_s),
            ("trinocular frame (3 images + depth + files)", frame_s * 1e3, 1.0 / frame_s)]
    print(f"{'what':<46}{'ms':>10}{'per s':>10}")
    for name, ms, fps in rows:
        print(f"{name:<46}{ms:>10.1f}{fps:>10.2f}")
    print(f"ratio frame / single image: {frame_s / single_s:.2f} (3 renders would be 3.0)")
    print(json.dumps({"benchmark": "capture", "image_px": [616, 472], "frames": args.frames,
                      "single_render_ms": single_s * 1e3, "frame_ms": frame_s * 1e3,
                      "frames_per_s": 1.0 / frame_s, "ratio_frame_vs_single_render": frame_s / single_s}))


if __name__ == "__main__":
    main()
