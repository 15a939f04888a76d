"""``map.ply`` (voxel centres in metres, coloured by label) and per-label statistics.

PLY layout (binary little-endian, one vertex per voxel)::

    element vertex N
    property float x  / y / z      voxel centre in the world frame [m]
    property uchar red / green / blue
    property uchar label           the voxel's class: 4 = OCCUPIED (p >= p_thd), 2 = HIDDEN, ...
    property float p               eq. (5) occupancy probability in [0, 1] (nan if never observed)

Unlike Open3D's own voxel-grid PLY (grid indices), the positions are metric, so the file lines up
with other world-frame data in Open3D, MeshLab or CloudCompare.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import VoxwalkError
from ..formats.atomic import atomic_path
from .grid import GridMap, Label

# The paper's colours: occupied red, out of view green, hidden blue; Fig. 7 shows Unknown yellow.
CLASS_COLORS = {
    "OCCUPIED": (220, 30, 30),
    "HIDDEN": (40, 70, 220),
    "OUT_OF_VIEW": (40, 190, 60),
    "UNKNOWN": (235, 205, 40),
    "VACANT": (170, 170, 170),
}
CLASS_LABEL = {"OCCUPIED": Label.OCCUPIED, "HIDDEN": Label.HIDDEN, "OUT_OF_VIEW": Label.OUT_OF_VIEW,
               "UNKNOWN": Label.UNKNOWN, "VACANT": Label.VACANT}


def class_masks(gm: GridMap, p_thd: float | None = None) -> dict[str, np.ndarray]:
    """Boolean masks of the display classes (a partition of the grid)."""
    occ = gm.occupied(p_thd)
    return {
        "OCCUPIED": occ,
        "VACANT": gm.free(p_thd),
        "HIDDEN": gm.labels == Label.HIDDEN,
        "UNKNOWN": gm.labels == Label.UNKNOWN,
        "OUT_OF_VIEW": gm.labels == Label.OUT_OF_VIEW,
    }


def class_counts(gm: GridMap, p_thd: float | None = None) -> dict[str, int]:
    return {k: int(np.count_nonzero(m)) for k, m in class_masks(gm, p_thd).items()}


def map_points(gm: GridMap, classes=("OCCUPIED",), p_thd: float | None = None):
    """(points (N, 3) float32 [m], colours (N, 3) uint8, label codes (N,) uint8, p (N,) float32)."""
    masks = class_masks(gm, p_thd)
    prob = gm.probability()
    pts, cols, labs, ps = [], [], [], []
    for name in classes:
        if name not in masks:
            raise VoxwalkError(f"ply_labels: unknown class {name!r}; expected one of {', '.join(masks)}")
        idx = np.argwhere(masks[name])
        pts.append((np.asarray(gm.spec.origin_m) + gm.spec.resolution_m * idx).astype(np.float32))
        cols.append(np.tile(np.asarray(CLASS_COLORS[name], np.uint8), (len(idx), 1)))
        labs.append(np.full(len(idx), int(CLASS_LABEL[name]), np.uint8))
        ps.append(prob[masks[name]].astype(np.float32))
    if not pts:
        return (np.zeros((0, 3), np.float32), np.zeros((0, 3), np.uint8), np.zeros(0, np.uint8),
                np.zeros(0, np.float32))
    return np.concatenate(pts), np.concatenate(cols), np.concatenate(labs), np.concatenate(ps)


_PLY_DTYPE = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("red", "u1"), ("green", "u1"),
                       ("blue", "u1"), ("label", "u1"), ("p", "<f4")])


def write_ply(path: str | Path, points: np.ndarray, colors: np.ndarray, labels: np.ndarray,
              p: np.ndarray, comment: str = "voxwalk map") -> Path:
    """Binary PLY point cloud of voxel centres (atomic)."""
    points = np.asarray(points, np.float32)
    n = len(points)
    if points.shape != (n, 3) or np.asarray(colors).shape != (n, 3) or len(labels) != n or len(p) != n:
        raise VoxwalkError(f"write_ply: expected (N, 3) points and colours and N labels/p, got {points.shape}")
    rec = np.empty(n, _PLY_DTYPE)
    rec["x"], rec["y"], rec["z"] = points[:, 0], points[:, 1], points[:, 2]
    rec["red"], rec["green"], rec["blue"] = colors[:, 0], colors[:, 1], colors[:, 2]
    rec["label"] = labels
    rec["p"] = p
    header = ("ply\nformat binary_little_endian 1.0\n" + "".join(f"comment {c}\n" for c in comment.splitlines())
              + f"element vertex {n}\n"
              "property float x\nproperty float y\nproperty float z\n"
              "property uchar red\nproperty uchar green\nproperty uchar blue\n"
              "property uchar label\nproperty float p\nend_header\n")
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            f.write(header.encode("ascii"))
            f.write(rec.tobytes())
    return Path(path)


def read_ply(path: str | Path) -> np.ndarray:
    """Read back a PLY written by :func:`write_ply` (structured array)."""
    data = Path(path).read_bytes()
    end = data.find(b"end_header\n")
    if not data.startswith(b"ply\n") or end < 0:
        raise VoxwalkError(f"{path}: not a PLY file")
    header = data[:end].decode("ascii").splitlines()
    n = next(int(line.split()[2]) for line in header if line.startswith("element vertex"))
    return np.frombuffer(data[end + len(b"end_header\n"):], _PLY_DTYPE, count=n)


def write_map_ply(gm: GridMap, path: str | Path, classes=("OCCUPIED",)) -> int:
    pts, cols, labs, ps = map_points(gm, classes)
    write_ply(path, pts, cols, labs, ps,
              comment=f"voxwalk map: voxel centres [m], world frame (x forward, y left, z up)\n"
                      f"resolution_m {gm.spec.resolution_m} p_thd {gm.p_thd} classes {' '.join(classes)}")
    return len(pts)
