"""PNG renders of a map through Open3D's offscreen renderer, in the paper's colours.

Occupied (p >= p_thd) red, OutOfView green, Hidden blue; Vacant and Unknown are not drawn
(Fig. 6). Voxels are drawn as cubes: only the faces on the boundary of the drawn set are built,
so a 2.5 M-voxel grid becomes a mesh of a few hundred thousand quads.

The renderer can hang or crash on some machines, so :func:`render_map_subprocess` runs it in a
child process (``python -m voxwalk.mapping.render MAP.npz OUT``) with a timeout; map generation
never depends on it.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from .export import CLASS_COLORS, class_masks
from .grid import GridMap

PAPER_CLASSES = ("OCCUPIED", "HIDDEN", "OUT_OF_VIEW")

# unit-cube face quads: (axis, side) -> 4 corner offsets (counter-clockwise seen from outside)
_FACES = {
    (0, 1): [(1, 0, 0), (1, 1, 0), (1, 1, 1), (1, 0, 1)],
    (0, 0): [(0, 0, 0), (0, 0, 1), (0, 1, 1), (0, 1, 0)],
    (1, 1): [(0, 1, 0), (0, 1, 1), (1, 1, 1), (1, 1, 0)],
    (1, 0): [(0, 0, 0), (1, 0, 0), (1, 0, 1), (0, 0, 1)],
    (2, 1): [(0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)],
    (2, 0): [(0, 0, 0), (0, 1, 0), (1, 1, 0), (1, 0, 0)],
}


def boundary_quads(drawn: np.ndarray, cls: np.ndarray):
    """Faces of ``drawn`` voxels whose neighbour is not drawn: (corners (F, 4, 3) in voxel units
    relative to voxel (0,0,0)'s lower corner, normals (F, 3), class ids (F,))."""
    quads, normals, ids = [], [], []
    pad = np.pad(drawn, 1, constant_values=False)
    for (axis, side), corners in _FACES.items():
        sl = [slice(1, -1)] * 3
        sl[axis] = slice(2, None) if side else slice(0, -2)
        exposed = drawn & ~pad[tuple(sl)]
        idx = np.argwhere(exposed)
        if len(idx) == 0:
            continue
        c = np.asarray(corners, np.float32)
        quads.append(idx[:, None, :].astype(np.float32) + c[None])
        n = np.zeros(3, np.float32)
        n[axis] = 1.0 if side else -1.0
        normals.append(np.tile(n, (len(idx), 1)))
        ids.append(cls[exposed])
    if not quads:
        return np.zeros((0, 4, 3), np.float32), np.zeros((0, 3), np.float32), np.zeros(0, np.int64)
    return np.concatenate(quads), np.concatenate(normals), np.concatenate(ids)


def voxel_mesh(gm: GridMap, classes=PAPER_CLASSES, p_thd: float | None = None):
    """An Open3D TriangleMesh of the drawn classes' boundary faces, in metres."""
    import open3d as o3d

    masks = class_masks(gm, p_thd)
    drawn = np.zeros(gm.spec.shape, bool)
    cls = np.full(gm.spec.shape, -1, np.int64)
    for ci, name in enumerate(classes):
        drawn |= masks[name]
        cls[masks[name]] = ci
    quads, normals, ids = boundary_quads(drawn, cls)
    res = gm.spec.resolution_m
    verts = (quads.reshape(-1, 3) - 0.5) * res + np.asarray(gm.spec.origin_m, np.float32)
    f = np.arange(len(quads)) * 4
    tris = np.concatenate([np.stack([f, f + 1, f + 2], 1), np.stack([f, f + 2, f + 3], 1)])
    colors = np.asarray([CLASS_COLORS[c] for c in classes], np.float64) / 255.0
    vcol = np.repeat(colors[ids] if len(ids) else np.zeros((0, 3)), 4, axis=0)
    mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(verts.astype(np.float64)),
                                     o3d.utility.Vector3iVector(tris.astype(np.int32)))
    mesh.vertex_colors = o3d.utility.Vector3dVector(vcol)
    mesh.vertex_normals = o3d.utility.Vector3dVector(np.repeat(normals, 4, axis=0).astype(np.float64))
    return mesh, len(quads)


def _bounds_lines(gm: GridMap):
    import open3d as o3d

    lo = np.asarray(gm.spec.origin_m) - gm.spec.resolution_m / 2
    hi = gm.spec.bounds_max_m + gm.spec.resolution_m / 2
    box = o3d.geometry.AxisAlignedBoundingBox(lo, hi)
    ls = o3d.geometry.LineSet.create_from_axis_aligned_bounding_box(box)
    ls.paint_uniform_color([0.2, 0.2, 0.2])
    return ls


VIEWS = {
    # name: direction from the grid centre to the eye (world frame), distance factor of the diagonal
    "iso": ((-1.0, 0.9, 0.8), 1.25),
    "side": ((0.0, 1.0, 0.25), 1.3),
}


def render_map(map_path: str | Path, out_dir: str | Path, p_thd: float | None = None, size_px=(960, 720),
               prefix: str = "render") -> dict:
    """Render ``map.npz`` to ``OUT/<prefix>_paper_<view>.png`` and ``<prefix>_occupied_<view>.png``."""
    import open3d as o3d
    from open3d.visualization import rendering

    from ..formats.atomic import atomic_path

    t0 = time.perf_counter()
    gm = GridMap.load(map_path)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    r = rendering.OffscreenRenderer(*size_px)
    r.scene.set_background([1.0, 1.0, 1.0, 1.0])
    r.scene.scene.set_sun_light([0.4, -0.5, -0.8], [1.0, 1.0, 1.0], 90000)
    r.scene.scene.enable_sun_light(True)
    mat = rendering.MaterialRecord()
    mat.shader = "defaultLit"
    line_mat = rendering.MaterialRecord()
    line_mat.shader = "unlitLine"
    line_mat.line_width = 1.5
    lo = np.asarray(gm.spec.origin_m)
    hi = gm.spec.bounds_max_m
    center = (lo + hi) / 2
    diag = float(np.linalg.norm(hi - lo))
    files, faces = [], {}
    occ_idx = np.argwhere(gm.occupied(p_thd))
    for what, classes in (("paper", PAPER_CLASSES), ("occupied", ("OCCUPIED",))):
        r.scene.clear_geometry()
        mesh, nq = voxel_mesh(gm, classes, p_thd)
        if what == "occupied" and len(occ_idx):  # frame the occupied voxels, not the whole grid
            olo = lo + gm.spec.resolution_m * occ_idx.min(0)
            ohi = lo + gm.spec.resolution_m * occ_idx.max(0)
            center, diag = (olo + ohi) / 2, max(float(np.linalg.norm(ohi - olo)), 10 * gm.spec.resolution_m)
        faces[what] = nq
        if nq:
            r.scene.add_geometry("voxels", mesh, mat)
        r.scene.add_geometry("bounds", _bounds_lines(gm), line_mat)
        for view, (direction, k) in VIEWS.items():
            d = np.asarray(direction, float)
            eye = center + d / np.linalg.norm(d) * k * diag
            r.setup_camera(40.0, center.tolist(), eye.tolist(), [0.0, 0.0, 1.0])
            img = r.render_to_image()
            path = out_dir / f"{prefix}_{what}_{view}.png"
            with atomic_path(path) as tmp:
                o3d.io.write_image(str(tmp), img)
            files.append(str(path))
    return {"ok": True, "files": files, "faces": faces, "seconds": time.perf_counter() - t0}


def render_map_subprocess(map_path: str | Path, out_dir: str | Path, timeout_s: float = 300.0,
                          p_thd: float | None = None, prefix: str = "render") -> dict:
    """:func:`render_map` in a child process; returns its result or ``{"ok": False, "error": ...}``."""
    cmd = [sys.executable, "-m", "voxwalk.mapping.render", str(map_path), str(out_dir), "--prefix", prefix]
    if p_thd is not None:
        cmd += ["--p-thd", str(p_thd)]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return {"ok": False, "error": f"the Open3D renderer did not finish within {timeout_s:g} s"}
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode != 0 or not lines:
        tail = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        return {"ok": False, "error": f"renderer exited with status {proc.returncode}: {tail}"}
    return json.loads(lines[-1])


def _main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(description="Render a voxwalk map.npz with Open3D (offscreen)")
    ap.add_argument("map")
    ap.add_argument("out")
    ap.add_argument("--p-thd", type=float, default=None)
    ap.add_argument("--prefix", default="render")
    a = ap.parse_args(argv)
    res = render_map(a.map, a.out, a.p_thd, prefix=a.prefix)
    print(json.dumps(res))
    return 0


if __name__ == "__main__":
    sys.exit(_main())
