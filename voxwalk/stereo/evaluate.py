"""Metrics of written stereo results (``voxwalk eval stereo``) and their table."""

from __future__ import annotations

from pathlib import Path

from ..errors import VoxwalkError
from ..formats import eth3d
from ..formats import kitti
from ..formats import middlebury as mb
from ..formats.dataset import Dataset, frame_name, is_dataset
from ..formats.pfm import read_pfm
from .datasets import rig_geometry
from .metrics import depth_to_disparity, disparity_metrics, eth3d_metrics, kitti_metrics
from .outputs import aggregate


TABLE_COLUMNS = (("density_pct", "density%"), ("bad_2_pct", "bad-2.0%"), ("avgerr_px", "avgerr px"),
                 ("kitti_d1_all_pct", "D1-all%"), ("kitti_d1_noc_pct", "D1-noc%"), ("kitti_d1_all_est_pct", "D1-all est%"),
                 ("eth3d_bad_1.0_all_pct", "E bad-1.0%"), ("eth3d_bad_2.0_all_pct", "E bad-2.0%"),
                 ("eth3d_bad_1.0_noc_pct", "E noc bad-1.0%"), ("eth3d_coverage_all_pct", "E coverage%"))


def metrics_table(summary: dict) -> str:
    """Per-scene table of the Middlebury metrics and each benchmark's own (frames with metrics only)."""
    rows = [r for r in summary.get("frames", []) if "metrics" in r]
    if not rows:
        return ""
    cols = [(k, h) for k, h in TABLE_COLUMNS if any(k in r["metrics"] for r in rows)]
    width = max(12, max(len(str(r["name"])) for r in rows) + 2)
    lines = ["scene".ljust(width) + "".join(h.rjust(max(len(h) + 2, 10)) for _, h in cols)]

    def fmt(v, h):
        return ("-" if v is None else f"{v:.2f}").rjust(max(len(h) + 2, 10))

    for r in rows:
        lines.append(str(r["name"]).ljust(width) + "".join(fmt(r["metrics"].get(k), h) for k, h in cols))
    if len(rows) > 1:
        mean = summary.get("aggregate", {}).get("metrics_mean", {})
        lines.append("mean".ljust(width) + "".join(fmt(mean.get(k), h) for k, h in cols))
        pooled = summary.get("aggregate", {}).get("kitti_pooled")
        if pooled:
            lines.append("pooled".ljust(width) + "".join(fmt(pooled.get(k), h) for k, h in cols))
    return "\n".join(lines)


def evaluate(pred: str | Path, gt: str | Path) -> dict:
    """Metrics of a stereo output folder (or a disparity PFM) against a dataset, scene(s) or PFM."""
    pred, gt = Path(pred), Path(gt)
    if pred.is_file():
        if not gt.is_file():
            raise VoxwalkError(f"{gt}: expected a ground-truth disparity PFM to go with {pred}")
        return {"frames": [{"name": pred.stem, **disparity_metrics(read_pfm(pred), read_pfm(gt), str(pred))}]}
    if not pred.is_dir():
        raise VoxwalkError(f"{pred}: no such stereo output")
    frames = []
    if is_dataset(gt):
        ds = Dataset(gt)
        meta_p = pred / "stereo.json"
        rig = rig_geometry(ds)
        for i in range(len(ds)):
            name = frame_name(ds.frames[i]["index"])
            p = pred / "disparity" / f"{name}.pfm"
            if not p.is_file():
                raise VoxwalkError(f"{p}: missing (expected one disparity per dataset frame; see {meta_p})")
            g = depth_to_disparity(ds.depth(i), rig["focal_px"], rig["baseline_m"])
            frames.append({"name": name, **disparity_metrics(read_pfm(p), g, str(p))})
    elif kitti.is_kitti(gt):
        for fr in kitti.read_layout(gt).frames:
            if fr.gt_all is None:
                continue
            p = pred / "disparity" / f"{fr.name}.pfm"
            if not p.is_file():
                raise VoxwalkError(f"{p}: missing (expected one disparity per KITTI frame with ground truth)")
            d, g = read_pfm(p), kitti.read_disparity_png(fr.gt_all)
            g_noc = kitti.read_disparity_png(fr.gt_noc) if fr.gt_noc is not None else None
            frames.append({"name": fr.name, **disparity_metrics(d, g, str(p)), **kitti_metrics(d, g, g_noc, str(p))})
        if not frames:
            raise VoxwalkError(f"{gt}: no KITTI frame has ground truth (disp_occ_0/ or disp_occ/)")
    else:
        scenes = [gt] if mb.is_scene(gt) else sorted(p for p in gt.iterdir() if mb.is_scene(p)) if gt.is_dir() else []
        if not scenes:
            raise VoxwalkError(f"{gt}: expected a voxwalk dataset, a Middlebury or ETH3D scene, a folder of scenes "
                               f"or a KITTI folder")
        for s in scenes:
            g = mb.read_gt(s)
            if g is None:
                raise VoxwalkError(f"{s}: no disp0GT.pfm")
            p = pred / "disp0.pfm" if (pred / "disp0.pfm").is_file() and len(scenes) == 1 else pred / s.name / "disp0.pfm"
            if not p.is_file():
                raise VoxwalkError(f"{p}: missing")
            d = read_pfm(p)
            frames.append({"name": s.name, **disparity_metrics(d, g, str(p)),
                           **(eth3d_metrics(d, g, eth3d.read_nocc_mask(s, g.shape), str(p)) if eth3d.is_scene(s) else {})})
    return {"frames": frames, "aggregate": aggregate([{**f, "metrics": f} for f in frames])["metrics_mean"]}
