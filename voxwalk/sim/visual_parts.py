"""The visual shapes of PyBullet bodies as triangle meshes, for the ray-casting renderer
(:mod:`voxwalk.sim.raycast`): link meshes read from their files (cached by path; the pre-mirrored
STL copies of :func:`voxwalk.robot.model.pybullet_urdf`), boxes, spheres, cylinders and capsules
built with Open3D, each in its link frame with its colour, face normals and bounding sphere."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import VoxwalkError


@dataclass
class VisualPart:
    """One visual shape of a body: vertices in its link frame, shared triangles, colour."""

    link: int                # PyBullet link index, -1 = base
    vertices: np.ndarray     # (V, 3) float32 in the link frame (visual frame and scale applied)
    triangles: np.ndarray    # (T, 3) int64, local to ``vertices``
    rgb: tuple[float, float, float]
    texel: int = -1          # index of its colour in the texel pool
    center: np.ndarray | None = None  # bounding sphere in the link frame (frustum culling)
    radius: float = 0.0
    normals: np.ndarray | None = None  # (T, 3) unit face normals in the link frame

    def __post_init__(self):
        self.normals = face_normals(self.vertices, self.triangles)
        lo, hi = self.vertices.min(0), self.vertices.max(0)
        self.center = ((lo + hi) / 2).astype(np.float64)
        self.radius = float(np.linalg.norm(self.vertices - self.center, axis=1).max()) + 1e-4


def quat_matrix(q) -> np.ndarray:
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def pose_matrix(pos, quat) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = quat_matrix(quat)
    T[:3, 3] = pos
    return T


_MESH_CACHE: dict[str, tuple[np.ndarray, np.ndarray]] = {}


def read_mesh(path: str) -> tuple[np.ndarray, np.ndarray]:
    """(unique vertices (V, 3) float64, triangles (T, 3)) of a mesh file, cached by path."""
    if path in _MESH_CACHE:
        return _MESH_CACHE[path]
    if path.lower().endswith(".stl"):
        from ..robot.model import read_stl

        tri = read_stl(Path(path)).astype(np.float64).reshape(-1, 3)
        verts, inv = np.unique(tri, axis=0, return_inverse=True)
        out = (verts, inv.reshape(-1, 3).astype(np.int64))
    else:
        import open3d as o3d

        m = o3d.io.read_triangle_mesh(path)
        out = (np.asarray(m.vertices, np.float64), np.asarray(m.triangles, np.int64))
    if len(out[1]) == 0:
        raise VoxwalkError(f"{path}: no triangles in the visual mesh (renderer 'raycast'; try renderer 'tiny')")
    _MESH_CACHE[path] = out
    return out


def primitive_mesh(kind: int, dims) -> tuple[np.ndarray, np.ndarray]:
    import open3d as o3d
    import pybullet as p

    if kind == p.GEOM_BOX:  # getVisualShapeData reports the full extents
        ext = np.asarray(dims[:3], np.float64)
        m = o3d.geometry.TriangleMesh.create_box(*ext).translate(-ext / 2)
    elif kind == p.GEOM_SPHERE:
        m = o3d.geometry.TriangleMesh.create_sphere(float(dims[0]), 16)
    elif kind == p.GEOM_CYLINDER:
        m = o3d.geometry.TriangleMesh.create_cylinder(float(dims[1]), float(dims[0]), 24)
    elif kind == p.GEOM_CAPSULE:
        r, h = float(dims[1]), float(dims[0])
        c = o3d.geometry.TriangleMesh.create_cylinder(r, h, 24)
        for z in (-h / 2, h / 2):
            c += o3d.geometry.TriangleMesh.create_sphere(r, 12).translate((0, 0, z))
        m = c
    else:
        raise VoxwalkError(f"renderer 'raycast': visual geometry type {kind} not supported (try renderer 'tiny')")
    return np.asarray(m.vertices, np.float64), np.asarray(m.triangles, np.int64)


def body_parts(cid: int, body: int) -> list[VisualPart]:
    import pybullet as p

    parts = []
    for vs in p.getVisualShapeData(body, physicsClientId=cid):
        link, kind, dims, fname, lpos, lorn, rgba = vs[1], vs[2], vs[3], vs[4], vs[5], vs[6], vs[7]
        if kind == p.GEOM_MESH:
            if not fname:
                raise VoxwalkError(f"body {body}: a visual mesh built in memory cannot be ray-cast "
                                   f"(renderer 'raycast'; try renderer 'tiny')")
            v, t = read_mesh(fname.decode())
            v = v * np.asarray(dims[:3], np.float64)
        elif kind == p.GEOM_PLANE:
            continue  # PyBullet draws no visual for planes either
        else:
            v, t = primitive_mesh(kind, dims)
        T = pose_matrix(lpos, lorn)  # visual frame in the link frame
        parts.append(VisualPart(link, (v @ T[:3, :3].T + T[:3, 3]).astype(np.float32), t, tuple(rgba[:3])))
    return parts


def face_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """float32 (T, 3) unit normals (counter-clockwise winding), as Embree's geometric normals."""
    v0 = V[F[:, 0]]
    n = np.cross(V[F[:, 1]] - v0, V[F[:, 2]] - v0)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-20)
    return n.astype(np.float32)
