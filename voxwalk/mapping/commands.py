"""``voxwalk map`` and ``voxwalk eval map``: thin click layers over :mod:`voxwalk.mapping.pipeline`
and :mod:`voxwalk.evaluation.map_eval`."""

from __future__ import annotations

import json
from pathlib import Path

import click

from ..config import resolve
from ..errors import VoxwalkError
from ..options import FINITE, ConfigOptions, opt
from .config import MapConfig


# the options taken from MapConfig's fields (help, unit, default: config.py), in --help's order
MAP_OPTIONS = ConfigOptions(
    MapConfig, "resolution_m", opt("bounds_min_m", metavar="X Y Z"), opt("bounds_max_m", metavar="X Y Z"), "p_thd",
    "band_min_m", "band_max_m", "frame_step", "max_frames", "max_memory_mb",
    opt("inf_as_free", "--inf-as-free/--inf-as-unknown"))


@click.command("map")
@click.argument("dataset", required=False, type=click.Path(path_type=Path))
@click.option("--out", type=click.Path(path_type=Path), help="output folder (map.npz, map.ply voxel grid, map_points.ply, map.bt, renders, "
              "summary.json)")
@click.option("--depth", type=click.Choice(["gt", "stereo"]), default=None,
              help="range source: the dataset's exact depth (gt) or `voxwalk stereo` output (stereo); "
                   "default stereo when --stereo is given, else gt")
@click.option("--stereo", "stereo_dir", type=click.Path(path_type=Path),
              help="output folder of `voxwalk stereo` (reads DIR/depth/NNNNNN.pfm)")
@click.option("--config", "config_file", type=click.Path(path_type=Path),
              help="MapConfig YAML (e.g. configs/map/paper.yaml); flags override it")
@MAP_OPTIONS
@click.option("--no-render", is_flag=True, help="skip the Open3D PNG renders")
@click.option("--render", "render_path", type=click.Path(path_type=Path),
              help="only re-render an existing MAP.npz (into --out, default its folder)")
@click.option("--overwrite", is_flag=True, help="replace a non-empty --out (written as a set: the old folder goes "
                                              "only once the new one is complete)")
@click.option("--quiet", is_flag=True, help="no progress bar")
@click.option("--rerun", "rerun_path", type=click.Path(path_type=Path), default=None,
              help="also record the views and the map per view into FILE.rrd (open with `rerun FILE.rrd`)")
def map_cmd(dataset, out, depth, stereo_dir, config_file, resolution_m, bounds_min_m, bounds_max_m, p_thd,
            band_min_m, band_max_m, frame_step, max_frames, max_memory_mb, inf_as_free, no_render, render_path,
            overwrite, quiet, rerun_path):
    """Accumulate DATASET's left-camera depth into a 3D grid map (paper III-C, III-D).

    \b
    voxwalk map datasets/sample_gates --out runs/map --config configs/map/paper.yaml
    voxwalk map DATASET --out OUT --stereo STEREO_OUT        # stereo depth
    voxwalk map --render OUT/map.npz                         # re-render a map
    """
    from . import pipeline

    if render_path is not None:
        if dataset is not None:
            raise VoxwalkError("--render MAP.npz re-renders an existing map; give no DATASET with it")
        res = pipeline.rerender(render_path, out, p_thd=p_thd)
        for f in res["files"]:
            click.echo(f)
        return
    if dataset is None or out is None:
        raise VoxwalkError("expected DATASET and --out OUT (or --render MAP.npz)")
    if depth is None:
        depth = "stereo" if stereo_dir is not None else "gt"
    if depth == "gt" and stereo_dir is not None:
        raise VoxwalkError("--stereo DIR given with --depth gt; drop one of them")
    overrides = {**MAP_OPTIONS.overrides(locals()), "render": False if no_render else None}
    cfg = resolve(MapConfig, config_file, overrides)
    summary = pipeline.build_map(dataset, out, cfg, depth=depth, stereo_dir=stereo_dir, progress=not quiet,
                                 overwrite=overwrite, rerun_path=rerun_path)
    c = summary["classes"]
    g = summary["grid"]
    t = summary["timing"]
    upd = t["update_ms_median_after_first"]
    click.echo(f"map {'x'.join(map(str, g['shape']))} = {g['num_voxels']:,} voxels at {g['resolution_m']} m, "
               f"{summary['memory']['state_mib']:.1f} MiB; {t['frames']} frames ({depth} depth), "
               f"update {upd if upd is None else round(upd, 1)} ms/frame after the first")
    click.echo("occupied {OCCUPIED:,}  vacant {VACANT:,}  hidden {HIDDEN:,}  unknown {UNKNOWN:,}  "
               "out-of-view {OUT_OF_VIEW:,}".format(**c))
    r = summary.get("render")
    if r is not None and not r.get("ok"):
        click.echo(f"warning: renders skipped: {r.get('error')}", err=True)
    click.echo(f"wrote {out / 'map.npz'}, {out / 'map.ply'} (Open3D voxel grid), {out / 'map_points.ply'} "
               f"(voxel centres), {out / 'map.bt'} (OctoMap), {out / 'summary.json'}")
    if rerun_path is not None:
        click.echo(f"wrote {rerun_path} (Rerun recording; open with `rerun {rerun_path}`)")
    off = summary["octomap"]["offset_m"]
    if any(off):
        click.echo(f"note: map.bt is shifted by ({off[0]:+.3f}, {off[1]:+.3f}, {off[2]:+.3f}) m onto OctoMap's "
                   "cell grid (cells span [n, n+1) x resolution)")


@click.command("map")
@click.argument("map_path", type=click.Path(path_type=Path))
@click.option("--scene", required=True, help="scene name (configs/scenes) or YAML path the map was made in")
@click.option("--p-thd", "p_thd", type=FINITE, help="evaluate at this threshold instead of the map's")
@click.option("--tolerance-vox", type=click.IntRange(0, 100), default=1, show_default=True,
              help="occupied voxels within this many voxels of a solid count as correct (tolerant scores)")
@click.option("--out", "out_json", type=click.Path(path_type=Path), help="also write the figures as JSON")
def eval_map_cmd(map_path, scene, p_thd, tolerance_vox, out_json):
    """Compare MAP.npz with the scene's exact geometry voxelised on the same grid."""
    from ..evaluation.map_eval import evaluate_map_file, format_report
    from ..formats.atomic import atomic_write_json

    res = evaluate_map_file(map_path, scene, p_thd=p_thd, tolerance_vox=tolerance_vox)
    click.echo(format_report(res))
    if out_json is not None:
        atomic_write_json(out_json, res)
    else:
        click.echo(json.dumps(res))


COMMANDS = [map_cmd]
EVAL_COMMANDS = [eval_map_cmd]
