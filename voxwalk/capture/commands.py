"""``voxwalk capture``: thin CLI over :func:`voxwalk.capture.pipeline.capture_dataset`."""

from __future__ import annotations

import click

from ..config import resolve
from ..options import NON_NEGATIVE, ConfigOptions, opt
from .pipeline import CaptureConfig

# the options taken from CaptureConfig's fields (help, unit, default: pipeline.py), in --help's order
CAPTURE_OPTIONS = ConfigOptions(CaptureConfig, "trajectory", "frames", opt("noise_std", type=NON_NEGATIVE),
                                opt("seed", type=click.IntRange(0, 2**32 - 1)), "renderer")


@click.command("capture")
@click.option("--scene", "scene_name", required=True, help="Bundled scene name (gates, around_robot, ...) or YAML path.")
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False), help="Dataset folder to write.")
@click.option("--robot", "robot_name", default="talos", show_default=True, help="Robot config name or YAML path.")
@CAPTURE_OPTIONS
@click.option("--config", "config_file", type=click.Path(dir_okay=False), default=None, help="Capture config YAML.")
@click.option("--overwrite", is_flag=True, help="Replace an existing dataset in --out.")
@click.option("--quiet", is_flag=True, help="No progress bar.")
def capture_cmd(scene_name, out_dir, robot_name, trajectory, frames, noise_std, seed, renderer, config_file, overwrite, quiet):
    """Render the trinocular head rig in a PyBullet scene into a dataset folder.

    Writes left/right/top PNGs, the left camera's exact depth (PFM, metres), poses
    (world_from_cam) and the rig calibration; see datasets/README.md.
    """
    from ..formats.outdir import check_out
    from ..robot.config import load_robot
    from ..scene import load_scene
    from .pipeline import capture_dataset

    check_out(out_dir, overwrite=True)  # a file, an unwritable parent: refused before any work
    scene = load_scene(scene_name)
    robot = load_robot(robot_name)
    cfg = resolve(CaptureConfig, config_file, CAPTURE_OPTIONS.overrides(locals()))
    path = capture_dataset(scene, robot, cfg, out_dir, overwrite=overwrite, progress=not quiet)
    click.echo(f"wrote {path}")


COMMANDS = [capture_cmd]
