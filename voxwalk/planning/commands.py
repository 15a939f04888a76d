"""``voxwalk plan``: a thin click layer over :func:`voxwalk.planning.pipeline.run_plan`."""

from __future__ import annotations

from pathlib import Path

import click

from ..config import resolve
from ..options import FINITE, POSITIVE, PROBABILITY, ConfigOptions, opt
from .planner import PlanConfig


# the options taken from PlanConfig's fields (help, unit, default: planner.py, movable.py), in --help's order
PLAN_OPTIONS_START = ConfigOptions(PlanConfig, opt("start_xy_m", "--start", metavar="X Y"), "goal_x_m")
PLAN_OPTIONS = ConfigOptions(PlanConfig, opt("lookahead_m", type=POSITIVE), opt("movable.p_thd", type=PROBABILITY),
                             opt("movable.min_observations", type=click.IntRange(0, 65535)))


@click.command("plan")
@click.argument("map_path", type=click.Path(path_type=Path))
@click.option("--robot", default="talos", show_default=True,
              help="robot config name or YAML (envelope from its URDF), or a `kind: envelope` YAML of numbers "
                   "(e.g. hrp2_envelope)")
@click.option("--out", required=True, type=click.Path(path_type=Path),
              help="output folder (plan.json, plan.png, config.yaml, summary.json)")
@click.option("--config", "config_file", type=click.Path(path_type=Path),
              help="PlanConfig YAML (e.g. configs/plan/paper.yaml); flags override it")
@click.option("--scene", default=None, help="scene name or YAML the map was made in: start pose and true "
                                            "obstacle extents for the plot and summary")
@PLAN_OPTIONS_START
@click.option("--goal", "goal_xy", type=(FINITE, FINITE), default=None, metavar="X Y",
              help="navigate to this feet-centre position [m] with the whole-body navigation planner "
                   "(turns, side steps, the posed body, unobserved space not free)")
@click.option("--goal-yaw", "goal_yaw", type=FINITE, default=None, metavar="RAD", help="with --goal: arrival heading [rad]")
@click.option("--start-yaw", "start_yaw", type=FINITE, default=None, help="with --goal: start heading [rad]")
@PLAN_OPTIONS
@click.option("--overwrite", is_flag=True, help="replace a non-empty --out (the old folder goes once the new one is "
                                              "complete)")
def plan_cmd(map_path, robot, out, config_file, scene, start_xy_m, goal_x_m, goal_xy, goal_yaw, start_yaw, lookahead_m,
             p_thd, min_observations, overwrite):
    """Plan steps through MAP.npz's (or an OctoMap .bt's) movable space: waist height, step length,
    walking width, upper-body posture and view direction per step (paper IV-B), until the space ends
    or no posture fits; with --goal, navigate to the goal (turns, side steps, the posed body).

    \b
    voxwalk plan runs/map/map.npz --robot talos --out runs/plan --scene gates
    voxwalk plan MAP --robot hrp2_envelope --out OUT --config configs/plan/paper.yaml
    """
    from ..formats.outdir import check_out, staged_output
    from .pipeline import run_plan

    check_out(out, [map_path], overwrite)
    if goal_xy is not None or goal_yaw is not None:
        _plan_goal(map_path, robot, out, config_file, scene, start_xy_m, start_yaw, goal_xy, goal_yaw, overwrite)
        return
    overrides = {**PLAN_OPTIONS_START.overrides(locals()), **PLAN_OPTIONS.overrides(locals())}
    cfg = resolve(PlanConfig, config_file, overrides)
    with staged_output(out, overwrite=overwrite, inputs=[map_path]) as tmp:  # written as a set
        s = run_plan(map_path, robot, tmp, cfg, scene=scene)
    s["files"] = [str(out / Path(f).name) for f in s["files"]]
    e = s["envelope"]
    click.echo(f"{s['robot']}: standard {e['standard_width_m']:.3f} x {e['standard_height_m']:.3f} m (w x h), "
               f"narrowest {e['narrowest_width_m']:.3f} m, lowest waist {e['lowest_waist_height_m']:.3f} m")
    def mm(v):
        return "-" if v is None else f"{v:.3f}"

    click.echo(f"{s['steps']} steps from x = {s['start_x_m']:.2f} to {s['end_x_m']:.2f} m; waist >= "
               f"{mm(s['min_waist_height_m'])} m, width >= {mm(s['min_robot_width_m'])} m; clearance >= "
               f"{mm(s['min_height_clearance_m'])} m (height), {mm(s['min_width_clearance_m'])} m (width); "
               f"{s['timing']['per_step_ms']:.2f} ms/step")
    for g in s.get("gates", []):
        if g["passed"]:
            click.echo(f"  {g['name']}: passed, body {mm(g.get('robot_width_m'))} x {mm(g.get('robot_height_m'))} m "
                       f"in the {g['opening_width_m']} x {g['opening_height_m']} m opening")
        else:
            click.echo(f"  {g['name']}: not passed")
    if s["stop"] is not None:
        click.echo(f"stop: {s['stop']['reason']}")
    click.echo(f"wrote {', '.join(s['files'])}")


def _plan_goal(map_path, robot, out, config_file, scene, start_xy_m, start_yaw, goal_xy, goal_yaw, overwrite):
    import math

    from ..errors import VoxwalkError
    from ..formats.outdir import staged_output
    from ..scene import load_scene
    from .goal_pipeline import run_plan_goal
    from .navigate import Goal, NavConfig

    if goal_xy is None:
        raise VoxwalkError("--goal-yaw: expected a --goal X Y with it")
    vals = list(goal_xy) + [v for v in (goal_yaw, start_yaw) if v is not None] + list(start_xy_m or ())
    if not all(math.isfinite(v) for v in vals):
        raise VoxwalkError(f"--goal/--goal-yaw/--start/--start-yaw: expected finite numbers, got {vals}")
    cfg = resolve(NavConfig, config_file, {})
    sc = load_scene(scene) if scene is not None else None
    start = None
    if start_xy_m is not None or start_yaw is not None:
        base = (sc.start_xy_m if sc is not None else (0.0, 0.0)) if start_xy_m is None else start_xy_m
        start = (float(base[0]), float(base[1]), float(start_yaw or 0.0))
    with staged_output(out, overwrite=overwrite, inputs=[map_path]) as tmp:  # written as a set
        s = run_plan_goal(map_path, robot, tmp, Goal(goal_xy[0], goal_xy[1], goal_yaw), cfg, start, sc)
    click.echo(f"{s['steps']} steps, path {s['path_length_m']:.2f} m; {s['stop']['kind']}: {s['stop']['reason']}")
    click.echo(f"wrote {', '.join(s['files'])}")


COMMANDS = [plan_cmd]
