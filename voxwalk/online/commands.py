"""``voxwalk run``: thin CLI over :func:`voxwalk.online.pipeline.run_online`."""

from __future__ import annotations

import json
import math

import click

from ..config import resolve
from ..options import FINITE


@click.command("run")
@click.option("--scene", "scene_name", default="gates", show_default=True, help="Scene name or YAML path.")
@click.option("--robot", "robot_name", default="talos", show_default=True, help="Robot config name or YAML path.")
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False), help="Output folder.")
@click.option("--depth", type=click.Choice(["stereo", "gt"]), default=None, help="Range data (default stereo).")
@click.option("--steps-per-cycle", type=click.IntRange(1, 100), default=None, help="Steps executed between two views.")
@click.option("--max-cycles", type=click.IntRange(1, 10_000), default=None, help="Give up after this many views.")
@click.option("--walk/--no-walk", default=None, help="Simulate the executed steps in PyBullet at the end.")
@click.option("--closed-loop", is_flag=True, default=None,
              help="Walk in PyBullet while perceiving: views from the simulated robot's head.")
@click.option("--goal", nargs=2, type=FINITE, default=None, metavar="X Y",
              help="Navigate to this feet-centre position [m] (default: the scene's navigation goal when "
                   "--goal-from-scene, else the paper's run along +x).")
@click.option("--goal-yaw", type=FINITE, default=None, metavar="RAD", help="Heading to arrive with [rad].")
@click.option("--goal-from-scene", is_flag=True, help="Use the scene's navigation goal (nav/... scenes).")
@click.option("--config", "config_file", type=click.Path(dir_okay=False), default=None, help="Run config YAML.")
@click.option("--overwrite", is_flag=True, help="Replace a previous run in --out.")
@click.option("--quiet", is_flag=True, help="No progress bar.")
def run_cmd(scene_name, robot_name, out_dir, depth, steps_per_cycle, max_cycles, walk, closed_loop, goal, goal_yaw,
            goal_from_scene, config_file, overwrite, quiet):
    """The online loop: view -> stereo -> accumulate the 3D grid map -> plan -> step, repeated.

    Writes the views (OUT/capture, a dataset), the map (map.npz), the executed steps
    (plan.json, a Fig. 13 plot plan.png), config.yaml and summary.json; with --walk also the
    PyBullet walk of those steps (OUT/walk).
    """
    from ..formats.outdir import check_out, staged_output
    from ..errors import VoxwalkError
    from ..robot.config import load_robot
    from ..scene import load_scene
    from .pipeline import RunConfig, run_online

    check_out(out_dir, overwrite=overwrite)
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
    cfg = resolve(RunConfig, config_file, {"depth": depth, "steps_per_cycle": steps_per_cycle,
                                           "max_cycles": max_cycles, "walk": walk,
                                           "closed_loop": closed_loop or None,
                                           "goal_xy_m": list(goal) if goal else None, "goal_yaw_rad": goal_yaw})
    robot = load_robot(robot_name)
    with staged_output(out_dir, overwrite=overwrite) as tmp:  # written as a set, renamed at the end
        summary = run_online(scene, robot, cfg, tmp, overwrite=True, progress=not quiet)
    stop = summary["stop"]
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
