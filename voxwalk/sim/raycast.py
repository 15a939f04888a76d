"""An exact ray-casting renderer for the simulated head cameras (Open3D ``RaycastingScene``, Embree).

One ray per pixel centre from the camera through the pinhole model K of the rig (the same K as
:func:`voxwalk.sim.camera.render_view`'s OpenGL frustum), started on the near plane. Per pixel:

* depth: the ray direction has camera z = 1, so the hit distance *is* the z-depth along the
  optical axis (plus the near-plane offset), exact to float32 (no depth-buffer quantisation);
* colour: the hit triangle's id and barycentric coordinates give the surface's texture
  coordinates; the texel is looked up with nearest sampling in the *same* seeded texture atlas
  that :func:`voxwalk.sim.world.build_world` gave PyBullet (:mod:`voxwalk.sim.textures`, same
  metric texel size), tinted by the body's colour and shaded like PyBullet's TinyRenderer
  (ambient + diffuse * max(0, n . l), no shadows, no specular).

Geometry: the world's static textured bodies (floor, gate boards, boxes, chessboards) come from
``World.meshes``; every other body in the PyBullet client (robots, static or walking, bodies
loaded later) is read once from ``getVisualShapeData`` (its link meshes, i.e. the pre-mirrored STL
copies of :func:`voxwalk.robot.model.pybullet_urdf`, boxes, cylinders, spheres) and posed from
``getLinkStates`` at every render. Only the parts whose bounding sphere meets the camera's view
frustum go into the scene (a part outside it cannot be hit by any of its rays), and the scene is
rebuilt only when that set or one of its link poses changed: the three cameras of one view share
one build (:func:`voxwalk.sim.camera.render_views` culls against all three frustums at once).
From Talos's own head ~7.5 k of its 160 k triangles remain: they are merged into one rebuilt
scene (~3 ms). With more than ``INSTANCE_MIN_TRIANGLES`` visible moving triangles (e.g. a whole
Talos in view) nothing is rebuilt: each part keeps its own BVH, built once in its link frame, and
the rays of the pixels its bounding sphere may cover are moved into that frame and cast there
(distances are unchanged by a rigid motion), the nearest hit winning.

Limits: visual meshes must come from files (a mesh built in memory raises :class:`VoxwalkError`:
use renderer "tiny"); textures of robot meshes are not drawn (plain colours, as Talos's STL
meshes have no texture coordinates); no specular light, no shadows (the capture uses neither).
"""

from __future__ import annotations

import numpy as np

from .raycast_snapshot import RaycastSnapshot, pixel_rays
from .textures import TexturedMesh
from .visual_parts import VisualPart, body_parts, face_normals, pose_matrix

NO_TEXTURE = -1


def _texel_table(tri_uvs: np.ndarray, width: int, height: int) -> np.ndarray:
    """float32 (T, 6): per triangle, texel column x = c0 + c1 a + c2 b and row y = c3 + c4 a + c5 b
    of the point with barycentric coordinates (a, b) (Embree's: p = (1 - a - b) p0 + a p1 + b p2).
    Rows count from the image's top; TinyRenderer reads the texture with v flipped, so do we."""
    x = tri_uvs[:, :, 0] * width
    y = (1.0 - tri_uvs[:, :, 1]) * height
    return np.stack([x[:, 0], x[:, 1] - x[:, 0], x[:, 2] - x[:, 0],
                     y[:, 0], y[:, 1] - y[:, 0], y[:, 2] - y[:, 0]], 1).astype(np.float32)


class RaycastRenderer:
    """Renders a PyBullet client's bodies by ray casting; see the module docstring.

    ``static``: body id -> (textured mesh in the body frame, world_from_body) for bodies that never
    move (``World.meshes``). Every other body is posed from PyBullet at each render.

    Colours: all textures and the plain colours of the other bodies live in one texel pool (packed
    RGBX uint32); per triangle a texel table (:func:`_texel_table`), the texture's row stride and
    its first texel in the pool. A plain-coloured triangle is a 1x1 texture of its colour, already
    multiplied by 255 and truncated as TinyRenderer does (white texture times the body's colour)."""

    BACKGROUND_RGB = (255, 255, 255)  # what TinyRenderer draws where nothing is hit
    SCENE_CACHE = 3  # builds kept (the cameras of one view may see different subsets of the parts)
    # more visible moving triangles than this: cast into each part's own BVH (built once, in its
    # link frame) with the rays moved into the part's frame, instead of rebuilding one BVH
    INSTANCE_MIN_TRIANGLES = 30_000

    def __init__(self, client_id: int, static: dict[int, tuple[TexturedMesh, np.ndarray]]):
        self.cid = client_id
        self.static_ids = set(static)
        verts, tris, tables, strides, offsets, pool = [], [], [], [], [], []
        n, off = 0, 0
        for body, (mesh, T) in sorted(static.items()):
            T = np.asarray(T, np.float64)
            v = mesh.vertices @ T[:3, :3].T + T[:3, 3]
            t = mesh.indices.reshape(-1, 3).astype(np.int64)
            verts.append(v)
            tris.append(t + n)
            n += len(v)
            h, w = mesh.texture.shape[:2]
            tables.append(_texel_table(mesh.uvs[t], w, h))
            strides.append(np.full(len(t), w, np.int64))
            offsets.append(np.full(len(t), off, np.int64))
            pool.append(_pack(mesh.texture.reshape(-1, 3)))
            off += h * w
        self._s_verts = np.concatenate(verts).astype(np.float32) if verts else np.zeros((0, 3), np.float32)
        self._s_tris = np.concatenate(tris) if tris else np.zeros((0, 3), np.int64)
        self._s_table = np.ascontiguousarray((np.concatenate(tables) if tables else np.zeros((0, 6), np.float32)).T)
        self._s_stride = (np.concatenate(strides) if strides else np.zeros(0, np.int64)).astype(np.intp)
        self._s_offset = (np.concatenate(offsets) if offsets else np.zeros(0, np.int64)).astype(np.intp)
        self._s_normals = face_normals(self._s_verts, self._s_tris)
        self._s_pool = np.concatenate(pool) if pool else np.zeros(0, np.uint32)
        self._bodies_key: tuple[int, ...] | None = None
        self._dyn: list[tuple[int, list[VisualPart]]] = []
        self._known: dict[tuple, list[VisualPart]] = {}
        self._cache: dict[tuple, RaycastSnapshot] = {}  # the last SCENE_CACHE builds, by culled set and poses
        self._pose_key: tuple | None = None
        self._current: RaycastSnapshot | None = None
        self._static_scene = None  # the static bodies alone (the instanced path's base scene)
        self._part_scenes: dict[int, object] = {}
        self._dirs: dict[tuple, object] = {}
        self.world = None  # the voxwalk.sim.world.World it was made for (voxwalk.sim.camera.raycaster)
        self.stats = {"builds": 0, "build_s": 0.0, "renders": 0}

    # --- geometry ---------------------------------------------------------------------------
    def _discover(self) -> None:
        """Find the bodies of the client (once, and again when bodies were added or removed)."""
        import pybullet as p

        ids = tuple(p.getBodyUniqueId(i, physicsClientId=self.cid)
                    for i in range(p.getNumBodies(physicsClientId=self.cid)))
        # (id, name, links) of each body: a reconnected client reuses the ids
        ids = tuple((b, p.getBodyInfo(b, physicsClientId=self.cid), p.getNumJoints(b, physicsClientId=self.cid))
                    for b in ids)
        if ids == self._bodies_key:
            return
        known = self._known
        self._known = {e: known[e] if e in known else body_parts(self.cid, e[0])
                       for e in ids if e[0] not in self.static_ids}
        self._dyn = [(e[0], parts) for e, parts in self._known.items() if parts]
        self._bodies_key = ids
        self._pose_key = None
        self._cache.clear()
        off = len(self._s_pool)
        colours: dict[tuple, int] = {}
        for _, parts in self._dyn:
            for prt in parts:
                c = tuple(int(255 * float(x)) for x in prt.rgb)  # TinyRenderer: uint8(255 * colour)
                prt.texel = colours.setdefault(c, off + len(colours))
        self._pool = np.concatenate([self._s_pool, _pack(np.asarray(list(colours), np.uint8).reshape(-1, 3)),
                                     _pack(np.asarray([self.BACKGROUND_RGB], np.uint8))])

    def _link_poses(self, body: int, links: list[int]) -> dict[int, np.ndarray]:
        """world_from_link (URDF link frame) of each link (-1 = base)."""
        import pybullet as p

        cid = self.cid
        out = {}
        if -1 in links:
            pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=cid)
            dyn = p.getDynamicsInfo(body, -1, physicsClientId=cid)
            # the base pose is the inertial frame: world_from_link = world_from_inertial @ inv(link_from_inertial)
            out[-1] = pose_matrix(pos, orn) @ np.linalg.inv(pose_matrix(dyn[3], dyn[4]))
        others = [l for l in links if l >= 0]
        if others:
            states = p.getLinkStates(body, others, computeForwardKinematics=1, physicsClientId=cid)
            for l, s in zip(others, states):
                out[l] = pose_matrix(s[4], s[5])
        return out

    def update(self, cameras=None, near_m: float = 0.0, far_m: float = np.inf) -> bool:
        """Rebuild the ray-casting scene if a body moved, appeared or went since the last build
        (True if it did). ``cameras``: [(world_from_cam, K, (width, height)), ...]; given, only the
        parts whose bounding sphere meets one of their view frustums go in (the others cannot be
        hit by any of their rays), and the scene is rebuilt when that set or one of its poses
        changes (the three cameras of one view, which see the same parts, share one build)."""
        import time

        import open3d as o3d

        self._discover()
        planes = None if not cameras else [_frustum_planes(T, K, size, near_m, far_m) for T, K, size in cameras]
        chosen, key = [], []
        for bi, (body, parts) in enumerate(self._dyn):
            links = sorted({prt.link for prt in parts})
            poses = self._link_poses(body, links)
            for pi, prt in enumerate(parts):
                T = poses[prt.link]
                if planes is not None:
                    c = T[:3, :3] @ prt.center + T[:3, 3]
                    if all(np.any(pl[:, :3] @ c + pl[:, 3] < -prt.radius) for pl in planes):
                        continue  # entirely outside every frustum
                chosen.append((prt, T))
                key.append((bi, pi, T.tobytes()))
        k = tuple(key)
        if self._current is not None and k == self._pose_key:
            return False
        if k in self._cache:  # e.g. the three cameras alternating between two culled sets
            self._current, self._pose_key = self._cache[k], k
            return False
        t0 = time.perf_counter()
        nt = [len(prt.triangles) for prt, _ in chosen]
        n_dyn = int(sum(nt))
        instanced = n_dyn > self.INSTANCE_MIN_TRIANGLES
        verts, tris, normals, n = [self._s_verts], [self._s_tris], [self._s_normals], len(self._s_verts)
        instances, first = [], len(self._s_tris)
        for prt, T in chosen:
            normals.append(_transform(prt.normals, T, translate=False))
            if instanced:  # no rebuild: the part's own BVH in its link frame, the rays moved there
                instances.append((self._part_scene(prt), T, first, prt.center, prt.radius))
                first += len(prt.triangles)
                continue
            v = _transform(prt.vertices, T)
            verts.append(v)
            tris.append(prt.triangles + n)
            n += len(prt.vertices)
        if instanced and self._static_scene is not None:
            scene = self._static_scene
        else:
            scene = o3d.t.geometry.RaycastingScene()
            if n:
                scene.add_triangles(o3d.core.Tensor(np.concatenate(verts).astype(np.float32)),
                                    o3d.core.Tensor(np.concatenate(tris).astype(np.uint32)))
                # Embree builds its BVH at the first query: do it here, so that build_s counts it
                scene.cast_rays(o3d.core.Tensor(np.array([[0, 0, 0, 0, 0, 1]], np.float32)))
            if instanced:
                self._static_scene = scene
        # per-triangle tables in scene order, plus the background sentinel at index T
        snap = RaycastSnapshot(
            scene=scene,
            table=np.concatenate([self._s_table, np.zeros((6, n_dyn + 1), np.float32)], 1),
            stride=np.concatenate([self._s_stride, np.ones(n_dyn + 1, np.intp)]),
            offset=np.concatenate([self._s_offset, np.repeat(np.asarray([prt.texel for prt, _ in chosen], np.intp),
                                                             nt).astype(np.intp), [len(self._pool) - 1]]),
            normals=np.concatenate(normals), pool=self._pool, directions=self._directions, instances=instances)
        self._current, self._pose_key = snap, k
        self._cache[k] = snap
        while len(self._cache) > self.SCENE_CACHE:
            self._cache.pop(next(iter(self._cache)))
        self.stats["builds"] += 1
        self.stats["build_s"] += time.perf_counter() - t0
        self.stats["triangles"] = len(snap.normals)
        return True

    def _part_scene(self, prt: VisualPart):
        """A part's own ray-casting scene in its link frame (built once)."""
        import open3d as o3d

        sc = self._part_scenes.get(id(prt))
        if sc is None:
            sc = o3d.t.geometry.RaycastingScene()
            sc.add_triangles(o3d.core.Tensor(prt.vertices.astype(np.float32)),
                             o3d.core.Tensor(prt.triangles.astype(np.uint32)))
            sc.cast_rays(o3d.core.Tensor(np.array([[0, 0, 0, 0, 0, 1]], np.float32)))  # build its BVH now
            self._part_scenes[id(prt)] = (sc, prt)  # keep prt alive: id() stays unique
            return sc
        return sc[0]

    def snapshot(self, cameras, near_m: float, far_m: float) -> "RaycastSnapshot":
        """The scene as PyBullet holds it now, for ``cameras`` (see :meth:`update`): an immutable
        :class:`RaycastSnapshot` that renders without touching PyBullet, so it may run in another
        thread while the simulation goes on (the images are those of the moment of the call)."""
        self.update(cameras, near_m, far_m)
        return self._current

    @property
    def _scene(self):
        return self._current.scene

    def render(self, K: np.ndarray, width_px: int, height_px: int, world_from_cam: np.ndarray,
               near_m: float, far_m: float, light_direction, ambient: float, diffuse: float
               ) -> tuple[np.ndarray, np.ndarray]:
        """(uint8 (H, W, 3) RGB, float32 (H, W) z-depth [m], inf = nothing within [near, far])."""
        snap = self.snapshot([(world_from_cam, K, (width_px, height_px))], near_m, far_m)
        self.stats["renders"] += 1
        return snap.render(K, width_px, height_px, world_from_cam, near_m, far_m, light_direction, ambient, diffuse)

    def rays(self, K: np.ndarray, width_px: int, height_px: int, world_from_cam: np.ndarray,
             near_m: float) -> np.ndarray:
        return pixel_rays(self._directions(K, width_px, height_px), world_from_cam, near_m)

    def _directions(self, K: np.ndarray, w: int, h: int) -> np.ndarray:
        """float32 (H*W, 1, 3): the ray of each pixel centre in the camera frame, camera z = 1."""
        key = (w, h, *np.asarray(K, np.float64).ravel().tolist())
        d = self._dirs.get(key)
        if d is None:
            u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
            d = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], -1)
            d = self._dirs[key] = np.ascontiguousarray(d.reshape(-1, 1, 3).astype(np.float32))
        return d


def _frustum_planes(world_from_cam: np.ndarray, K: np.ndarray, size_px: tuple[int, int], near_m: float,
                    far_m: float) -> np.ndarray:
    """(6, 4) world planes (n, d) of a pinhole camera's view volume, n . x + d >= 0 inside: the
    four sides through the outer pixel edges (half a pixel beyond the outer centres), near, far."""
    w, h = size_px
    x0, x1 = (-0.5 - K[0, 2]) / K[0, 0], (w - 0.5 - K[0, 2]) / K[0, 0]
    y0, y1 = (-0.5 - K[1, 2]) / K[1, 1], (h - 0.5 - K[1, 2]) / K[1, 1]
    cam = np.array([[1, 0, -x0, 0], [-1, 0, x1, 0], [0, 1, -y0, 0], [0, -1, y1, 0],
                    [0, 0, 1, -near_m], [0, 0, -1, far_m]], np.float64)
    cam[:4, :3] /= np.linalg.norm(cam[:4, :3], axis=1, keepdims=True)
    T = np.asarray(world_from_cam, np.float64)
    n_w = cam[:, :3] @ T[:3, :3].T                # normals into the world
    d_w = cam[:, 3] - n_w @ T[:3, 3]
    return np.concatenate([n_w, d_w[:, None]], 1)


def _pack(rgb: np.ndarray) -> np.ndarray:
    """uint32 (N,) of uint8 (N, 3) RGB (little-endian RGBX: ``.view(np.uint8)`` gives them back)."""
    out = np.zeros((len(rgb), 4), np.uint8)
    out[:, :3] = rgb
    return out.view(np.uint32).ravel()


def _transform(v: np.ndarray, T: np.ndarray, translate: bool = True) -> np.ndarray:
    """float32 (V, 3) points ``v`` moved by the 4x4 ``T`` (directions: rotated only, with
    ``translate=False``); element-wise: numpy's small matmuls are slow when BLAS threads compete
    for the cores."""
    R = T[:3, :3].astype(np.float32)
    t = T[:3, 3].astype(np.float32) if translate else np.zeros(3, np.float32)
    x, y, z = v[:, 0], v[:, 1], v[:, 2]
    return np.stack([x * R[0, 0] + y * R[0, 1] + z * R[0, 2] + t[0],
                     x * R[1, 0] + y * R[1, 1] + z * R[1, 2] + t[1],
                     x * R[2, 0] + y * R[2, 1] + z * R[2, 2] + t[2]], 1)
