"""Planning time per step on the paper's grid (Sec. V: 7 m deep from 3.5 m ahead, 2 m wide,
1.5 m high, 2 cm voxels = 351 x 101 x 76 = 2.69 M voxels; HRP-2 envelope on gates_hrp2).

Measured, each repeated and the median reported:
* online step   -- what the online loop pays per step when the map has changed: `plan_steps` with
                   max_steps = 1 from the current state (movable space of the window the step can
                   reach: body .. lookahead, then one step decision);
* baselines     -- the same single step with the NumPy reference column scan (the ratio's named
                   baseline), and with the movable space of the whole map recomputed (no window);
* amortised     -- one `plan_steps` call over the whole map, divided by its steps;
* movable space -- the column scan alone, window and whole map.
Table first, one JSON line last. Goal: online step < 10 ms.

    .venv/bin/python benchmarks/plan.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import time

import numpy as np

from voxwalk.mapping.grid import GridSpec
from voxwalk.planning.movable import movable_space
from voxwalk.planning.planner import PlanConfig, plan_steps, state_after
from voxwalk.planning.synthetic import scene_map
from voxwalk.robot.envelope import robot_envelope
from voxwalk.scene import load_scene


def timed(fn, repeats):
    ts = []
    out = None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return np.asarray(ts), out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    scene = load_scene("gates_hrp2")
    spec = GridSpec.from_bounds((3.5, -1.0, 0.0), (10.5, 1.0, 1.5), 0.02)
    gm = scene_map(scene, spec, p_thd=0.8)
    env = robot_envelope("hrp2_envelope")
    cfg = PlanConfig(movable=dataclasses.replace(PlanConfig().movable, prior_free_until_m=3.5, p_thd=0.8,
                                                 min_observations=2, free_above_map=True))
    # the full plan (also gives the states the online loop would replan from)
    t_full, plan = timed(lambda: plan_steps(gm, env, cfg, (0.0, 0.0)), args.repeats)
    n_steps = len(plan.steps)
    states = [state_after(plan, n) for n in range(n_steps - 1)]
    rng = np.random.default_rng(0)
    pick = rng.choice(len(states), size=min(20, len(states)), replace=False)
    one = dataclasses.replace(cfg, max_steps=1)
    online, base = [], []
    plan_steps(gm, env, one, states[0])  # warm-up
    for i in pick:
        st = states[i]
        t, _ = timed(lambda: plan_steps(gm, env, one, st), args.repeats)
        online.append(np.median(t))
        full_ms = movable_space(gm, dataclasses.replace(cfg.movable, prior_free_until_m=max(
            3.5, st.x_m + env.x_front_m + cfg.depth_margin_m)), (st.x_m - 1.0, spec.bounds_max_m[0]))
        t, _ = timed(lambda: (movable_space(gm, dataclasses.replace(cfg.movable, prior_free_until_m=max(
            3.5, st.x_m + env.x_front_m + cfg.depth_margin_m)), (st.x_m - 1.0, spec.bounds_max_m[0])),
            plan_steps(gm, env, one, st, movable=full_ms)), args.repeats)
        base.append(np.median(t))
    npcfg = dataclasses.replace(one, movable=dataclasses.replace(one.movable, backend="numpy"))
    numpy_ref = []
    for i in pick:
        st = states[i]
        t, _ = timed(lambda: plan_steps(gm, env, npcfg, st), args.repeats)
        numpy_ref.append(np.median(t))
    online, base, numpy_ref = 1e3 * np.asarray(online), 1e3 * np.asarray(base), 1e3 * np.asarray(numpy_ref)
    x_mid = 6.0
    t_win, _ = timed(lambda: movable_space(gm, cfg.movable, (x_mid - 0.3, x_mid + 3.6)), args.repeats)
    t_all, _ = timed(lambda: movable_space(gm, cfg.movable), args.repeats)
    load = os.getloadavg()[0]
    print(f"paper grid {spec.shape[0]}x{spec.shape[1]}x{spec.shape[2]} = {spec.num_voxels:,} voxels at "
          f"{spec.resolution_m} m; gates_hrp2, HRP-2 envelope; {n_steps} steps; "
          f"{len(pick)} states x {args.repeats} repeats; load average {load:.2f} (2 shared cores)")
    print(f"{'what':<54}{'median ms':>11}{'p90 ms':>9}{'min ms':>9}")
    rows = [("online step (window movable space + 1 step)", online),
            ("baseline: same, NumPy reference column scan", numpy_ref),
            ("baseline: whole-map movable space + 1 step", base),
            ("amortised: full plan / steps", 1e3 * t_full / n_steps),
            ("movable space, 3.9 m window", 1e3 * t_win),
            ("movable space, whole map", 1e3 * t_all)]
    for name, a in rows:
        print(f"{name:<54}{np.median(a):>11.2f}{np.percentile(a, 90):>9.2f}{np.min(a):>9.2f}")
    ok = np.median(online) < 10.0
    ratio = float(np.median(base) / np.median(online))
    ratio_np = float(np.median(numpy_ref) / np.median(online))
    print(f"goal: < 10 ms per step: {'met' if ok else 'NOT met'} ({np.median(online):.2f} ms); "
          f"{ratio_np:.2f}x faster than the NumPy reference, {ratio:.2f}x than the whole-map baseline")
    print(json.dumps({"benchmark": "plan", "grid_shape": list(spec.shape), "voxels": spec.num_voxels,
                      "steps": n_steps, "online_step_ms_median": float(np.median(online)),
                      "online_step_ms_p90": float(np.percentile(online, 90)),
                      "online_step_ms_min": float(np.min(online)),
                      "baseline_whole_map_step_ms_median": float(np.median(base)),
                      "amortised_step_ms": float(1e3 * np.median(t_full) / n_steps),
                      "movable_window_ms": float(1e3 * np.median(t_win)),
                      "movable_whole_map_ms": float(1e3 * np.median(t_all)),
                      "numpy_reference_step_ms_median": float(np.median(numpy_ref)),
                      "ratio_vs_numpy_reference": ratio_np, "ratio_vs_whole_map_baseline": ratio, "goal_ms": 10.0, "goal_met": bool(ok),
                      "load_average_1min": load, "repeats": args.repeats}))


if __name__ == "__main__":
    main()
