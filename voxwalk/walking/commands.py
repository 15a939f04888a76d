"""``voxwalk walk``: a thin click layer over :func:`voxwalk.walking.pipeline.walk`."""

from __future__ import annotations

import json
from pathlib import Path

import click

from ..errors import VoxwalkError
from ..options import ConfigOptions
from .config import WalkConfig

# the options taken from WalkConfig's fields (help and default: config.py; a robot's configs/walk/ROBOT.yaml
# or the walk spec may set them otherwise)
WALK_OPTIONS = ConfigOptions(WalkConfig, "compensation", "stabilizer", "video")


@click.command("walk")
@click.argument("steps", type=click.Path(path_type=Path))
@click.option("--out", type=click.Path(path_type=Path), required=True,
              help="output folder (result.json, log.npz, plots, snapshots.png, video.mp4)")
@click.option("--robot", default=None, help="robot config name or YAML (default: the plan's robot, else talos)")
@click.option("--scene", default=None, help="scene name or YAML (configs/scenes/) to walk in, with contact monitoring")
@click.option("--config", "config_file", type=click.Path(path_type=Path),
              help="WalkConfig YAML; overrides configs/walk/<robot>.yaml and the spec's walk: section")
@click.option("--gui", is_flag=True, help="show the PyBullet GUI (needs a display)")
@WALK_OPTIONS
@click.option("--overwrite", is_flag=True, help="replace a non-empty --out (the old folder goes once the new one is "
                                              "complete)")
@click.option("--rerun", "rerun_path", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="also record the walk into FILE.rrd (robot bodies, footsteps, CoM/ZMP; open with `rerun FILE.rrd`)")
@click.option("--quiet", is_flag=True, help="no progress bar")
def walk_cmd(steps, out, robot, scene, config_file, gui, compensation, stabilizer, video, overwrite, rerun_path,
             quiet):
    """Walk STEPS (plan.json, or a walk spec YAML such as configs/walk/straight_3m.yaml) with the
    ZMP preview-control pattern generator, in PyBullet.

    \b
    voxwalk walk configs/walk/straight_3m.yaml --out runs/walk_straight
    voxwalk walk runs/plan/plan.json --out runs/walk --scene gates
    voxwalk walk configs/walk/arm_motion_fig9.yaml --out runs/fig9_nocomp --no-compensation

    Exit status 0 also when the robot falls: result.json reports it (fell, fall_time_s, fall_cause).
    """
    from ..formats.outdir import check_out, staged_output
    from ..robot.config import load_robot
    from ..scene import load_scene
    from .config import load_walk_config
    from .pipeline import walk
    from .spec import load_walk_input, peek_robot

    check_out(out, [steps], overwrite)
    if rerun_path is not None:
        from ..rerun_log import check_rerun_path

        check_rerun_path(rerun_path, out, [steps])
    robot_name = robot or peek_robot(steps) or "talos"
    from ..config import load_yaml
    from ..robot.config import robot_config_path

    if load_yaml(robot_config_path(robot_name)).get("kind") == "envelope":
        raise VoxwalkError(f"robot {robot_name!r} is a size envelope without a URDF: it cannot be simulated; "
                           "walk with a robot that has one (e.g. --robot talos)")
    robot_cfg = load_robot(robot_name)
    plan, spec_over = load_walk_input(steps, robot_cfg)
    if plan.robot and robot is None and plan.robot != robot_cfg.name:
        raise VoxwalkError(f"{steps}: robot {plan.robot!r} has no config; pass --robot")
    flags = WALK_OPTIONS.overrides(locals())
    cfg = load_walk_config(robot_cfg.name, config_file, flags, spec_over, envelope_robot=str(robot_name))
    scene_cfg = load_scene(scene) if scene else None
    with staged_output(out, overwrite=overwrite, inputs=[steps]) as tmp:  # written as a set
        res = walk(plan, robot_cfg, cfg, tmp, scene=scene_cfg, gui=gui, progress=not quiet)
        if rerun_path is not None:
            from .pipeline import record_walk

            record_walk(rerun_path, plan, robot_cfg, tmp / "log.npz")
    keys = ("fell", "fall_time_s", "fall_cause", "distance_m", "zmp_inside_share", "com_error_rms_m",
            "zmp_error_rms_m", "max_abs_roll_rad", "max_abs_pitch_rad", "min_clearance_m", "real_time_factor")
    click.echo(json.dumps({k: res[k] for k in keys}, indent=1))
    click.echo(f"wrote {Path(out) / 'result.json'}")
    if rerun_path is not None:
        click.echo(f"wrote {rerun_path} (Rerun recording; open with `rerun {rerun_path}`)")


COMMANDS = [walk_cmd]
