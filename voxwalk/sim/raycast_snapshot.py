"""One build of the ray-casting scene (:class:`RaycastSnapshot`) and the casting of a camera's
pixel rays into it (:mod:`voxwalk.sim.raycast` builds it): depth from the hit distance, colour
from the hit triangle's texel, shaded as PyBullet's TinyRenderer."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np


def pixel_rays(directions: np.ndarray, world_from_cam: np.ndarray, near_m: float) -> np.ndarray:
    """float32 (N, 6) rays: origin on the near plane, direction R d (camera z = 1)."""
    import cv2

    T = np.asarray(world_from_cam, np.float64)
    M = np.zeros((6, 4))
    M[:3, :3], M[:3, 3] = near_m * T[:3, :3], T[:3, 3]   # origin = c + near R d
    M[3:, :3] = T[:3, :3]                                # direction = R d
    # one OpenCV call (numpy's (N, 3) @ (3, 3) and strided updates are slow on a busy machine)
    return cv2.transform(directions, M).reshape(-1, 6)


@dataclass
class RaycastSnapshot:
    """One build of the ray-casting scene with its per-triangle tables (see
    :class:`RaycastRenderer`); renders without PyBullet, safe to use from another thread."""

    scene: object             # open3d.t.geometry.RaycastingScene
    table: np.ndarray         # (6, T + 1) float32 texel column/row coefficients
    stride: np.ndarray        # (T + 1,) texture row stride
    offset: np.ndarray        # (T + 1,) first texel in the pool
    normals: np.ndarray       # (T, 3) unit face normals
    pool: np.ndarray          # texels, packed RGBX uint32
    directions: object        # (K, w, h) -> camera-frame pixel rays
    # parts cast in their own frame: (scene, world_from_link, first triangle, sphere centre, radius)
    instances: list = dataclasses.field(default_factory=list)
    _shade: dict | None = None

    def _shading(self, light_direction, ambient: float, diffuse: float) -> np.ndarray:
        """float32 (T + 1,): TinyRenderer's light factor ambient + diffuse * max(0, n . l) of every
        triangle (flat normals), 1 for the background sentinel."""
        key = (tuple(map(float, light_direction)), float(ambient), float(diffuse))
        cache = self._shade if self._shade is not None else {}
        self._shade = cache
        if key not in cache:
            ld = np.asarray(light_direction, np.float64)
            ld = (ld / max(float(np.linalg.norm(ld)), 1e-12)).astype(np.float32)
            n = self.normals
            lam = np.maximum(n[:, 0] * ld[0] + n[:, 1] * ld[1] + n[:, 2] * ld[2], 0.0)
            cache[key] = np.append(np.float32(ambient) + np.float32(diffuse) * lam, np.float32(1.0))
        return cache[key]

    def _cast_instances(self, rays, K, w, h, world_from_cam, near_m, t, prim, ab) -> None:
        """Cast the rays of the pixels that may see each instanced part into the part's own scene
        (the rays moved into its link frame: distances are unchanged) and keep the nearer hits."""
        import cv2
        import open3d as o3d

        T = np.asarray(world_from_cam, np.float64)
        Rc, oc = T[:3, :3], T[:3, 3]
        for scene, Tl, first, center, radius in self.instances:
            c = Tl[:3, :3] @ center + Tl[:3, 3]
            box = _pixel_box(Rc.T @ (c - oc), radius, K, w, h, near_m)
            if box is None:
                continue
            u0, u1, v0, v1 = box
            idx = (np.arange(v0, v1)[:, None] * w + np.arange(u0, u1)[None, :]).ravel()
            inv = np.linalg.inv(Tl)
            M = np.zeros((6, 7))
            M[:3, :3], M[:3, 6] = inv[:3, :3], inv[:3, 3]   # origin into the link frame
            M[3:, 3:6] = inv[:3, :3]                        # direction rotated
            sub = cv2.transform(rays[idx].reshape(-1, 1, 6), M).reshape(-1, 6)
            ans = scene.cast_rays(o3d.core.Tensor.from_numpy(np.ascontiguousarray(sub)))
            tl = ans["t_hit"].numpy()
            near = tl < t[idx]
            if np.any(near):
                j = idx[near]
                t[j] = tl[near]
                prim[j] = ans["primitive_ids"].numpy()[near].astype(np.intp) + first
                ab[j] = ans["primitive_uvs"].numpy()[near]

    def render(self, K: np.ndarray, width_px: int, height_px: int, world_from_cam: np.ndarray,
               near_m: float, far_m: float, light_direction, ambient: float, diffuse: float
               ) -> tuple[np.ndarray, np.ndarray]:
        """(uint8 (H, W, 3) RGB, float32 (H, W) z-depth [m], inf = nothing within [near, far])."""
        import open3d as o3d

        rays = pixel_rays(self.directions(K, width_px, height_px), world_from_cam, near_m)
        ans = self.scene.cast_rays(o3d.core.Tensor.from_numpy(rays))
        t = ans["t_hit"].numpy()
        prim = ans["primitive_ids"].numpy().astype(np.intp)
        ab = ans["primitive_uvs"].numpy()
        if self.instances:
            t, ab = t.copy(), ab.copy()
            self._cast_instances(rays, K, width_px, height_px, world_from_cam, near_m, t, prim, ab)
        miss = ~(t <= np.float32(far_m - near_m))  # inf (no hit) or beyond the far plane
        z = t + np.float32(near_m)
        z[miss] = np.inf
        # triangle of every pixel; misses -> the sentinel "triangle" (background texel, light 1)
        prim[miss] = len(self.normals)
        a, b = ab[:, 0], ab[:, 1]
        tab = self.table  # (6, T + 1): texel column / row = c0 + c1 a + c2 b, c3 + c4 a + c5 b
        x = np.take(tab[1], prim) * a
        x += np.take(tab[2], prim) * b
        x += np.take(tab[0], prim)
        y = np.take(tab[4], prim) * a
        y += np.take(tab[5], prim) * b
        y += np.take(tab[3], prim)
        idx = y.astype(np.intp) * np.take(self.stride, prim)
        idx += x.astype(np.intp)
        idx += np.take(self.offset, prim)
        np.clip(idx, 0, len(self.pool) - 1, out=idx)
        texel = np.take(self.pool, idx).view(np.uint8).reshape(-1, 4)[:, :3]
        # lighting as TinyRenderer: int(c * (ambient + diffuse * max(0, n . l))), no shadow, no specular
        shade = np.take(self._shading(light_direction, ambient, diffuse), prim)
        rgb = texel * shade[:, None]
        np.minimum(rgb, 255.0, out=rgb)
        return rgb.astype(np.uint8).reshape(height_px, width_px, 3), z.reshape(height_px, width_px)


def _pixel_box(center_cam: np.ndarray, radius: float, K: np.ndarray, w: int, h: int, near_m: float):
    """(u0, u1, v0, v1) pixel ranges that hold the projection of a sphere (camera frame), a
    conservative box (from the sphere's bounding box), the whole image if it crosses the near
    plane, None if it is behind it or off the image."""
    x, y, z = center_cam
    if z + radius < near_m:
        return None
    if z - radius <= near_m:
        return 0, w, 0, h
    zs = (z - radius, z + radius)
    xs = [(x + sx) / zz for sx in (-radius, radius) for zz in zs]
    ys = [(y + sy) / zz for sy in (-radius, radius) for zz in zs]
    u0 = max(0, int(np.floor(K[0, 0] * min(xs) + K[0, 2])) - 1)
    u1 = min(w, int(np.ceil(K[0, 0] * max(xs) + K[0, 2])) + 2)
    v0 = max(0, int(np.floor(K[1, 1] * min(ys) + K[1, 2])) - 1)
    v1 = min(h, int(np.ceil(K[1, 1] * max(ys) + K[1, 2])) + 2)
    return None if u0 >= u1 or v0 >= v1 else (u0, u1, v0, v1)
