"""Ground-truth grid maps of a scene's boxes (for tests, benchmarks and planning without stereo).

Every voxel whose cube meets a solid box of the scene (or lies below ``floor_top_m``) is OBSERVED
as occupied (``CNT_o = observations``), every other voxel OBSERVED as vacant
(``CNT_v = observations``): a map as an ideal sensor that saw everything would accumulate.
"""

from __future__ import annotations

import numpy as np

from ..mapping.grid import GridMap, GridSpec, Label
from ..scene import OrientedBox, SceneConfig, scene_boxes


def occupancy_of_boxes(spec: GridSpec, boxes: list[OrientedBox]) -> np.ndarray:
    """Boolean (nx, ny, nz): voxels whose cube meets a box (exact for axis-aligned boxes, by the
    centre test grown by half a voxel for rotated ones)."""
    occ = np.zeros(spec.shape, bool)
    r = spec.resolution_m
    o = np.asarray(spec.origin_m)
    for b in boxes:
        c, s = np.asarray(b.center_m), np.asarray(b.size_m) / 2
        if np.allclose(b.R, np.eye(3)):
            lo = np.ceil((c - s - o) / r - 0.5 - 1e-9).astype(int)
            hi = np.floor((c + s - o) / r + 0.5 + 1e-9).astype(int)
            lo = np.maximum(lo, 0)
            hi = np.minimum(hi, np.asarray(spec.shape) - 1)
            if np.all(hi >= lo):
                occ[lo[0]:hi[0] + 1, lo[1]:hi[1] + 1, lo[2]:hi[2] + 1] = True
        else:
            corners = b.corners()
            lo = np.maximum(np.floor((corners.min(0) - o) / r).astype(int) - 1, 0)
            hi = np.minimum(np.ceil((corners.max(0) - o) / r).astype(int) + 1, np.asarray(spec.shape) - 1)
            if np.any(hi < lo):
                continue
            axes = [o[a] + r * np.arange(lo[a], hi[a] + 1) for a in range(3)]
            pts = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
            m = b.contains(pts, margin_m=r / 2).reshape(tuple(hi - lo + 1))
            occ[lo[0]:hi[0] + 1, lo[1]:hi[1] + 1, lo[2]:hi[2] + 1] |= m
    return occ


def scene_map(scene: SceneConfig, spec: GridSpec, observations: int = 5, floor_top_m: float = 0.0,
              p_thd: float = 0.8) -> GridMap:
    """An accumulated map of ``scene`` on ``spec`` as seen by an ideal sensor."""
    occ = occupancy_of_boxes(spec, scene_boxes(scene))
    z = spec.axis_centers(2)
    occ[:, :, z - spec.resolution_m / 2 <= floor_top_m] = True
    labels = np.full(spec.shape, Label.OBSERVED, np.uint8)
    n = np.uint16(observations)
    cnt_o = np.where(occ, n, 0).astype(np.uint16)
    cnt_v = np.where(occ, 0, n).astype(np.uint16)
    return GridMap(spec, labels, cnt_o, cnt_v, p_thd)


def main(argv: list[str] | None = None) -> None:
    """``python -m voxwalk.planning.synthetic SCENE OUT.npz``: an ideal-sensor map of a scene."""
    import argparse

    from ..scene import load_scene

    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("scene")
    ap.add_argument("out")
    ap.add_argument("--resolution", type=float, default=0.02, help="voxel edge [m]")
    ap.add_argument("--bounds-min", type=float, nargs=3, default=(0.0, -1.0, 0.0), help="first voxel centre [m]")
    ap.add_argument("--bounds-max", type=float, nargs=3, default=(11.0, 1.0, 2.1), help="last voxel centre [m]")
    ap.add_argument("--p-thd", type=float, default=0.8)
    a = ap.parse_args(argv)
    spec = GridSpec.from_bounds(a.bounds_min, a.bounds_max, a.resolution)
    scene_map(load_scene(a.scene), spec, p_thd=a.p_thd).save(a.out)
    print(f"wrote {a.out}: {spec.shape} voxels at {a.resolution} m")


if __name__ == "__main__":
    main()
