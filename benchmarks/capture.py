"""Trinocular frames per second of `voxwalk capture` for each renderer, 616x472, gates scene.

For each renderer ("raycast": Open3D/Embree ray casting, the default; "tiny": PyBullet's
TinyRenderer, the baseline, measured in the same run):

* one image: ``render_view`` of the left camera from the start pose (mean of --repeats);
* one image with the robot's own body in view (a static Talos 2 m ahead), the scene rebuilt for
  a moved robot before every image (raycast: the worst case, one rebuild per image);
* own-head view: the online loop's case, the rig's three cameras on a standing Talos's head, its
  neck moved before every view (``render_views``: one scene build per view);
* trinocular render: the three cameras of every rig pose of the straight path (--frames poses)
  rendered and converted to grey, as the online loop does per view (no files, world built before);
* trinocular frame: ``capture_dataset`` with --frames frames of the straight path (three images,
  grey conversion, left depth, PNG/PFM files), the world building included, amortised.

Prints a table, then one JSON line. Timings on a shared machine are noisy: compare the renderers
within one run.

    .venv/bin/python benchmarks/capture.py [--frames 6] [--repeats 10]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

RENDERERS = ("raycast", "tiny")


def _image_ms(world, camera, T, settings, repeats: int, move=None) -> tuple[float, float]:
    """(wall ms, CPU ms of all threads) per image."""
    from voxwalk.sim.camera import render_view

    render_view(world.client_id, camera, T, settings)  # warm-up (builds the ray-casting scene)
    wall = cpu = 0.0
    for k in range(repeats):
        if move is not None:
            move(k)
        t0, c0 = time.perf_counter(), time.process_time()
        render_view(world.client_id, camera, T, settings)
        wall += time.perf_counter() - t0
        cpu += time.process_time() - c0
    return 1e3 * wall / repeats, 1e3 * cpu / repeats


def _own_head_views(scene, robot, settings, repeats: int) -> tuple[float, float, int, float]:
    """The online loop's case: a Talos standing at the start, the rig's three cameras on its head,
    the neck pitched anew before every view (its links move: raycast rebuilds once per view).
    Returns (wall ms, CPU ms) per view, raycast's triangles in the scene and mean rebuild ms."""
    import pybullet as p

    from voxwalk.robot.model import load_model
    from voxwalk.sim.camera import raycaster, render_views
    from voxwalk.sim.world import add_posed_robot, build_world

    world = build_world(scene)
    cid = world.client_id
    bid = add_posed_robot(cid, robot.name, (0.0, 0.0), 0.0)
    model = load_model(robot)
    neck = next(j for j in range(p.getNumJoints(bid, physicsClientId=cid))
                if p.getJointInfo(bid, j, physicsClientId=cid)[1].decode() == robot.joints.neck_pitch)
    wall = cpu = 0.0
    try:
        for k in range(repeats + 1):
            pitch = 0.2 + 0.02 * k
            p.resetJointState(bid, neck, pitch, physicsClientId=cid)
            w_from_rig = model.world_from_rig(model.standard_q({robot.joints.neck_pitch: pitch}))
            poses = [w_from_rig @ robot.rig.rig_from_cam(c) for c in ("left", "right", "top")]
            t0, c0 = time.perf_counter(), time.process_time()
            render_views(cid, robot.rig.camera, poses, settings)
            if k:  # the first view is the warm-up
                wall += time.perf_counter() - t0
                cpu += time.process_time() - c0
        st = raycaster(cid).stats if settings.renderer == "raycast" else {}
        return (1e3 * wall / repeats, 1e3 * cpu / repeats, int(st.get("triangles", 0)),
                1e3 * st.get("build_s", 0.0) / max(st.get("builds", 1), 1))
    finally:
        world.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--frames", type=int, default=6)
    ap.add_argument("--repeats", type=int, default=10)
    args = ap.parse_args()

    import cv2
    import pybullet as p

    from voxwalk.capture.pipeline import CaptureConfig, capture_dataset, rig_poses
    from voxwalk.formats.dataset import CAMERAS
    from voxwalk.geometry import camera_pose, look_at
    from voxwalk.robot.config import load_robot
    from voxwalk.scene import StaticRobot, load_scene
    from voxwalk.sim.camera import RenderSettings, raycaster, render_view
    from voxwalk.sim.world import build_world

    scene, robot = load_scene("gates"), load_robot("talos")
    cam = robot.rig.camera
    res: dict[str, dict] = {}
    tmp = Path(tempfile.mkdtemp())
    try:
        for name in RENDERERS:
            s = RenderSettings(renderer=name)
            world = build_world(scene)
            single, single_cpu = _image_ms(world, cam, camera_pose(np.array([0.0, 0.0, 1.6]), 0.0, 0.2), s, args.repeats)
            poses = rig_poses(scene, robot, CaptureConfig(trajectory="straight", frames=args.frames))
            render_view(world.client_id, cam, poses[0], s)
            t0, c0 = time.perf_counter(), time.process_time()
            for w_from_rig in poses:
                for c in CAMERAS:
                    rgb, _ = render_view(world.client_id, cam, w_from_rig @ robot.rig.rig_from_cam(c), s)
                    cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
            tri_s, tri_cpu_s = (time.perf_counter() - t0) / len(poses), (time.process_time() - c0) / len(poses)
            world.close()
            world = build_world(dataclasses.replace(scene, robots=(StaticRobot(xy_m=(2.0, 0.0), yaw_rad=np.pi),)))
            bid, cid = world.robot_ids["robot0"], world.client_id
            arm = next(j for j in range(p.getNumJoints(bid, physicsClientId=cid))
                       if p.getJointInfo(bid, j, physicsClientId=cid)[1] == b"arm_left_1_joint")

            def move(k):  # a new arm angle: the link poses change, so raycast rebuilds its scene
                p.resetJointState(bid, arm, -0.1 - 0.05 * k, physicsClientId=cid)

            robot_ms, robot_cpu = _image_ms(world, cam, look_at([0.0, 0.0, 1.5], [2.0, 0.0, 0.9]), s, args.repeats, move)
            rc = dict(raycaster(cid).stats) if name == "raycast" else None
            world.close()
            own_ms, own_cpu, own_tris, own_build = _own_head_views(scene, robot, s, args.repeats)
            cfg = CaptureConfig(trajectory="straight", frames=args.frames, renderer=name)
            t0, c0 = time.perf_counter(), time.process_time()
            capture_dataset(scene, robot, cfg, tmp / name, progress=False)
            total_s, total_cpu_s = time.perf_counter() - t0, time.process_time() - c0
            fps = json.loads((tmp / name / "summary.json").read_text())["frames_per_s_after_build"]
            res[name] = {"image_ms": single, "image_cpu_ms": single_cpu, "image_with_robot_moved_ms": robot_ms,
                         "image_with_robot_moved_cpu_ms": robot_cpu,
                         "own_head_view_ms": own_ms, "own_head_view_cpu_ms": own_cpu,
                         "trinocular_render_ms": 1e3 * tri_s, "trinocular_render_cpu_ms": 1e3 * tri_cpu_s,
                         "trinocular_renders_per_s": 1.0 / tri_s,
                         "frame_ms": 1e3 * total_s / args.frames, "frame_cpu_ms": 1e3 * total_cpu_s / args.frames,
                         "frames_per_s": args.frames / total_s,
                         "frames_per_s_after_world_build": fps}
            if rc is not None:
                res[name]["rebuild_ms_mean"] = 1e3 * rc["build_s"] / max(rc["builds"], 1)
                res[name]["own_head_scene_triangles"] = own_tris
                res[name]["own_head_rebuild_ms_mean"] = own_build
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    base = res["tiny"]
    print(f"{'renderer':<10}{'image ms':>10}{'(CPU)':>8}{'+robot ms':>11}{'(CPU)':>8}{'trino ms':>10}{'(CPU)':>8}"
          f"{'trino/s':>9}{'frame ms':>10}{'(CPU)':>8}{'frames/s':>10}{'(loop)':>8}{'speed-up':>10}")
    for name, r in res.items():
        print(f"{name:<10}{r['image_ms']:>10.1f}{r['image_cpu_ms']:>8.1f}{r['image_with_robot_moved_ms']:>11.1f}"
              f"{r['image_with_robot_moved_cpu_ms']:>8.1f}{r['trinocular_render_ms']:>10.1f}"
              f"{r['trinocular_render_cpu_ms']:>8.1f}{r['trinocular_renders_per_s']:>9.2f}{r['frame_ms']:>10.1f}"
              f"{r['frame_cpu_ms']:>8.1f}{r['frames_per_s']:>10.2f}{r['frames_per_s_after_world_build']:>8.2f}"
              f"{base['frame_ms'] / r['frame_ms']:>10.2f}")
    print(f"{'renderer':<10}{'own-head view ms':>18}{'(CPU)':>8}   (three cameras from Talos's head, the neck moved before each view)")
    for name, r in res.items():
        print(f"{name:<10}{r['own_head_view_ms']:>18.1f}{r['own_head_view_cpu_ms']:>8.1f}")
    if "rebuild_ms_mean" in res["raycast"]:
        rr = res["raycast"]
        print(f"raycast scene rebuild: {rr['rebuild_ms_mean']:.1f} ms per moved pose with the whole robot in view "
              f"(160 k triangles); {rr['own_head_rebuild_ms_mean']:.1f} ms from its own head "
              f"({rr['own_head_scene_triangles']} triangles left after culling)")
    print("trino: three cameras rendered + grey per rig pose (the online loop's view); "
          "frame: capture_dataset wall time / frames (three images, grey, depth, PNG/PFM files, world built once); "
          "(loop): capture_dataset's frames/s after the world is built; "
          "CPU: all threads of the process (on a busy machine wall >> CPU)")
    print(json.dumps({"benchmark": "capture", "image_px": [cam.width_px, cam.height_px], "frames": args.frames,
                      "renderers": res, "baseline": "tiny",
                      "speedup_frames_per_s_vs_tiny": res["raycast"]["frames_per_s"] / base["frames_per_s"],
                      "speedup_trinocular_render_vs_tiny": base["trinocular_render_ms"] / res["raycast"]["trinocular_render_ms"]}))


if __name__ == "__main__":
    main()
