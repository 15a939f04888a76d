"""Walking speed: pattern generator per 5 ms tick, whole-body tick (+ leg IK), PyBullet physics,
and the real-time factor of the full headless loop (pattern + IK + simulation + monitoring).

Baseline (measured in the same run): PyBullet physics alone, Talos standing under position
control for the same simulated time; the ratio is full-loop wall time / physics-only wall time.

    .venv/bin/python benchmarks/walk.py [--distance 1.4]

Prints a table, then one JSON line (last line).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--distance", type=float, default=1.4, help="walk distance [m]")
    args = ap.parse_args()

    import pybullet as pb

    from voxwalk.robot.config import load_robot
    from voxwalk.robot.model import load_model
    from voxwalk.sim.humanoid import Humanoid, add_plane, connect
    from voxwalk.walking.config import load_walk_config
    from voxwalk.walking.pipeline import walk
    from voxwalk.walking.spec import spec_to_plan
    from voxwalk.walking.wholebody import WholeBodyGenerator, initial_stance

    robot = load_robot("talos")
    model = load_model(robot)
    cfg = load_walk_config("talos", overrides={"video": False})
    spec = {"format": "voxwalk-walk-spec", "step_length_m": 0.2, "segments": [{"distance_m": args.distance}]}
    plan = spec_to_plan(spec, robot)
    left, right, z0 = initial_stance(model, plan)

    # 1. pattern generator alone (preview control + references)
    gen = WholeBodyGenerator(model, cfg, left, right, z0)
    t0 = time.perf_counter()
    gen.add_steps(plan.steps)
    add_s = time.perf_counter() - t0
    pat = gen.pattern
    n = 0
    t0 = time.perf_counter()
    while not pat.done:
        pat.tick()
        n += 1
    pattern_us = (time.perf_counter() - t0) / n * 1e6

    # 2. whole-body tick (pattern + c_err + leg IK)
    gen = WholeBodyGenerator(model, cfg, left, right, z0)
    gen.add_steps(plan.steps)
    m = 0
    t0 = time.perf_counter()
    while not gen.done:
        gen.tick()
        m += 1
    wholebody_us = (time.perf_counter() - t0) / m * 1e6

    # 3. baseline: physics alone, standing, same simulated time
    sim_s = m * cfg.dt_s
    cid = connect(False, cfg.sim_dt_s, cfg.solver_iterations)
    add_plane(cid)
    hum = Humanoid(cid, model, cfg.humanoid_params())
    q0 = model.standard_q()
    hum.reset(q0)
    steps = int(round(sim_s / cfg.sim_dt_s))
    t0 = time.perf_counter()
    for _ in range(steps):
        hum.command(q0)
        pb.stepSimulation(physicsClientId=cid)
    physics_s = time.perf_counter() - t0
    pb.disconnect(cid)

    # 4. full loop
    res = walk(plan, robot, cfg, None, progress=False, write_outputs=False)
    rows = [
        ("steps added (timeline + dry-run correction)", f"{add_s * 1e3:.1f} ms"),
        ("pattern generator per 5 ms tick", f"{pattern_us:.0f} us"),
        ("whole-body tick (pattern + c_err + leg IK)", f"{wholebody_us:.0f} us"),
        (f"physics only, {sim_s:.1f} s simulated (baseline)", f"{physics_s:.2f} s  (RTF {sim_s / physics_s:.2f})"),
        (f"full walk loop, {res['simulated_s']:.1f} s simulated", f"{res['wall_s']:.2f} s  (RTF {res['real_time_factor']:.2f})"),
        ("kinematic pre-check (pattern + IK over the plan, open loop)", f"{res['kinematic_check_s']:.2f} s"),
        ("fell / ZMP inside", f"{res['fell']} / {res['zmp_inside_share']:.4f}"),
    ]
    w = max(len(r[0]) for r in rows)
    print(f"{'quantity':<{w}}  value")
    for k, v in rows:
        print(f"{k:<{w}}  {v}")
    out = {
        "benchmark": "walk", "pattern_tick_us": round(pattern_us, 1), "wholebody_tick_us": round(wholebody_us, 1),
        "physics_only_s": round(physics_s, 3), "walk_wall_s": round(res["wall_s"], 3),
        "simulated_s": res["simulated_s"], "real_time_factor": round(res["real_time_factor"], 3),
        "baseline": "pybullet physics only (standing, same simulated time)",
        "ratio_vs_baseline": round(res["wall_s"] / physics_s * (sim_s / res["simulated_s"]), 3),
        "kinematic_check_s": round(res["kinematic_check_s"], 3),
        "fell": res["fell"], "zmp_inside_share": round(res["zmp_inside_share"], 4),
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
