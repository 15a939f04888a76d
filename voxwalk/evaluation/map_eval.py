"""``voxwalk eval map MAP.npz --scene SCENE``: a map against the scene's voxelised ground truth.

Figures (occupied = the map's OBSERVED voxels with p >= p_thd, or single-view OCCUPIED):

* ``precision``, ``recall``, ``iou``: strict voxel-wise scores against the truly occupied voxels
  (:mod:`voxwalk.evaluation.groundtruth`). A camera only ever sees surfaces, and the III-C rule
  marks voxels within one resolution of the measured surface, so strict recall is bounded by the
  share of solid voxels that lie on a visible surface.
* ``recall_surface``, ``iou_surface``: the same against the solids' surface voxels only (what a
  camera can see).
* ``precision_tol``: share of occupied voxels within ``tolerance_vox`` voxels of a solid;
  ``recall_tol``: share of the solids' *surface* voxels (solid voxels with a free 6-neighbour)
  with an occupied voxel within ``tolerance_vox``.
* ``free_share``: how the map labels the truly free voxels (not solid): Vacant, Occupied (false
  alarms), Hidden, Unknown, OutOfView; shares sum to 1.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..mapping.export import class_masks
from ..mapping.grid import GridMap
from ..scene import SceneConfig, load_scene
from .groundtruth import scene_occupancy


def _dilate(mask: np.ndarray, r: int) -> np.ndarray:
    if r <= 0:
        return mask
    from scipy.ndimage import binary_dilation

    return binary_dilation(mask, structure=np.ones((3, 3, 3), bool), iterations=r)


def _ratio(a: int, b: int) -> float | None:
    return None if b == 0 else a / b


def surface_voxels(solid: np.ndarray) -> np.ndarray:
    """Solid voxels with at least one free 6-neighbour inside the grid."""
    from scipy.ndimage import binary_erosion

    inner = binary_erosion(solid, structure=np.array(
        [[[0, 0, 0], [0, 1, 0], [0, 0, 0]], [[0, 1, 0], [1, 1, 1], [0, 1, 0]], [[0, 0, 0], [0, 1, 0], [0, 0, 0]]], bool),
        border_value=1)
    return solid & ~inner


def evaluate_map(gm: GridMap, scene: SceneConfig, p_thd: float | None = None, tolerance_vox: int = 1,
                 truth: dict[str, np.ndarray] | None = None) -> dict:
    """Scores of ``gm`` against ``scene`` (``truth``: precomputed :func:`scene_occupancy` parts)."""
    thd = gm.p_thd if p_thd is None else float(p_thd)
    parts = truth if truth is not None else scene_occupancy(gm.spec, scene)
    gt = parts["all"]
    masks = class_masks(gm, thd)
    occ = masks["OCCUPIED"]
    n_occ, n_gt = int(occ.sum()), int(gt.sum())
    tp = int((occ & gt).sum())
    union = int((occ | gt).sum())
    surf = surface_voxels(gt)
    occ_near = int((occ & _dilate(gt, tolerance_vox)).sum())
    surf_hit = int((surf & _dilate(occ, tolerance_vox)).sum())
    tp_s = int((occ & surf).sum())
    free = ~gt
    n_free = int(free.sum())
    free_share = {k: _ratio(int((m & free).sum()), n_free) for k, m in masks.items()}
    per_part = {}
    for name in ("boxes", "floor", "robots"):
        pm = parts[name]
        if pm.any():
            ps = surface_voxels(pm)
            per_part[name] = {"solid_voxels": int(pm.sum()), "surface_voxels": int(ps.sum()),
                              "recall_tol": _ratio(int((ps & _dilate(occ, tolerance_vox)).sum()), int(ps.sum()))}
    return {
        "p_thd": thd, "tolerance_vox": tolerance_vox, "scene": scene.name,
        "grid_shape": list(gm.spec.shape), "resolution_m": gm.spec.resolution_m,
        "occupied_voxels": n_occ, "truth_voxels": n_gt, "truth_surface_voxels": int(surf.sum()),
        "precision": _ratio(tp, n_occ), "recall": _ratio(tp, n_gt), "iou": _ratio(tp, union),
        "recall_surface": _ratio(tp_s, int(surf.sum())), "iou_surface": _ratio(tp_s, int((occ | surf).sum())),
        "precision_tol": _ratio(occ_near, n_occ), "recall_tol": _ratio(surf_hit, int(surf.sum())),
        "free_voxels": n_free, "free_share": free_share, "parts": per_part,
    }


def evaluate_map_file(map_path: str | Path, scene: str | Path | SceneConfig, p_thd: float | None = None,
                      tolerance_vox: int = 1) -> dict:
    gm = GridMap.load(map_path)
    sc = scene if isinstance(scene, SceneConfig) else load_scene(scene)
    res = evaluate_map(gm, sc, p_thd, tolerance_vox)
    res["map"] = str(map_path)
    return res


def _fmt(v) -> str:
    return "n/a" if v is None else f"{v:.3f}"


def format_report(res: dict) -> str:
    fs = res["free_share"]
    lines = [
        f"map {res.get('map', '')} vs scene {res['scene']} at p_thd {res['p_thd']:.2f} "
        f"(grid {'x'.join(map(str, res['grid_shape']))}, {res['resolution_m']} m)",
        f"  occupied {res['occupied_voxels']:,}  truly solid {res['truth_voxels']:,} "
        f"(surface {res['truth_surface_voxels']:,})",
        f"  strict:  precision {_fmt(res['precision'])}  recall {_fmt(res['recall'])}  IoU {_fmt(res['iou'])}"
        f"  (vs surface voxels: recall {_fmt(res['recall_surface'])}  IoU {_fmt(res['iou_surface'])})",
        f"  within {res['tolerance_vox']} voxel: precision {_fmt(res['precision_tol'])}  "
        f"surface recall {_fmt(res['recall_tol'])}",
        "  truly free voxels labelled: " + "  ".join(f"{k.lower()} {_fmt(v)}" for k, v in fs.items()),
    ]
    for name, p in res["parts"].items():
        lines.append(f"  {name}: {p['solid_voxels']:,} solid voxels, surface recall {_fmt(p['recall_tol'])}")
    return "\n".join(lines)
