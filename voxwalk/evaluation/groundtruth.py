"""Ground-truth voxelisation of a scene's exact geometry onto a map's grid.

A voxel is *truly occupied* when its cube overlaps a solid:

* boxes (gate parts, boxes, chessboards; :func:`voxwalk.scene.scene_boxes`): the voxel centre lies
  inside the box grown by half a voxel along each of the box's axes (exact for axis-aligned
  boxes, a close approximation for yawed ones);
* the floor (the ground under the floor's extents, top face at z = 0): the voxel's lower face is
  below 0 (so only the top layer is a visible surface);
* static robots: the posed robot's *visual* meshes (the ones the cameras render), placed with
  Pinocchio's forward kinematics in the same posture and placement as ``voxwalk.sim.world``;
  a voxel is occupied when its centre is enclosed by the meshes (24 of 26 rays hit them within
  0.4 m: the meshes are open, overlapping shells, so ray parity does not work) or within half a
  voxel of their surface (Open3D ``RaycastingScene``).

This module may use the simulator's robot model; ``voxwalk.mapping`` itself never does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import VoxwalkError
from ..mapping.grid import GridSpec
from ..scene import SceneConfig, scene_boxes


def _box_overlap(spec: GridSpec, center, size, R, out: np.ndarray) -> None:
    half = np.asarray(size, np.float64) / 2.0 + spec.resolution_m / 2.0 - 1e-9
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    world = corners @ np.asarray(R).T + np.asarray(center)
    lo = np.clip(spec.index_of(world.min(0)[None])[0] - 1, 0, np.asarray(spec.shape) - 1)
    hi = np.clip(spec.index_of(world.max(0)[None])[0] + 1, 0, np.asarray(spec.shape) - 1)
    if np.any(spec.index_of(world.max(0)[None])[0] < 0) or np.any(
            spec.index_of(world.min(0)[None])[0] >= np.asarray(spec.shape)):
        return  # entirely outside the grid
    ax = [spec.axis_centers(a)[lo[a]:hi[a] + 1] for a in range(3)]
    P = np.stack(np.meshgrid(*ax, indexing="ij"), -1).reshape(-1, 3)
    local = (P - np.asarray(center)) @ np.asarray(R)
    inside = np.all(np.abs(local) < half, axis=1).reshape(len(ax[0]), len(ax[1]), len(ax[2]))
    out[lo[0]:hi[0] + 1, lo[1]:hi[1] + 1, lo[2]:hi[2] + 1] |= inside


def boxes_occupancy(spec: GridSpec, boxes) -> np.ndarray:
    """bool (nx, ny, nz): voxels overlapping any of ``boxes`` (``center_m``, ``size_m``, ``R``)."""
    occ = np.zeros(spec.shape, bool)
    for b in boxes:
        _box_overlap(spec, b.center_m, b.size_m, b.R, occ)
    return occ


def floor_occupancy(spec: GridSpec, scene: SceneConfig) -> np.ndarray:
    occ = np.zeros(spec.shape, bool)
    if not scene.floor.enabled:
        return occ
    fl = scene.floor
    x, y, z = (spec.axis_centers(a) for a in range(3))
    res = spec.resolution_m
    inx = np.abs(x - fl.center_m[0]) < fl.size_m[0] / 2 + res / 2
    iny = np.abs(y - fl.center_m[1]) < fl.size_m[1] / 2 + res / 2
    inz = z - res / 2 < 0.0  # the ground below the floor's top face z = 0 is solid
    return inx[:, None, None] & iny[None, :, None] & inz[None, None, :]


@dataclass
class RobotMeshes:
    """World-frame triangle meshes of the static robots (vertices (V, 3) [m], triangles (T, 3)),
    ``parts``: (first triangle, end) of each geometry object (meshes overlap, so inside tests are
    done per part)."""

    vertices: np.ndarray
    triangles: np.ndarray
    parts: list[tuple[int, int]]

    def part(self, k: int) -> "RobotMeshes":
        a, b = self.parts[k]
        tris = self.triangles[a:b]
        used, inv = np.unique(tris.ravel(), return_inverse=True)
        return RobotMeshes(self.vertices[used], inv.reshape(-1, 3), [(0, len(tris))])

    def raycasting_scene(self):
        import open3d as o3d

        scene = o3d.t.geometry.RaycastingScene()
        scene.add_triangles(o3d.core.Tensor(self.vertices.astype(np.float32)),
                            o3d.core.Tensor(self.triangles.astype(np.uint32)))
        return scene


def robot_meshes(scene: SceneConfig) -> RobotMeshes | None:
    """Visual meshes of every static robot of ``scene`` posed as ``voxwalk.sim.world`` poses them."""
    if not scene.robots:
        return None
    import open3d as o3d
    import pinocchio as pin

    from ..geometry import make_transform, rot_z
    from ..robot.config import load_robot
    from ..robot.model import load_model, resolve_urdf

    verts, tris, parts, n, nt = [], [], [], 0, 0
    for r in scene.robots:
        cfg = load_robot(r.robot)
        model = load_model(cfg)
        q = model.standard_q(dict(cfg.folded_arms) if r.posture == "folded_arms" else None)
        urdf, pkg_dirs = resolve_urdf(cfg)
        vis = pin.buildGeomFromUrdf(model.model, str(urdf), pin.GeometryType.VISUAL,
                                    package_dirs=[str(d) for d in pkg_dirs])
        data = model.model.createData()
        gdata = vis.createData()
        pin.forwardKinematics(model.model, data, q)
        pin.updateGeometryPlacements(model.model, data, vis, gdata)
        # voxwalk.sim.world: world_from_base = T(xy, yaw) @ model.frame_pose(q, base) -> every link likewise
        place = make_transform(rot_z(r.yaw_rad), (r.xy_m[0], r.xy_m[1], 0.0))
        for go, oMg in zip(vis.geometryObjects, gdata.oMg):
            v, t = _geometry_triangles(go, o3d)
            T = place @ np.asarray(oMg.homogeneous)
            verts.append(v @ T[:3, :3].T + T[:3, 3])
            tris.append(t + n)
            parts.append((nt, nt + len(t)))
            n += len(v)
            nt += len(t)
    return RobotMeshes(np.concatenate(verts), np.concatenate(tris), parts)


def _geometry_triangles(go, o3d) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (in the geometry's frame) and triangles of a Pinocchio geometry object."""
    shape = go.geometry
    kind = type(shape).__name__
    if kind == "Cylinder":
        mesh = o3d.geometry.TriangleMesh.create_cylinder(shape.radius, 2 * shape.halfLength, 24)
    elif kind == "Sphere":
        mesh = o3d.geometry.TriangleMesh.create_sphere(shape.radius, 12)
    elif kind == "Box":
        h = np.asarray(shape.halfSide)
        mesh = o3d.geometry.TriangleMesh.create_box(*(2 * h)).translate(-h)
    else:
        path = getattr(go, "meshPath", "")
        mesh = o3d.io.read_triangle_mesh(path) if path else o3d.geometry.TriangleMesh()
        mesh.scale(1.0, np.zeros(3))
        v = np.asarray(mesh.vertices) * np.asarray(go.meshScale)
        if len(v) == 0:
            raise VoxwalkError(f"{path or kind}: could not read the visual geometry {go.name!r}")
        return v, np.asarray(mesh.triangles)
    return np.asarray(mesh.vertices), np.asarray(mesh.triangles)


def mesh_occupancy(spec: GridSpec, meshes: RobotMeshes) -> np.ndarray:
    """Voxels whose centre is inside the meshes (:func:`enclosed`) or within half a voxel of a
    surface."""
    import open3d as o3d

    occ = np.zeros(spec.shape, bool)
    shape = np.asarray(spec.shape)

    def window(vertices):
        lo = spec.index_of(vertices.min(0)[None])[0] - 1
        hi = spec.index_of(vertices.max(0)[None])[0] + 1
        if np.any(hi < 0) or np.any(lo >= shape):
            return None
        lo, hi = np.clip(lo, 0, shape - 1), np.clip(hi, 0, shape - 1)
        ax = [spec.axis_centers(a)[lo[a]:hi[a] + 1] for a in range(3)]
        P = np.stack(np.meshgrid(*ax, indexing="ij"), -1).reshape(-1, 3).astype(np.float32)
        sl = tuple(slice(lo[a], hi[a] + 1) for a in range(3))
        return sl, o3d.core.Tensor(P), tuple(len(a) for a in ax)

    w = window(meshes.vertices)
    if w is None:
        return occ
    sl, q, dims = w
    rs = meshes.raycasting_scene()
    near = rs.compute_distance(q).numpy() <= spec.resolution_m / 2
    occ[sl] = (near | enclosed(rs, q.numpy())).reshape(dims)
    return occ


_DIRS = np.array([(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1) if (i, j, k) != (0, 0, 0)],
                 np.float32)
_DIRS /= np.linalg.norm(_DIRS, axis=1, keepdims=True)


def enclosed(rs, points: np.ndarray, min_hits: int = 24, max_dist_m: float = 0.4) -> np.ndarray:
    """Points from which at least ``min_hits`` of 26 rays (axes, face and space diagonals) hit the
    meshes within ``max_dist_m``: "inside" for closed meshes and for open, overlapping shells alike
    (ray parity fails on those: Talos's visual meshes are not watertight and overlap). Points in
    gaps (between the legs, under the arms) see out along some of the directions."""
    import open3d as o3d

    hits = np.zeros(len(points), np.int32)
    for d in _DIRS:
        rays = np.concatenate([points, np.broadcast_to(d, points.shape)], 1).astype(np.float32)
        hits += rs.test_occlusions(o3d.core.Tensor(rays), tfar=max_dist_m).numpy().astype(np.int32)
    return hits >= min_hits


def scene_occupancy(spec: GridSpec, scene: SceneConfig, include_floor: bool = True,
                    include_robots: bool = True) -> dict[str, np.ndarray]:
    """Per-part ground truth on ``spec``: {"boxes", "floor", "robots", "all"} boolean grids."""
    parts = {"boxes": boxes_occupancy(spec, scene_boxes(scene))}
    parts["floor"] = floor_occupancy(spec, scene) if include_floor else np.zeros(spec.shape, bool)
    meshes = robot_meshes(scene) if include_robots else None
    parts["robots"] = mesh_occupancy(spec, meshes) if meshes is not None else np.zeros(spec.shape, bool)
    parts["all"] = parts["boxes"] | parts["floor"] | parts["robots"]
    return parts


def render_robot_depth(meshes: RobotMeshes, K: np.ndarray, width_px: int, height_px: int,
                       world_from_cam: np.ndarray) -> np.ndarray:
    """float32 (H, W) z-depth [m] of the robot meshes alone (inf where missed): a check that the
    ground truth lines up with what the simulator rendered."""
    import open3d as o3d

    u, v = np.meshgrid(np.arange(width_px, dtype=np.float64), np.arange(height_px, dtype=np.float64))
    d_cam = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], -1)
    R, o = world_from_cam[:3, :3], world_from_cam[:3, 3]
    d_w = d_cam @ R.T
    rays = np.concatenate([np.broadcast_to(o, d_w.shape), d_w], -1).reshape(-1, 6).astype(np.float32)
    t = meshes.raycasting_scene().cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy()
    return t.reshape(height_px, width_px).astype(np.float32)  # direction has camera z = 1: t is z-depth
