"""The closed loop on the gates scene (`voxwalk run --scene gates --closed-loop`) with each renderer.

For each renderer ("raycast", the default, and "tiny", PyBullet's TinyRenderer, the baseline,
measured in the same run) it runs :func:`voxwalk.online.pipeline.run_online` with
``closed_loop=True`` and the RunConfig defaults (= configs/run/gates.yaml), and reports:

* real-time factor: simulated walk seconds (walk/result.json ``simulated_s``) / wall seconds of
  the whole run (world building, every view's rendering, stereo, map, plan, the walk, outputs);
* time per view per stage (summary.json ``time_per_view_s``: render, stereo, map, plan) and the
  rest of the wall time per view (mostly the simulated walk between views);
* the outcome (views, steps, end x, gates passed, stop, fall, collisions): the renderer must not
  change it.

Prints a table, then one JSON line. On a shared machine the wall times are noisy: compare the
renderers within one run, and run both orders (--renderers tiny,raycast) when the machine's load
changes: the whole-run figures are dominated by the walk, which load shifts more than the
renderer does. One run takes minutes (two closed loops).

    .venv/bin/python benchmarks/run.py [--renderers raycast,tiny] [--max-cycles 200]
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from pathlib import Path


def _one(name: str, max_cycles: int, out: Path) -> dict:
    from voxwalk.config import resolve
    from voxwalk.online.pipeline import RunConfig, run_online
    from voxwalk.robot.config import load_robot
    from voxwalk.scene import load_scene
    from voxwalk.sim.camera import use_renderer

    cfg = resolve(RunConfig, None, {"closed_loop": True, "max_cycles": max_cycles})
    with use_renderer(name):  # the loop builds RenderSettings() itself
        t0, c0 = time.perf_counter(), time.process_time()
        summary = run_online(load_scene("gates"), load_robot("talos"), cfg, out, overwrite=True, progress=False)
        wall_s, cpu_s = time.perf_counter() - t0, time.process_time() - c0
    walk_path = out / "walk" / "result.json"
    walk = json.loads(walk_path.read_text()) if walk_path.is_file() else {}
    sim_s = float(walk.get("simulated_s", 0.0))
    views = max(int(summary["views"]), 1)
    per_view = dict(summary["time_per_view_s"])
    per_view["other_s"] = wall_s / views - sum(per_view.values())
    gates = summary.get("gates", [])
    return {
        "wall_s": wall_s, "cpu_s": cpu_s, "simulated_walk_s": sim_s,
        # the walk's own video/snapshot frames (voxwalk.walking.plots.Recorder, TinyRenderer), part of other_s
        "walk_video_render_s": float(walk.get("render_s", 0.0)),
        "real_time_factor": sim_s / max(wall_s, 1e-9),
        "views": summary["views"], "steps": summary["steps"], "end_x_m": summary["end_x_m"],
        "time_per_view_s": per_view,
        "gates_passed": [g["name"] for g in gates if g.get("passed")],
        "stop": summary["stop"],
        "fell": (summary.get("walk") or {}).get("fell"),
        "collisions": len((summary.get("walk") or {}).get("collisions") or []),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--renderers", default="raycast,tiny",
                    help="comma-separated, run in this order (tiny is the baseline; default raycast,tiny)")
    ap.add_argument("--max-cycles", type=int, default=200)
    args = ap.parse_args()
    names = [n.strip() for n in args.renderers.split(",") if n.strip()]

    tmp = Path(tempfile.mkdtemp(prefix="voxwalk-bench-run-"))
    res = {}
    try:
        for name in names:
            res[name] = _one(name, args.max_cycles, tmp / name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    stages = ("render_s", "stereo_s", "map_s", "plan_s", "other_s")
    print(f"{'renderer':<10}{'wall s':>8}{'walk s':>8}{'RTF':>7}{'views':>7}" + "".join(f"{s[:-2] + ' ms':>11}" for s in stages))
    for name, r in res.items():
        print(f"{name:<10}{r['wall_s']:>8.1f}{r['simulated_walk_s']:>8.1f}{r['real_time_factor']:>7.2f}{r['views']:>7}"
              + "".join(f"{1e3 * r['time_per_view_s'][s]:>11.1f}" for s in stages))
    print("RTF: simulated walk s / wall s of the whole run; stage times per view (other: the walk between views, "
          "world building, outputs)")
    for name, r in res.items():
        print(f"{name}: the walk's video/snapshot frames took {r['walk_video_render_s']:.1f} s of the "
              f"{r['wall_s']:.1f} s (voxwalk.walking.plots.Recorder, TinyRenderer)")
    for name, r in res.items():
        print(f"{name}: {r['steps']} steps to x = {r['end_x_m']:.2f} m, gates passed {r['gates_passed']}, "
              f"stop: {(r['stop'] or {}).get('reason')}, fell {r['fell']}, collisions {r['collisions']}")
    base_name = "tiny" if "tiny" in res else names[-1]
    base = res[base_name]
    out = {"benchmark": "run", "scene": "gates", "closed_loop": True, "baseline": base_name, "order": names,
           "renderers": res}
    if len(names) > 1:
        out["speedup_wall_vs_baseline"] = {n: base["wall_s"] / r["wall_s"] for n, r in res.items()}
        out["same_outcome_as_baseline"] = {n: all(r[k] == base[k] for k in ("steps", "end_x_m", "gates_passed", "fell"))
                                           for n, r in res.items()}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
