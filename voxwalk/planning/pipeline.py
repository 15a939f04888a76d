"""``run_plan``: map.npz + robot -> plan.json, plan.png (Fig. 13), config.yaml, summary.json."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from ..config import write_config
from ..errors import VoxwalkError
from ..formats.atomic import atomic_write_bytes, atomic_write_json
from ..formats.plan import Plan
from ..mapping.grid import GridMap
from ..mapping.octomap_io import load_map
from ..robot.envelope import Envelope, robot_envelope
from ..scene import SceneConfig, gate_summary, load_scene
from .movable import BLOCK_UNOBSERVED, movable_space
from .planner import PlanConfig, PlannerState, plan_steps
from .plots import fig13_png, step_body_x
from .step_rules import SliceTables


def movable_profile(gridmap: GridMap, env: Envelope, cfg: PlanConfig, plan: Plan) -> dict:
    """Per slice from the start to the map's end: the free height at the minimum walking width and
    the free width at the height the plan's body has there (+ margin); NaN where unbounded."""
    xs_map = gridmap.spec.axis_centers(0)
    y0 = plan.start.y_m
    mcfg = dataclasses.replace(cfg.movable, prior_free_until_m=(
        plan.start.x_m + env.x_front_m + cfg.depth_margin_m if cfg.movable.prior_free_until_m is None
        else max(cfg.movable.prior_free_until_m, plan.start.x_m + env.x_front_m + cfg.depth_margin_m)))
    ms = movable_space(gridmap, mcfg, (min(plan.start.x_m, xs_map[0]), xs_map[-1]))
    T = SliceTables(ms, env, cfg, y0)
    bx = step_body_x(plan)
    bh = np.array([s.robot_height_m for s in plan.steps], dtype=float)
    if len(bx):
        k = np.clip(np.searchsorted(bx, ms.x_m, side="right") - 1, 0, len(bx) - 1)
        h_there = np.where(ms.x_m < bx[0], env.standard_height_m, bh[k])
    else:
        h_there = np.full(len(ms.x_m), env.standard_height_m)
    w, _ = ms.width_at_height(h_there + cfg.height_margin_m, y0)
    fh = np.where(np.isfinite(T.h_free), T.h_free, np.nan)
    fw = np.where(np.isfinite(w), w, np.nan)
    return {"x_m": ms.x_m, "free_height_m": fh, "free_width_m": fw, "unobserved": T.h_block == BLOCK_UNOBSERVED}


def gate_report(plan: Plan, env: Envelope, scene: SceneConfig) -> list[dict]:
    """Per gate of the scene: whether the plan passes it and the clearance to the true opening."""
    bx = step_body_x(plan)
    end_x = bx[-1] if len(bx) else plan.start.x_m
    rows = []
    for g in gate_summary(scene):
        x0, x1 = g["distance_m"] - g["thickness_m"] / 2, g["distance_m"] + g["thickness_m"] / 2
        under = [s for s, x in zip(plan.steps, bx) if x + env.x_back_m <= x1 and x + env.x_front_m >= x0]
        passed = end_x + env.x_back_m > x1
        row = {"name": g["name"], "distance_m": g["distance_m"], "opening_width_m": g["opening_width_m"],
               "opening_height_m": g["opening_height_m"], "passed": bool(passed), "steps_under": len(under)}
        if under:
            rh = max(s.robot_height_m for s in under)
            rw = max(s.robot_width_m for s in under)
            row.update({
                "robot_height_m": rh, "robot_width_m": rw,
                "min_waist_height_m": min(s.waist_height_m for s in under),
                "max_torso_yaw_rad": max(abs(s.torso_yaw_rad) for s in under),
                "arms": sorted({s.arms for s in under}),
                "height_clearance_m": round(g["opening_bottom_m"] + g["opening_height_m"] - rh, 4),
                "width_clearance_m": round(g["opening_width_m"] - rw, 4),
                "ducked": rh < env.standard_height_m - 1e-3, "narrowed": rw < env.standard_width_m - 1e-3})
        else:
            row["stopped_before_m"] = round(x0 - (end_x + env.x_front_m), 4)
        rows.append(row)
    return rows


def run_plan(map_path: str | Path, robot: str | Path, out_dir: str | Path, cfg: PlanConfig = PlanConfig(),
             scene: str | Path | SceneConfig | None = None, progress: bool = False) -> dict:
    """Plan on ``map_path`` for ``robot`` (name, robot YAML, or ``kind: envelope`` YAML) and write
    plan.json, plan.png, config.yaml and summary.json into ``out_dir``. Returns the summary."""
    map_path, out_dir = Path(map_path), Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise VoxwalkError(f"--out {out_dir}: exists and is not a folder")
    sc = load_scene(scene) if isinstance(scene, (str, Path)) else scene
    start = cfg.start_xy_m if cfg.start_xy_m is not None else (sc.start_xy_m if sc is not None else (0.0, 0.0))
    # map.npz, or an OctoMap .bt (grown to hold the start when its known cells begin ahead of it)
    gm = load_map(map_path, observations=cfg.movable.min_observations, cover_xy_m=start)
    env = robot_envelope(robot, cfg.envelope)
    if sc is not None and abs(sc.start_yaw_rad) > 1e-9 and cfg.start_xy_m is None:
        raise VoxwalkError(f"scene {sc.name}: start_yaw_rad = {sc.start_yaw_rad}: the planner walks along +x (yaw 0)")
    if cfg.movable.backend == "taichi":  # compile (or load) the kernel outside the timing
        from .kernels import column_scan

        z8, z16 = np.zeros((1, 1, 1), np.uint8), np.zeros((1, 1, 1), np.uint16)
        column_scan(z8, z16, z16, 0, 1, 0.5, False)
    t0 = time.perf_counter()
    plan = plan_steps(gm, env, cfg, PlannerState(float(start[0]), float(start[1])))
    t_plan = time.perf_counter() - t0
    plan = dataclasses.replace(plan, extra={**plan.extra, "map": str(map_path),
                                            "scene": sc.name if sc is not None else None})
    profile = movable_profile(gm, env, cfg, plan)
    png = fig13_png(profile, plan, sc, title=f"{env.robot} on {map_path.name}"
                    + (f" (scene {sc.name})" if sc is not None else ""))
    moving = [s for s in plan.steps]
    hmarg = [s.free_height_m - s.robot_height_m for s in moving if s.free_height_m is not None]
    wmarg = [s.free_width_m - s.robot_width_m for s in moving if s.free_width_m is not None]
    bx = step_body_x(plan)
    summary = {
        "map": str(map_path), "robot": env.robot, "scene": sc.name if sc is not None else None,
        "envelope": env.summary(),
        "steps": len(plan.steps),
        "start_x_m": plan.start.x_m, "end_x_m": float(bx[-1]) if len(bx) else plan.start.x_m,
        "stop": None if plan.stop is None else {"x_m": plan.stop.x_m, "reason": plan.stop.reason},
        "min_waist_height_m": min((s.waist_height_m for s in plan.steps), default=None),
        "min_robot_width_m": min((s.robot_width_m for s in plan.steps), default=None),
        "max_torso_yaw_rad": max((abs(s.torso_yaw_rad) for s in plan.steps), default=None),
        "min_height_clearance_m": round(min(hmarg), 4) if hmarg else None,
        "min_width_clearance_m": round(min(wmarg), 4) if wmarg else None,
        "height_margin_m": cfg.height_margin_m, "width_margin_m": cfg.width_margin_m,
        "timing": {"plan_s": round(t_plan, 4),
                   "per_step_ms": round(1e3 * t_plan / max(len(plan.steps), 1), 3)},
    }
    if sc is not None:
        summary["gates"] = gate_report(plan, env, sc)
    out_dir.mkdir(parents=True, exist_ok=True)
    plan.save(out_dir / "plan.json")
    atomic_write_bytes(out_dir / "plan.png", png)
    write_config(cfg, out_dir / "config.yaml")
    atomic_write_json(out_dir / "summary.json", summary)
    summary["files"] = [str(out_dir / f) for f in ("plan.json", "plan.png", "config.yaml", "summary.json")]
    return summary
