"""``voxwalk run``: thin CLI over :func:`voxwalk.online.pipeline.run_online`."""

from __future__ import annotations

import json
import math

import click

from ..config import resolve
from ..options import ConfigOptions, opt
from .pipeline import RunConfig

# the options taken from RunConfig's fields (help, unit, default: pipeline.py), in --help's order
RUN_OPTIONS = ConfigOptions(
    RunConfig, "depth", opt("steps_per_cycle", type=click.IntRange(1, 100)),
    opt("max_cycles", type=click.IntRange(1, 10_000)), "walk", opt("closed_loop", is_flag=True),
    opt("goal_xy_m", "--goal", param="goal", metavar="X Y"), opt("goal_yaw_rad", param="goal_yaw", metavar="RAD"))


@click.command("run")
@click.option("--scene", "scene_name", default="gates", show_default=True, help="Scene name or YAML path.")
@click.option("--robot", "robot_name", default="talos", show_default=True, help="Robot config name or YAML path.")
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False), help="Output folder.")
@RUN_OPTIONS
@click.option("--goal-from-scene", is_flag=True, help="Use the scene's navigation goal (nav/... scenes).")
@click.option("--config", "config_file", type=click.Path(dir_okay=False), default=None, help="Run config YAML.")
@click.option("--overwrite", is_flag=True, help="Replace a previous run in --out.")
@click.option("--rerun", "rerun_path", type=click.Path(dir_okay=False), default=None,
              help="also record the run into FILE.rrd (views, map, plans, robot, CoM/ZMP; open with `rerun FILE.rrd`)")
@click.option("--quiet", is_flag=True, help="No progress bar.")
def run_cmd(scene_name, robot_name, out_dir, depth, steps_per_cycle, max_cycles, walk, closed_loop, goal, goal_yaw,
            goal_from_scene, config_file, overwrite, rerun_path, quiet):
    """The online loop: view -> stereo -> accumulate the 3D grid map -> plan -> step, repeated.

    Writes the views (OUT/capture, a dataset), the map (map.npz), the executed steps
    (plan.json, a Fig. 13 plot plan.png), config.yaml and summary.json; with --walk also the
    PyBullet walk of those steps (OUT/walk).
    """
    from ..formats.outdir import check_out, staged_output
    from ..errors import VoxwalkError
    from ..robot.config import load_robot
    from ..scene import load_scene
    from .pipeline import run_online

    check_out(out_dir, overwrite=overwrite)
    if rerun_path is not None:
        from ..rerun_log import check_rerun_path

        check_rerun_path(rerun_path, out_dir, [])
    scene = load_scene(scene_name)
    if goal_from_scene:
        if scene.navigation is None:
            raise VoxwalkError(f"--goal-from-scene: scene {scene.name!r} has no navigation block")
        goal = goal or tuple(scene.navigation.goal_xy_m)
        goal_yaw = goal_yaw if goal_yaw is not None else scene.navigation.goal_yaw_rad
    for name, v in (("--goal", goal), ("--goal-yaw", goal_yaw)):
        if v is not None and not all(math.isfinite(x) for x in (v if isinstance(v, tuple) else (v,))):
            raise VoxwalkError(f"{name}: expected finite numbers, got {v}")
    if goal_yaw is not None and goal is None:
        raise VoxwalkError("--goal-yaw: expected a --goal X Y with it")
    cfg = resolve(RunConfig, config_file, {**RUN_OPTIONS.overrides(locals()), "closed_loop": closed_loop or None})
    robot = load_robot(robot_name)
    with staged_output(out_dir, overwrite=overwrite) as tmp:  # written as a set, renamed at the end
        summary = run_online(scene, robot, cfg, tmp, overwrite=True, progress=not quiet, rerun_path=rerun_path)
    stop = summary["stop"]
    if rerun_path is not None:
        click.echo(f"wrote {rerun_path} (Rerun recording; open with `rerun {rerun_path}`)")
    if summary.get("mode") == "navigate":
        click.echo(f"{summary['steps']} steps, {summary['path_length_m']:.2f} m in {summary['views']} views; "
                   f"{stop['kind']}: {stop['reason']}")
        click.echo(json.dumps({k: summary[k] for k in ("reached", "goal_distance_m", "min_waist_height_m",
                                                       "max_torso_yaw_rad", "folded_arms_steps",
                                                       "min_body_clearance_m")}))
        return
    click.echo(f"{summary['steps']} steps to x = {summary['end_x_m']:.2f} m in {summary['views']} views"
               + (f"; stopped: {stop['reason']}" if stop else ""))
    click.echo(json.dumps({k: summary[k] for k in ("min_waist_height_m", "max_torso_yaw_rad", "folded_arms_steps",
                                                   "min_height_clearance_m", "min_width_clearance_m")}))


COMMANDS = [run_cmd]
