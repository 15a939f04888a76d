"""``voxwalk stereo``, ``voxwalk calibrate`` and ``voxwalk eval stereo``: thin layers over the pipeline."""

from __future__ import annotations

import json
from pathlib import Path

import click

from ..config import resolve
from ..errors import VoxwalkError
from ..options import POSITIVE, ConfigOptions, opt
from .config import StereoConfig


# the options taken from StereoConfig's fields (help, unit, default: config.py), in --help's order
STEREO_OPTIONS = ConfigOptions(
    StereoConfig, "matcher", opt("window_half_px", type=click.IntRange(0, 64)), opt("min_depth_m", type=POSITIVE),
    opt("max_depth_m", type=POSITIVE), opt("min_disparity_px", type=click.IntRange(0, 4096)),
    opt("num_disparities", type=click.IntRange(1, 4096)), opt("trinocular", "--trinocular/--binocular"),
    opt("write_cloud", "--cloud", is_flag=True))


@click.command("stereo")
@click.argument("input_path", metavar="INPUT", type=click.Path(path_type=Path))
@click.option("--out", "out_dir", required=True, type=click.Path(path_type=Path), help="output folder")
@click.option("--config", "config_file", type=click.Path(path_type=Path), default=None, help="YAML config (StereoConfig keys)")
@STEREO_OPTIONS
@click.option("--no-filters", is_flag=True, help="turn the seven filters off (raw winner-take-all + sub-pixel)")
@click.option("--calibration", type=click.Path(path_type=Path), default=None,
              help="calibration file from `voxwalk calibrate`: undistort + rectify through lookup tables first")
@click.option("--gt", is_flag=True, help="evaluate against the ground truth (dataset depth or disp0GT.pfm)")
@click.option("--overwrite", is_flag=True, help="redo frames already done")
@click.option("--quiet", is_flag=True, help="no progress bar")
@click.option("--ray", "use_ray", is_flag=True,
              help="match the frames / scenes on a Ray cluster (same files as without it; see --address)")
@click.option("--address", default=None, metavar="HOST:PORT",
              help="with --ray: the cluster's head (`ray start --head`); default a local Ray")
def stereo(input_path, out_dir, config_file, matcher, window_half_px, min_depth_m, max_depth_m, min_disparity_px,
           num_disparities, trinocular, no_filters, write_cloud, calibration, gt, overwrite, quiet, use_ray, address):
    """Disparity, depth, masks and colour maps for every frame of INPUT.

    INPUT: a voxwalk dataset, a Middlebury 2014 or ETH3D two-view scene (im0.png, im1.png,
    calib.txt) or a folder of scenes, or a KITTI 2012/2015 folder (training/image_2, image_3 or
    colored_0, colored_1). With --gt: Middlebury's metrics, plus KITTI's D1 or ETH3D's bad-1.0 /
    bad-2.0, per scene. Frames already in OUT are skipped unless --overwrite. With --ray the
    frames are matched on a Ray cluster, the files written here as without it.
    """
    from .pipeline import metrics_table, run_stereo

    overrides = STEREO_OPTIONS.overrides(locals())
    if no_filters:
        overrides.update({k: False for k in ("competitive", "limit", "min_sad", "sharpness", "texture", "spike")})
    if address is not None and not use_ray:
        raise VoxwalkError(f"--address {address}: expected --ray with it (the Ray cluster to match the frames on)")
    cfg = resolve(StereoConfig, config_file, overrides)
    summary = run_stereo(input_path, out_dir, cfg, overwrite=overwrite, gt=gt, calibration=calibration,
                         progress=not quiet, ray=use_ray, address=address)
    agg = summary["aggregate"]
    line = f"{agg['frames']} frame(s) -> {out_dir}: density {agg.get('density_pct_mean', float('nan')):.1f} %"
    if "match_s_mean" in agg:
        line += f", {1e3 * agg['match_s_mean']:.1f} ms per frame"
    if "metrics_mean" in agg:
        m = agg["metrics_mean"]
        line += f", bad-2.0 {m['bad_2_pct']:.2f} %, avgerr {m['avgerr_px']:.3f} px"
        if "kitti_pooled" in agg:
            line += f", KITTI D1-all {agg['kitti_pooled']['kitti_d1_all_pct']:.2f} % (pooled)"
    click.echo(line)
    table = metrics_table(summary)
    if table:
        click.echo(table)


@click.command("stereo")
@click.argument("pred", type=click.Path(path_type=Path))
@click.argument("gt", type=click.Path(path_type=Path))
@click.option("--json", "as_json", is_flag=True, help="print the metrics as JSON")
def eval_stereo(pred, gt, as_json):
    """Middlebury metrics of PRED (a `voxwalk stereo` output or a PFM) against GT.

    GT: the dataset PRED was made from (exact depth -> disparity), a Middlebury or ETH3D scene or
    folder of scenes (disp0GT.pfm), a KITTI folder (disp_occ_0/), or a disparity PFM.
    """
    from .pipeline import evaluate

    res = evaluate(pred, gt)
    if as_json:
        click.echo(json.dumps(res, indent=2))
        return
    keys = ["density_pct", "invalid_pct", "bad_0.5_pct", "bad_1_pct", "bad_2_pct", "bad_4_pct", "avgerr_px", "rms_px"]
    keys += [k for k in ("kitti_d1_all_pct", "kitti_d1_noc_pct", "eth3d_bad_1.0_all_pct", "eth3d_bad_2.0_all_pct")
             if all(k in f for f in res["frames"])]  # each benchmark's own figures beside Middlebury's
    click.echo("frame".ljust(12) + "".join(k.rjust(13) for k in keys))
    for f in res["frames"]:
        click.echo(str(f["name"]).ljust(12) + "".join(f"{f[k]:13.3f}" for k in keys))
    agg = res.get("aggregate")
    if agg and len(res["frames"]) > 1:
        click.echo("mean".ljust(12) + "".join(f"{agg[k]:13.3f}" for k in keys))


@click.command("calibrate")
@click.argument("input_path", metavar="INPUT", type=click.Path(path_type=Path))
@click.option("--out", "out_path", required=True, type=click.Path(path_type=Path), help="calibration file to write (JSON)")
@click.option("--pattern", nargs=2, type=click.IntRange(2, 100), default=(9, 6), show_default=True,
              help="inner corners of the chessboard: columns rows")
@click.option("--square", "square_m", type=POSITIVE, default=0.06, show_default=True, help="square size [m]")
@click.option("--min-views", type=click.IntRange(3, 10_000), default=5, show_default=True,
              help="pairs with the board found in both images needed (at least 3)")
@click.option("--fix-distortion", is_flag=True, help="assume no lens distortion (ideal pinholes)")
@click.option("--quiet", is_flag=True, help="no progress bar")
def calibrate(input_path, out_path, pattern, square_m, min_views, fix_distortion, quiet):
    """Stereo calibration + rectification from chessboard pairs in INPUT: left/ and right/ images
    paired by identical names or by the frame number in the names (e.g. a dataset from `voxwalk
    capture --scene chessboard --trajectory random`), or one folder of left01.jpg ... right01.jpg
    ... (OpenCV's samples) paired by frame number. Prints which pairs were used.

    Prints the RMS reprojection error and the baseline; `voxwalk stereo --calibration FILE` then
    rectifies through lookup tables before matching.
    """
    from .calibrate import calibrate_pairs

    cal = calibrate_pairs(input_path, tuple(pattern), square_m, out_path, min_views=min_views,
                          fix_distortion=fix_distortion, progress=not quiet)
    click.echo(f"pairs by {cal['pairing']}:")
    for pr in cal["pairs"]:
        click.echo(f"  {pr['left']} + {pr['right']}: {pr['status']}")
    if cal["unpaired"]:
        click.echo(f"  without a partner (ignored): {', '.join(cal['unpaired'])}")
    click.echo(f"{cal['views_found']}/{cal['views_total']} pairs used: RMS {cal['rms_px']:.3f} px, "
               f"baseline {cal['baseline_m'] * 1e3:.2f} mm -> {out_path}")


COMMANDS = [stereo, calibrate]
EVAL_COMMANDS = [eval_stereo]
