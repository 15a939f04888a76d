"""``voxwalk run``: thin CLI over :func:`voxwalk.online.pipeline.run_online`."""

from __future__ import annotations

import json

import click

from ..config import resolve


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
@click.option("--config", "config_file", type=click.Path(dir_okay=False), default=None, help="Run config YAML.")
@click.option("--overwrite", is_flag=True, help="Replace a previous run in --out.")
@click.option("--quiet", is_flag=True, help="No progress bar.")
def run_cmd(scene_name, robot_name, out_dir, depth, steps_per_cycle, max_cycles, walk, closed_loop, config_file,
            overwrite, quiet):
    """The online loop: view -> stereo -> accumulate the 3D grid map -> plan -> step, repeated.

    Writes the views (OUT/capture, a dataset), the map (map.npz), the executed steps
    (plan.json, a Fig. 13 plot plan.png), config.yaml and summary.json; with --walk also the
    PyBullet walk of those steps (OUT/walk).
    """
    from ..formats.outdir import check_out, staged_output
    from ..robot.config import load_robot
    from ..scene import load_scene
    from .pipeline import RunConfig, run_online

    check_out(out_dir, overwrite=overwrite)
    cfg = resolve(RunConfig, config_file, {"depth": depth, "steps_per_cycle": steps_per_cycle,
                                           "max_cycles": max_cycles, "walk": walk,
                                           "closed_loop": closed_loop or None})
    scene, robot = load_scene(scene_name), load_robot(robot_name)
    with staged_output(out_dir, overwrite=overwrite) as tmp:  # written as a set, renamed at the end
        summary = run_online(scene, robot, cfg, tmp, overwrite=True, progress=not quiet)
    stop = summary["stop"]
    click.echo(f"{summary['steps']} steps to x = {summary['end_x_m']:.2f} m in {summary['views']} views"
               + (f"; stopped: {stop['reason']}" if stop else ""))
    click.echo(json.dumps({k: summary[k] for k in ("min_waist_height_m", "max_torso_yaw_rad", "folded_arms_steps",
                                                   "min_height_clearance_m", "min_width_clearance_m")}))


COMMANDS = [run_cmd]
