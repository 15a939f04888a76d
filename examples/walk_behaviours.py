"""The walking stage's required behaviours, each walked in PyBullet and checked on its result.json.

    .venv/bin/python examples/walk_behaviours.py --out runs/walk_behaviours [--only duck] [--docs]

Behaviours (configs/walk/*.yaml): straight_3m, duck (waist 25 cm lower for 8 steps and back up),
twist_fold (1.1 rad waist twist + folded arms), and the paper's Fig. 9/10 arm-motion walk with
and without the upper-body CoM compensation. Writes OUT/<name>/ (the `voxwalk walk` outputs),
OUT/summary.json and OUT/fig9_compensation.png; exits 1 if a check fails. ``--docs`` also copies
the plots and snapshot strips to docs/images/walking_*.png. Takes a few minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def run(name: str, out: Path, video: bool, **flags) -> tuple[dict, dict]:
    from voxwalk.robot.config import load_robot
    from voxwalk.walking.config import load_walk_config
    from voxwalk.walking.pipeline import walk
    from voxwalk.walking.spec import load_walk_input

    robot = load_robot("talos")
    plan, spec_over = load_walk_input(ROOT / "configs" / "walk" / f"{name.split('+')[0]}.yaml", robot)
    cfg = load_walk_config("talos", overrides={"video": video, **flags}, spec_overrides=spec_over)
    res = walk(plan, robot, cfg, out, progress=False)
    log = dict(np.load(out / "log.npz"))
    return res, {"plan": plan, "log": log}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "walk_behaviours")
    ap.add_argument("--only", action="append", help="run only these behaviours")
    ap.add_argument("--video", action="store_true", help="also write video.mp4 for each")
    ap.add_argument("--docs", action="store_true", help="copy plots/snapshots to docs/images/walking_*.png")
    args = ap.parse_args()
    names = ["straight_3m", "duck", "twist_fold", "arm_motion_fig9", "arm_motion_fig9+nocomp"]
    if args.only:
        names = [n for n in names if n in args.only]
    summary, checks, logs = {}, [], {}
    for name in names:
        flags = {"compensation": False} if name.endswith("+nocomp") else {}
        out = args.out / name.replace("+", "_")
        print(f"walking {name} ...", flush=True)
        res, extra = run(name, out, args.video, **flags)
        log, plan = extra["log"], extra["plan"]
        logs[name] = log
        keys = ("fell", "fall_time_s", "fall_cause", "distance_m", "zmp_inside_share", "com_error_rms_m",
                "com_error_max_m", "zmp_error_rms_m", "zmp_error_max_m", "max_abs_roll_rad", "max_abs_pitch_rad",
                "rms_roll_rad", "rms_pitch_rad", "c_err_max_m", "min_waist_height_m", "real_time_factor")
        summary[name] = {k: res[k] for k in keys}
        ok_walk = (not res["fell"]) and res["zmp_inside_share"] >= 0.99
        if name == "straight_3m":
            checks.append((name, "no fall, >= 2.9 m, ZMP inside >= 99%", ok_walk and res["distance_m"] >= 2.9))
        elif name == "duck":
            z_std = plan.initial_waist_height_m
            low_steps = sum(1 for s in plan.steps if s.waist_height_m <= z_std - 0.20)
            z = log["base_m"][:, 2]
            back_up = abs(z[-1] - z_std) < 0.02
            summary[name]["low_steps"] = low_steps
            summary[name]["final_waist_height_m"] = float(z[-1])
            checks.append((name, "no fall, ZMP inside >= 99%, waist >= 20 cm lower for >= 3 steps, back up",
                           ok_walk and low_steps >= 3 and res["min_waist_height_m"] <= z_std - 0.20 and back_up))
        elif name == "twist_fold":
            from voxwalk.robot.config import load_robot
            from voxwalk.robot.model import load_model

            m = load_model(load_robot("talos"))
            yaw = log["q_meas"][:, m.idx_q("torso_1_joint") - 7]
            summary[name]["max_torso_yaw_rad"] = float(np.max(np.abs(yaw)))
            checks.append((name, "no fall, ZMP inside >= 99%, waist twisted >= 1.0 rad",
                           ok_walk and np.max(np.abs(yaw)) >= 1.0))
        elif name == "arm_motion_fig9":
            checks.append((name, "with compensation: no fall, ZMP inside >= 99%", ok_walk))
    if "arm_motion_fig9" in summary and "arm_motion_fig9+nocomp" in summary:
        a, b = summary["arm_motion_fig9"], summary["arm_motion_fig9+nocomp"]
        with_c = a["rms_roll_rad"] + a["rms_pitch_rad"]
        without = b["rms_roll_rad"] + b["rms_pitch_rad"]
        summary["fig9_comparison"] = {
            "rms_roll_pitch_with_rad": with_c, "rms_roll_pitch_without_rad": without,
            "com_error_rms_with_m": a["com_error_rms_m"], "com_error_rms_without_m": b["com_error_rms_m"],
            "without_fell": b["fell"], "without_fall_time_s": b["fall_time_s"]}
        checks.append(("fig9", "inclination (RMS roll + pitch) smaller with compensation, or no-comp falls",
                       b["fell"] or with_c < without))
        from voxwalk.walking.plots import plot_compensation

        plot_compensation({"with compensation": logs["arm_motion_fig9"],
                           "without compensation": logs["arm_motion_fig9+nocomp"]},
                          args.out / "fig9_compensation.png", arm_start_s=1.0 + 3.0)
    summary["checks"] = [{"behaviour": n, "check": c, "passed": bool(p)} for n, c, p in checks]
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "summary.json").write_text(json.dumps(summary, indent=1, default=float))
    for n, c, p in checks:
        print(f"{'PASS' if p else 'FAIL'}  {n}: {c}")
    if args.docs:
        img = ROOT / "docs" / "images"
        img.mkdir(parents=True, exist_ok=True)
        wanted = {"straight_3m": ("com_zmp", "snapshots"), "duck": ("com_zmp", "snapshots"),
                  "twist_fold": ("snapshots",), "arm_motion_fig9_nocomp": ("snapshots",)}
        files = {"com_zmp": "walking_com_zmp.png", "snapshots": "snapshots.png"}
        for tag, kinds in wanted.items():
            for kind in kinds:
                src = args.out / tag / files[kind]
                if src.is_file():
                    shutil.copy(src, img / f"walking_{tag}_{kind}.png")
        if (args.out / "fig9_compensation.png").is_file():
            shutil.copy(args.out / "fig9_compensation.png", img / "walking_fig9_compensation.png")
    return 0 if all(p for _, _, p in checks) else 1


if __name__ == "__main__":
    sys.exit(main())
