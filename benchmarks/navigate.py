"""The navigation suite (configs/scenes/nav/): ``voxwalk run --goal`` in closed loop on every scene.

Per scene: the outcome against the scene's ``navigation.expect`` (goal reached, or the right typed
stop), fall, contacts with the scene, least clearance of the simulated robot to the scene, the
walked path length against the path the same planner (same body, same margins) finds on the
scene's exact geometry (an ideal-sensor map: the baseline measured in the same run), views, wall
time and the real-time factor. A table, then one JSON line.

    .venv/bin/python benchmarks/navigate.py [--depth gt|stereo] [--scenes l_corridor beam_room ...]
                                            [--open-loop] [--config run.yaml] [--out runs/navigate]

``--config``: a run config YAML (as ``voxwalk run --config``) under the suite's depth, loop and goals,
e.g. ``nav: {planner: {feasible_widths: true}}`` to run the suite with an option.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from voxwalk.config import resolve  # noqa: E402
from voxwalk.formats.plan import StopKind  # noqa: E402
from voxwalk.mapping.grid import GridSpec  # noqa: E402
from voxwalk.online.navigation import nav_map_config  # noqa: E402
from voxwalk.online.pipeline import RunConfig, run_online  # noqa: E402
from voxwalk.planning.navigate import Goal, NavState, navigator  # noqa: E402
from voxwalk.planning.synthetic import scene_map  # noqa: E402
from voxwalk.robot.config import load_robot  # noqa: E402
from voxwalk.robot.envelope import robot_envelope  # noqa: E402
from voxwalk.scene import load_scene, nav_scene_names  # noqa: E402


def exact_path_length(scene, cfg: RunConfig, robot) -> tuple[float | None, str]:
    """Length of the planner's path on the scene's exact geometry (everything observed)."""
    env = robot_envelope(robot, cfg.plan.envelope)
    goal = Goal(*scene.navigation.goal_xy_m, scene.navigation.goal_yaw_rad)
    mc = nav_map_config(cfg.map, cfg.nav, scene.start_xy_m, goal_xy=(goal.x_m, goal.y_m))
    gm = scene_map(scene, GridSpec.from_bounds(mc.bounds_min_m, mc.bounds_max_m, mc.resolution_m), observations=3)
    nav = navigator(robot, env, mc.resolution_m, cfg.nav.planner)
    st = NavState.standing(*scene.start_xy_m, scene.start_yaw_rad, env.feet_spread_m)
    plan = nav.plan(gm, st, goal)
    path = plan.extra.get("path")
    if not path or (plan.extra.get("search") or {}).get("partial"):  # a spent search's partial path
        return None, plan.stop.kind.value
    P = np.asarray(path)
    return float(np.hypot(np.diff(P[:, 0]), np.diff(P[:, 1])).sum()), plan.stop.kind.value


def run_scene(name: str, args) -> dict:
    scene = load_scene(name)
    robot = load_robot("talos")
    nv = scene.navigation
    cfg = resolve(RunConfig, args.config, {"depth": args.depth, "closed_loop": not args.open_loop,
                                           "goal_xy_m": list(nv.goal_xy_m), "goal_yaw_rad": nv.goal_yaw_rad})
    t0 = time.perf_counter()
    s = run_online(scene, robot, cfg, Path(args.out) / name.replace("/", "_"), overwrite=True, progress=False)
    wall = time.perf_counter() - t0
    exact, exact_kind = exact_path_length(scene, cfg, robot)
    walk = s.get("walk") or {}
    kind = s["stop"]["kind"]
    ok = (kind == StopKind.GOAL_REACHED.value and s["reached"]) if nv.expect == "goal_reached" else kind == nv.expect
    return {"scene": name, "expect": nv.expect, "stop": kind, "pass": bool(ok and not walk.get("fell")
                                                                        and not walk.get("collisions")),
            "fell": walk.get("fell"), "contacts": len(walk.get("collisions") or []),
            "min_clearance_m": walk.get("min_clearance_m"), "path_m": s["path_length_m"],
            "exact_path_m": None if exact is None else round(exact, 3), "exact_stop": exact_kind,
            "views": s["views"], "steps": s["steps"], "wall_s": round(wall, 1),
            "real_time_factor": s.get("real_time_factor"), "reason": s["stop"]["reason"]}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--depth", choices=["gt", "stereo"], default="stereo")
    ap.add_argument("--scenes", nargs="*", default=None, help="scene names without the nav/ prefix")
    ap.add_argument("--open-loop", action="store_true", help="cameras from the planned posture, no simulation")
    ap.add_argument("--config", default=None, help="run config YAML (as voxwalk run --config)")
    ap.add_argument("--out", default=str(ROOT / "runs" / "navigate"))
    args = ap.parse_args(argv)
    names = [f"nav/{n}" for n in args.scenes] if args.scenes else nav_scene_names()
    rows = [run_scene(n, args) for n in names]
    fmt = "{:<22} {:<16} {:<16} {:<5} {:<5} {:>4} {:>8} {:>7} {:>8} {:>5} {:>7} {:>5}"
    print(fmt.format("scene", "expect", "stop", "pass", "fell", "hits", "clear_m", "path_m", "exact_m", "views",
                     "wall_s", "rtf"))
    for r in rows:
        f = lambda v, d=2: "-" if v is None else (f"{v:.{d}f}" if isinstance(v, float) else str(v))  # noqa: E731
        print(fmt.format(r["scene"].removeprefix("nav/"), r["expect"], r["stop"], str(r["pass"]), str(r["fell"]),
                         r["contacts"], f(r["min_clearance_m"], 3), f(r["path_m"]), f(r["exact_path_m"]), r["views"],
                         f(r["wall_s"], 1), f(r["real_time_factor"])))
    print(json.dumps({"benchmark": "navigate", "depth": args.depth, "closed_loop": not args.open_loop,
                      "config": args.config,
                      "passed": sum(r["pass"] for r in rows), "scenes": len(rows), "rows": rows}))


if __name__ == "__main__":
    main()
