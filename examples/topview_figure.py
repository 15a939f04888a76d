"""The top-view figure (voxwalk.planning.topview) for a navigation-suite scene.

    .venv/bin/python examples/topview_figure.py [--scene nav/gates_walled] [--out docs/images/planning_topview_gates_walled.png]

Plans with today's planner (`voxwalk plan`: straight along +x, no goal) on an ideal-sensor map of
the scene (voxwalk.planning.synthetic.scene_map, 2 cm) and draws its steps over the scene's exact
free height per column (voxwalk.planning.topview.scene_free_height, 2 cm), the true obstacles and
the scene's goal. The planner does not take the goal yet: it walks on past it until it stops.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main(argv: list[str] | None = None) -> None:
    from voxwalk.formats.atomic import atomic_write_bytes
    from voxwalk.formats.plan import load_plan
    from voxwalk.mapping.grid import GridSpec
    from voxwalk.planning.pipeline import run_plan
    from voxwalk.planning.synthetic import scene_map
    from voxwalk.planning.topview import scene_free_height, topview_png
    from voxwalk.scene import load_scene, scene_boxes

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", default="nav/gates_walled")
    ap.add_argument("--out", default=str(ROOT / "docs" / "images" / "planning_topview_gates_walled.png"))
    a = ap.parse_args(argv)

    sc = load_scene(a.scene)
    (cx, cy), (sx, sy) = sc.floor.center_m, sc.floor.size_m
    with tempfile.TemporaryDirectory() as tmp:
        spec = GridSpec.from_bounds((sc.start_xy_m[0], -1.2, 0.0), (cx + sx / 2 - 0.5, 1.2, 2.1), 0.02)
        scene_map(sc, spec).save(Path(tmp) / "map.npz")
        summary = run_plan(Path(tmp) / "map.npz", "talos", Path(tmp) / "plan", scene=sc)
        plan = load_plan(Path(tmp) / "plan" / "plan.json")
    xs = [c for b in scene_boxes(sc) for c in b.corners()[:, 0]]
    ys = [c for b in scene_boxes(sc) for c in b.corners()[:, 1]]
    ext = (max(min(xs), cx - sx / 2) - 0.4, min(max(xs), cx + sx / 2) + 0.4,  # the walls, not all the floor
           max(min(ys), cy - sy / 2) - 0.4, min(max(ys), cy + sy / 2) + 0.4)
    free = scene_free_height(sc, ext, 0.02)
    feet = {"left": (plan.start.x_m, plan.start.y_m + 0.085), "right": (plan.start.x_m, plan.start.y_m - 0.085)}
    path = [plan.start.x_m, plan.start.y_m]
    pts = [path]
    for s in plan.steps:
        feet[s.swing_foot] = (s.foot.x_m, s.foot.y_m)
        pts.append(list(np.mean([feet["left"], feet["right"]], axis=0)))
    stop = plan.stop.reason if plan.stop else None
    png = topview_png(free, ext, plan.steps, scene=sc, path_xy_m=pts, goal_xy_m=sc.navigation.goal_xy_m,
                      blocked_kind="blocked" if stop else None,
                      title=f"{sc.name}: today's straight-line planner on an ideal map (no goal yet), "
                            f"{len(plan.steps)} steps")
    atomic_write_bytes(a.out, png)
    print(f"wrote {a.out}: {len(plan.steps)} steps, stop: {stop}; min waist "
          f"{summary['min_waist_height_m']:.3f} m, min width {summary['min_robot_width_m']:.3f} m")


if __name__ == "__main__":
    main()
