"""Render the head camera rig with exact geometry and depth.

Two renderers (``RenderSettings.renderer``):

* ``"raycast"`` (default): :class:`voxwalk.sim.raycast.RaycastRenderer`, one ray per pixel
  through Open3D's ``RaycastingScene`` (Embree) with the same textures, colours and lighting;
  exact z-depth.
* ``"tiny"``: PyBullet's ``getCameraImage`` with ``ER_TINY_RENDERER`` (the reference and
  fallback), driven from an OpenCV-convention ``world_from_cam`` and the rig's intrinsics: the
  OpenGL frustum is symmetric with the vertical field of view, f = (H / 2) / tan(vfov / 2) and
  the principal point is the image centre ((W - 1) / 2, (H - 1) / 2 in pixel-centre
  coordinates), but TinyRenderer samples pixel (u, v) at (u - 0.5, v + 0.5) of that K (measured:
  ``tests/sim/test_raycast.py``), half a pixel off the centre. Depth comes from the depth buffer,
  linearised with z = far * near / (far - (far - near) * d); background pixels (d = 1) are ``inf``.

``render_views`` renders several cameras of one moment (the rig's three: one ray-casting scene
build), ``render_views_async`` the same in a worker thread from a snapshot taken at the call.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
from typing import Iterator, Literal

import numpy as np

from ..config import check, field
from ..errors import VoxwalkError
from ..robot.config import CameraSpec

# OpenGL camera axes (x right, y up, looking down -z) from OpenCV axes (x right, y down, z forward).
GL_FROM_CV = np.diag([1.0, -1.0, -1.0, 1.0])
RENDERERS = ("raycast", "tiny")
_DEFAULT = {"renderer": "raycast"}  # what RenderSettings() picks; see use_renderer()


def default_renderer() -> str:
    """The renderer a plain ``RenderSettings()`` uses in this process ("raycast" unless changed
    by :func:`use_renderer`)."""
    return _DEFAULT["renderer"]


@contextlib.contextmanager
def use_renderer(name: str) -> Iterator[None]:
    """Make ``RenderSettings()`` default to renderer ``name`` inside the ``with`` block (for
    callers that build their own settings, e.g. the online loop; benchmarks compare renderers so)."""
    check(name in RENDERERS, "renderer", " or ".join(RENDERERS), name)
    old = _DEFAULT["renderer"]
    _DEFAULT["renderer"] = name
    try:
        yield
    finally:
        _DEFAULT["renderer"] = old


@dataclass(frozen=True)
class RenderSettings:
    near_m: float = field(0.05, "near clipping plane [m]")
    far_m: float = field(40.0, "far clipping plane [m]: nothing farther is drawn")
    light_direction: tuple[float, float, float] = field((0.4, 0.3, 1.0), "direction towards the light (world)")
    ambient: float = field(0.65, "ambient light coefficient")
    diffuse: float = field(0.35, "diffuse light coefficient")
    specular: float = field(0.0, "specular light coefficient (tiny only; raycast draws none)")
    renderer: Literal["raycast", "tiny"] = field(help="raycast (Open3D/Embree, fast, exact; the default) or tiny "
                                                 "(PyBullet's TinyRenderer, the reference)",
                                                 default_factory=default_renderer)

    def __post_init__(self):
        check(self.renderer in RENDERERS, "renderer", " or ".join(RENDERERS), self.renderer)
        check(0 < self.near_m < self.far_m, "near_m", "0 < near_m < far_m", (self.near_m, self.far_m))


_RAYCASTERS: dict[int, object] = {}  # client id -> RaycastRenderer


def raycaster(client_id: int):
    """The :class:`~voxwalk.sim.raycast.RaycastRenderer` of a PyBullet client (made on first use,
    with the static textured meshes of the :class:`~voxwalk.sim.world.World` built in it)."""
    from .world import world_of

    w = world_of(client_id)
    r = _RAYCASTERS.get(client_id)
    if r is None or r.world is not w:  # client ids are reused after a disconnect
        from .raycast import RaycastRenderer

        r = _RAYCASTERS[client_id] = RaycastRenderer(client_id, dict(w.meshes) if w is not None else {})
        r.world = w
    return r


def forget_client(client_id: int) -> None:
    """Drop the renderer state of a client (its world was closed)."""
    _RAYCASTERS.pop(client_id, None)


def render_view(client_id: int, camera: CameraSpec, world_from_cam: np.ndarray,
                settings: RenderSettings | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(uint8 (H, W, 3) RGB image, float32 (H, W) z-depth [m], inf = nothing)."""
    T = np.asarray(world_from_cam, dtype=np.float64)
    if T.shape != (4, 4):
        raise VoxwalkError(f"world_from_cam: expected a 4x4 matrix, got shape {T.shape}")
    settings = RenderSettings() if settings is None else settings
    if settings.renderer == "raycast":
        return raycaster(client_id).render(camera.K, camera.width_px, camera.height_px, T, settings.near_m,
                                           settings.far_m, settings.light_direction, settings.ambient,
                                           settings.diffuse)
    return render_view_tiny(client_id, camera, T, settings)


def render_views(client_id: int, camera: CameraSpec, poses, settings: RenderSettings | None = None
                 ) -> list[tuple[np.ndarray, np.ndarray]]:
    """:func:`render_view` for several cameras of one moment (e.g. the rig's three): with
    ``raycast`` one scene build serves them all (parts culled against all their frustums)."""
    return render_views_async(client_id, camera, poses, settings, background=False).result()


_EXECUTOR = None


def render_views_async(client_id: int, camera: CameraSpec, poses, settings: RenderSettings | None = None,
                       background: bool = True):
    """:func:`render_views` as a ``concurrent.futures.Future``. With ``raycast`` the scene is read
    from PyBullet now (link poses, in the calling thread) and the rays are cast and shaded in a
    worker thread (Embree and NumPy release the GIL), so the caller can step the simulation
    meanwhile: the images are those of the moment of the call, the same as :func:`render_views`
    would give then. ``tiny`` reads PyBullet while drawing, so it renders now and returns a
    finished future."""
    from concurrent.futures import Future, ThreadPoolExecutor

    settings = RenderSettings() if settings is None else settings
    Ts = [np.asarray(T, dtype=np.float64) for T in poses]
    for T in Ts:
        if T.shape != (4, 4):
            raise VoxwalkError(f"world_from_cam: expected a 4x4 matrix, got shape {T.shape}")
    K, size = camera.K, (camera.width_px, camera.height_px)
    if settings.renderer == "raycast":
        r = raycaster(client_id)
        snap = r.snapshot([(T, K, size) for T in Ts], settings.near_m, settings.far_m)
        r.stats["renders"] += len(Ts)

        def work():
            return [snap.render(K, size[0], size[1], T, settings.near_m, settings.far_m, settings.light_direction,
                                settings.ambient, settings.diffuse) for T in Ts]
        if background:
            global _EXECUTOR
            if _EXECUTOR is None:
                _EXECUTOR = ThreadPoolExecutor(max_workers=1, thread_name_prefix="voxwalk-render")
            return _EXECUTOR.submit(work)
        out = work()
    else:
        out = [render_view_tiny(client_id, camera, T, settings) for T in Ts]
    fut: Future = Future()
    fut.set_result(out)
    return fut


def render_view_tiny(client_id: int, camera: CameraSpec, world_from_cam: np.ndarray,
                     settings: RenderSettings | None = None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`render_view` with PyBullet's TinyRenderer."""
    import pybullet as p

    settings = RenderSettings(renderer="tiny") if settings is None else settings
    T = np.asarray(world_from_cam, dtype=np.float64)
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
