"""The closed loop on the gates scene (`voxwalk run --scene gates --closed-loop`), three ways.

Loops (``--loops``, run in the given order, all in the same run): ``raycast`` (the default loop:
the views ray-cast with Open3D/Embree, the walk's video rendered in a second process),
``tiny`` (the views with PyBullet's TinyRenderer, video process) and ``tiny-serial`` (the
baseline, the loop as it was: TinyRenderer views and the video rendered on the simulation's
thread). Each runs :func:`voxwalk.online.pipeline.run_online` with ``closed_loop=True`` and the
RunConfig defaults (= configs/run/gates.yaml), and reports:

* real-time factor: simulated walk seconds (walk/result.json ``simulated_s``) / wall seconds of
  the whole run (world building, every view's rendering, stereo, map, plan, the walk, waiting for
  the video, outputs);
* time per view per stage (summary.json ``time_per_view_s``: render, stereo, map, plan) and the
  rest of the wall time per view (mostly the simulated walk between views);
* the outcome (views, steps, end x, gates passed, stop, fall, collisions): it must not change.

Prints a table, then one JSON line. On a shared machine the wall times are noisy: compare the
loops within one run, and run other orders when the machine's load changes. One run takes
minutes (three closed loops).

    .venv/bin/python benchmarks/run.py [--loops raycast,tiny,tiny-serial] [--max-cycles 200]
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import shutil
import tempfile
import time
from pathlib import Path


# the loops compared: (renderer of the views, walk video rendered in a second process)
LOOPS = {"raycast": ("raycast", True), "tiny": ("tiny", True), "tiny-serial": ("tiny", False)}


@contextlib.contextmanager
def _video_process(on: bool):
    """The closed loop's walk with ``WalkConfig.video_process`` = ``on`` (the walker reads its
    config from voxwalk.walking.config.load_walk_config)."""
    import voxwalk.walking.config as wc

    orig = wc.load_walk_config
    wc.load_walk_config = lambda *a, **k: dataclasses.replace(orig(*a, **k), video_process=on)
    try:
        yield
    finally:
        wc.load_walk_config = orig


def _one(name: str, max_cycles: int, out: Path) -> dict:
    from voxwalk.config import resolve
    from voxwalk.online.pipeline import RunConfig, run_online
    from voxwalk.robot.config import load_robot
    from voxwalk.scene import load_scene
    from voxwalk.sim.camera import use_renderer

    renderer, video_process = LOOPS[name]
    cfg = resolve(RunConfig, None, {"closed_loop": True, "max_cycles": max_cycles})
    with use_renderer(renderer), _video_process(video_process):  # the loop builds RenderSettings() itself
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
        # the walk's own video/snapshot frames (TinyRenderer) on the simulation's thread (serial), part of
        # other_s; with the video process: the time spent handing the frames over, and waiting at the end
        "walk_video_render_s": float(walk.get("render_s", 0.0)), "video_wait_s": float(walk.get("video_wait_s", 0.0)),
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
    ap.add_argument("--loops", default="raycast,tiny,tiny-serial",
                    help=f"comma-separated, run in this order, of {', '.join(LOOPS)} (tiny-serial, the loop before the "
                         "video process, is the baseline)")
    ap.add_argument("--max-cycles", type=int, default=200)
    args = ap.parse_args()
    names = [n.strip() for n in args.loops.split(",") if n.strip()]
    bad = [n for n in names if n not in LOOPS]
    if bad:
        ap.error(f"--loops: {bad[0]!r} is not one of {', '.join(LOOPS)}")

    tmp = Path(tempfile.mkdtemp(prefix="voxwalk-bench-run-"))
    res = {}
    try:
        for name in names:
            res[name] = _one(name, args.max_cycles, tmp / name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    stages = ("render_s", "stereo_s", "map_s", "plan_s", "other_s")
    print(f"{'loop':<12}{'wall s':>8}{'walk s':>8}{'RTF':>7}{'views':>7}" + "".join(f"{s[:-2] + ' ms':>11}" for s in stages))
    for name, r in res.items():
        print(f"{name:<12}{r['wall_s']:>8.1f}{r['simulated_walk_s']:>8.1f}{r['real_time_factor']:>7.2f}{r['views']:>7}"
              + "".join(f"{1e3 * r['time_per_view_s'][s]:>11.1f}" for s in stages))
    print("RTF: simulated walk s / wall s of the whole run; stage times per view (other: the walk between views, "
          "world building, outputs)")
    for name, r in res.items():
        where = "handed to the video process" if LOOPS[name][1] else "rendered on the simulation's thread"
        print(f"{name}: the walk's video/snapshot frames {where}: {r['walk_video_render_s']:.1f} s, waited for at "
              f"the end {r['video_wait_s']:.1f} s, of the {r['wall_s']:.1f} s")
    for name, r in res.items():
        print(f"{name}: {r['steps']} steps to x = {r['end_x_m']:.2f} m, gates passed {r['gates_passed']}, "
              f"stop: {(r['stop'] or {}).get('reason')}, fell {r['fell']}, collisions {r['collisions']}")
    base_name = "tiny-serial" if "tiny-serial" in res else names[-1]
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
