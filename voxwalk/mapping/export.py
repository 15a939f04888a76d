"""The map's PLY files and per-label statistics.

``map.ply``: Open3D's voxel-grid PLY (what ``o3d.io.write_voxel_grid`` writes and
``o3d.io.read_voxel_grid`` reads), binary little-endian::

    element origin 1      property double x / y / z   world position of the CORNER of voxel (0, 0, 0) [m]
                                                      (= map.npz origin_m - resolution_m / 2)
    element rotation 1    property double r00 ... r22 identity (the grid is axis-aligned in the world frame)
    element voxel_size 1  property double val         voxel edge [m] (= resolution_m)
    element vertex N      property double x / y / z   grid index (i, j, k) of the voxel
                          property uchar red / green / blue   label colour
                          property uchar label        4 = OCCUPIED (p >= p_thd), 2 = HIDDEN, ...
                          property float p            eq. (5) probability in [0, 1] (nan if never observed)

Voxel (i, j, k) spans ``origin + voxel_size * [i, i + 1)`` (Open3D's convention), so its centre is
``origin_m + resolution_m * (i, j, k)`` as in map.npz.

``map_points.ply``: the same voxels as a point cloud of voxel centres in metres (world frame):
``float x y z``, ``uchar red green blue label``, ``float p``; for MeshLab, CloudCompare or
``o3d.io.read_point_cloud``.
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


def map_voxels(gm: GridMap, classes=("OCCUPIED",), p_thd: float | None = None):
    """(grid indices (N, 3) int64, colours (N, 3) uint8, label codes (N,) uint8, p (N,) float32)."""
    masks = class_masks(gm, p_thd)
    prob = gm.probability()
    idxs, cols, labs, ps = [], [], [], []
    for name in classes:
        if name not in masks:
            raise VoxwalkError(f"ply_labels: unknown class {name!r}; expected one of {', '.join(masks)}")
        idx = np.argwhere(masks[name])
        idxs.append(idx.astype(np.int64))
        cols.append(np.tile(np.asarray(CLASS_COLORS[name], np.uint8), (len(idx), 1)))
        labs.append(np.full(len(idx), int(CLASS_LABEL[name]), np.uint8))
        ps.append(prob[masks[name]].astype(np.float32))
    if not idxs:
        return (np.zeros((0, 3), np.int64), np.zeros((0, 3), np.uint8), np.zeros(0, np.uint8),
                np.zeros(0, np.float32))
    return np.concatenate(idxs), np.concatenate(cols), np.concatenate(labs), np.concatenate(ps)


def map_points(gm: GridMap, classes=("OCCUPIED",), p_thd: float | None = None):
    """(points (N, 3) float32 [m], colours (N, 3) uint8, label codes (N,) uint8, p (N,) float32)."""
    idx, cols, labs, ps = map_voxels(gm, classes, p_thd)
    pts = (np.asarray(gm.spec.origin_m) + gm.spec.resolution_m * idx).astype(np.float32)
    return pts, cols, labs, ps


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


_PLY_TYPES = {"char": "i1", "uchar": "u1", "short": "<i2", "ushort": "<u2", "int": "<i4", "uint": "<u4",
              "float": "<f4", "double": "<f8", "int8": "i1", "uint8": "u1", "int16": "<i2", "uint16": "<u2",
              "int32": "<i4", "uint32": "<u4", "float32": "<f4", "float64": "<f8"}


def read_ply_elements(path: str | Path) -> dict[str, np.ndarray]:
    """All elements of a binary little-endian PLY without list properties (structured arrays)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise VoxwalkError(f"{path}: cannot read ({e.strerror})") from None
    end = data.find(b"end_header\n")
    if not data.startswith(b"ply\n") or end < 0:
        raise VoxwalkError(f"{path}: not a PLY file")
    elements: list[tuple[str, int, list]] = []
    for line in data[:end].decode("ascii", "replace").splitlines()[1:]:
        w = line.split()
        if not w or w[0] == "comment":
            continue
        if w[0] == "format" and w[1] != "binary_little_endian":
            raise VoxwalkError(f"{path}: expected a binary_little_endian PLY, got {w[1]}")
        if w[0] == "element":
            elements.append((w[1], int(w[2]), []))
        elif w[0] == "property":
            if w[1] == "list" or w[1] not in _PLY_TYPES or not elements:
                raise VoxwalkError(f"{path}: unsupported PLY property line {line!r}")
            elements[-1][2].append((w[2], _PLY_TYPES[w[1]]))
    out, pos = {}, end + len(b"end_header\n")
    for name, n, props in elements:
        dt = np.dtype(props)
        if pos + n * dt.itemsize > len(data):
            raise VoxwalkError(f"{path}: element {name}: expected {n} records, the file is truncated")
        out[name] = np.frombuffer(data, dt, count=n, offset=pos)
        pos += n * dt.itemsize
    return out


def read_ply(path: str | Path) -> np.ndarray:
    """The vertex records of a PLY written by :func:`write_ply` or :func:`write_voxel_ply`."""
    el = read_ply_elements(path)
    if "vertex" not in el:
        raise VoxwalkError(f"{path}: expected a vertex element")
    return el["vertex"]


_VOXEL_DTYPE = np.dtype([("x", "<f8"), ("y", "<f8"), ("z", "<f8"), ("red", "u1"), ("green", "u1"),
                         ("blue", "u1"), ("label", "u1"), ("p", "<f4")])


def write_voxel_ply(path: str | Path, origin_corner_m, voxel_size_m: float, index: np.ndarray, colors: np.ndarray,
                    labels: np.ndarray, p: np.ndarray, comment: str = "voxwalk map") -> Path:
    """Open3D's voxel-grid PLY (see the module docstring), written atomically."""
    index = np.asarray(index)
    n = len(index)
    if index.shape != (n, 3) or np.asarray(colors).shape != (n, 3) or len(labels) != n or len(p) != n:
        raise VoxwalkError(f"write_voxel_ply: expected (N, 3) indices and colours and N labels/p, got {index.shape}")
    rec = np.empty(n, _VOXEL_DTYPE)
    rec["x"], rec["y"], rec["z"] = index[:, 0], index[:, 1], index[:, 2]
    rec["red"], rec["green"], rec["blue"] = colors[:, 0], colors[:, 1], colors[:, 2]
    rec["label"], rec["p"] = labels, p
    header = ("ply\nformat binary_little_endian 1.0\n" + "".join(f"comment {c}\n" for c in comment.splitlines())
              + "element origin 1\nproperty double x\nproperty double y\nproperty double z\n"
              "element rotation 1\n" + "".join(f"property double r{i}{j}\n" for i in range(3) for j in range(3))
              + "element voxel_size 1\nproperty double val\n"
              f"element vertex {n}\n"
              "property double x\nproperty double y\nproperty double z\n"
              "property uchar red\nproperty uchar green\nproperty uchar blue\n"
              "property uchar label\nproperty float p\nend_header\n")
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            f.write(header.encode("ascii"))
            f.write(np.asarray(origin_corner_m, "<f8").reshape(3).tobytes())
            f.write(np.eye(3, dtype="<f8").tobytes())
            f.write(np.float64(voxel_size_m).astype("<f8").tobytes())
            f.write(rec.tobytes())
    return Path(path)


def read_voxel_ply(path: str | Path) -> tuple[np.ndarray, float, np.ndarray]:
    """(origin corner (3,) [m], voxel size [m], vertex records) of a voxel-grid PLY."""
    el = read_ply_elements(path)
    for k in ("origin", "voxel_size", "vertex"):
        if k not in el:
            raise VoxwalkError(f"{path}: expected an Open3D voxel-grid PLY with an {k!r} element")
    o = el["origin"][0]
    return np.array([o["x"], o["y"], o["z"]], np.float64), float(el["voxel_size"][0]["val"]), el["vertex"]


def _comment(gm: GridMap, classes, what: str) -> str:
    return (f"voxwalk map: {what}, world frame (x forward, y left, z up)\n"
            f"resolution_m {gm.spec.resolution_m} p_thd {gm.p_thd} classes {' '.join(classes)}")


def write_map_points_ply(gm: GridMap, path: str | Path, classes=("OCCUPIED",)) -> int:
    """``map_points.ply``: voxel centres [m]; returns the number of points."""
    pts, cols, labs, ps = map_points(gm, classes)
    write_ply(path, pts, cols, labs, ps, comment=_comment(gm, classes, "voxel centres [m]"))
    return len(pts)


def write_map_voxel_ply(gm: GridMap, path: str | Path, classes=("OCCUPIED",)) -> int:
    """``map.ply``: Open3D voxel grid of the chosen classes; returns the number of voxels."""
    idx, cols, labs, ps = map_voxels(gm, classes)
    corner = np.asarray(gm.spec.origin_m, np.float64) - gm.spec.resolution_m / 2
    write_voxel_ply(path, corner, gm.spec.resolution_m, idx, cols, labs, ps,
                    comment=_comment(gm, classes, "Open3D voxel grid (origin = corner of voxel 0, vertices = "
                                                  "grid indices)"))
    return len(idx)
