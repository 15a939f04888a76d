"""Render the head camera rig in PyBullet with exact geometry and depth.

``getCameraImage`` is driven from an OpenCV-convention ``world_from_cam`` and the rig's
intrinsics: the OpenGL frustum is symmetric with the vertical field of view, so the principal
point is the image centre ((W - 1) / 2, (H - 1) / 2 in pixel-centre coordinates) and
f = (H / 2) / tan(vfov / 2). Depth comes from the depth buffer, linearised with
z = far * near / (far - (far - near) * d); background pixels (d = 1) are ``inf``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import VoxwalkError
from ..robot.config import CameraSpec

# OpenGL camera axes (x right, y up, looking down -z) from OpenCV axes (x right, y down, z forward).
GL_FROM_CV = np.diag([1.0, -1.0, -1.0, 1.0])


@dataclass(frozen=True)
class RenderSettings:
    near_m: float = 0.05
    far_m: float = 40.0
    light_direction: tuple[float, float, float] = (0.4, 0.3, 1.0)
    ambient: float = 0.65
    diffuse: float = 0.35
    specular: float = 0.0


def render_view(client_id: int, camera: CameraSpec, world_from_cam: np.ndarray,
                settings: RenderSettings = RenderSettings()) -> tuple[np.ndarray, np.ndarray]:
    """(uint8 (H, W, 3) RGB image, float32 (H, W) z-depth [m], inf = nothing)."""
    import pybullet as p

    T = np.asarray(world_from_cam, dtype=np.float64)
    if T.shape != (4, 4):
        raise VoxwalkError(f"world_from_cam: expected a 4x4 matrix, got shape {T.shape}")
    cam_from_world = np.linalg.inv(T)
    view = GL_FROM_CV @ cam_from_world
    w, h = camera.width_px, camera.height_px
    proj = p.computeProjectionMatrixFOV(fov=camera.vfov_deg, aspect=w / h, nearVal=settings.near_m,
                                        farVal=settings.far_m, physicsClientId=client_id)
    _, _, rgba, depth_buf, _ = p.getCameraImage(
        w, h, viewMatrix=view.T.flatten().tolist(), projectionMatrix=proj, renderer=p.ER_TINY_RENDERER,
        shadow=0, lightDirection=list(settings.light_direction), lightAmbientCoeff=settings.ambient,
        lightDiffuseCoeff=settings.diffuse, lightSpecularCoeff=settings.specular,
        flags=p.ER_NO_SEGMENTATION_MASK, physicsClientId=client_id)
    rgb = np.asarray(rgba, dtype=np.uint8).reshape(h, w, 4)[:, :, :3].copy()
    d = np.asarray(depth_buf, dtype=np.float64).reshape(h, w)
    n, f = settings.near_m, settings.far_m
    z = f * n / (f - (f - n) * d)
    z = np.where(d >= 1.0 - 1e-7, np.inf, z).astype(np.float32)
    return rgb, z
