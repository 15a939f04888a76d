"""A scripted walkthrough as users write one: build a scene in code (no YAML), run the online
navigation loop through the library API with a goal, and keep the top view, the walk's video and
the summary.

    .venv/bin/python examples/navigate_in_code.py --out runs/example_nav            # stereo, closed loop
    .venv/bin/python examples/navigate_in_code.py --out /tmp/x --quick              # exact depth, no walk

The scene: a low beam across a 4 m wide room (walk around it or duck under it: the planner
decides by cost) and a box on the way back to the centre line.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from voxwalk.online.pipeline import RunConfig, run_online  # noqa: E402
from voxwalk.robot.config import load_robot  # noqa: E402
from voxwalk.scene import Box, Floor, SceneConfig  # noqa: E402


def make_scene(beam_underside_m: float = 1.55, room_width_m: float = 4.0) -> SceneConfig:
    """Walls around a room, a beam across part of it, a box: all as dataclasses."""
    w = room_width_m / 2
    wall_h = 2.0
    boxes = (
        Box(name="beam", center_m=(2.5, 0.4, beam_underside_m + 0.15), size_m=(0.6, 2.4, 0.3)),
        Box(name="box", center_m=(4.2, -0.9, 0.3), size_m=(0.5, 0.5, 0.6)),
        Box(name="left_wall", center_m=(2.5, w + 0.05, wall_h / 2), size_m=(8.0, 0.1, wall_h)),
        Box(name="right_wall", center_m=(2.5, -w - 0.05, wall_h / 2), size_m=(8.0, 0.1, wall_h)),
        Box(name="end_wall", center_m=(6.55, 0.0, wall_h / 2), size_m=(0.1, room_width_m + 0.2, wall_h)),
        Box(name="back_wall", center_m=(-1.05, 0.0, wall_h / 2), size_m=(0.1, room_width_m + 0.2, wall_h)),
    )
    return SceneConfig(name="example_room", description="beam and box in a room, built in code",
                       floor=Floor(center_m=(2.75, 0.0), size_m=(8.0, room_width_m + 1.0)), boxes=boxes)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--goal", nargs=2, type=float, default=(5.5, 0.0), metavar=("X", "Y"))
    ap.add_argument("--quick", action="store_true", help="exact depth and no simulated walk (for CI)")
    args = ap.parse_args(argv)
    cfg = RunConfig(depth="gt" if args.quick else "stereo", closed_loop=not args.quick,
                    goal_xy_m=tuple(args.goal))
    summary = run_online(make_scene(), load_robot("talos"), cfg, Path(args.out), overwrite=True,
                         progress=not args.quick)
    out = Path(args.out)
    print(f"{summary['stop']['kind']}: {summary['stop']['reason']} ({summary['steps']} steps, "
          f"{summary['path_length_m']:.2f} m, {summary['views']} views)")
    print(f"top view: {out / 'topview.png'}" + ("" if args.quick else f", video: {out / 'walk' / 'video.mp4'}"))
    print(json.dumps({k: summary[k] for k in ("reached", "min_waist_height_m", "folded_arms_steps")}))
    return summary


if __name__ == "__main__":
    main()
