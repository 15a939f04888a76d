"""Build a PyBullet world (headless, ``p.DIRECT``) from a :class:`~voxwalk.scene.SceneConfig`.

The floor, the gates' boards (as four boxes around each opening), boxes and chessboards become
static, textured bodies; static robots are loaded from their robot config and posed. The same
scene description gives the exact geometry through :func:`voxwalk.scene.scene_boxes`.
"""

from __future__ import annotations

import atexit
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import VoxwalkError
from ..geometry import GRAVITY_M_S2, rot_z
from ..scene import SceneConfig, chessboard_box, gate_boxes, scene_boxes
from .textures import TexturedMesh, box_mesh, chessboard_texture

FLOOR_THICKNESS_M = 0.02
FLOOR_TINT_RGB = (0.85, 0.8, 0.7)
GATE_TINT_RGB = (1.0, 0.95, 0.9)
CHESS_PX_PER_SQUARE = 24


def connect(gui: bool = False) -> int:
    """A new PyBullet physics client (DIRECT unless ``gui``)."""
    import pybullet as p

    cid = p.connect(p.GUI if gui else p.DIRECT)
    if cid < 0:
        raise VoxwalkError("PyBullet: could not connect to a physics server")
    p.setGravity(0, 0, -GRAVITY_M_S2, physicsClientId=cid)
    return cid


@dataclass
class World:
    """A scene in a PyBullet client. ``body_ids``: name -> body id (gate parts are
    ``gate1/left`` etc., static robots ``robot0``...); ``robot_ids`` only the robots;
    ``floor_ids`` the bodies that are floor (the feet may touch them)."""

    client_id: int
    scene: SceneConfig
    body_ids: dict[str, int] = field(default_factory=dict)
    robot_ids: dict[str, int] = field(default_factory=dict)
    floor_ids: set[int] = field(default_factory=set)
    texture_dir: Path | None = None
    # body id -> (textured mesh in the body frame, world_from_body 4x4): what the ray-casting
    # renderer (voxwalk.sim.raycast) draws for the static bodies, with the same textures
    meshes: dict[int, tuple[TexturedMesh, np.ndarray]] = field(default_factory=dict)

    def name_of(self, body_id: int) -> str:
        for k, v in self.body_ids.items():
            if v == body_id:
                return k
        return f"body{body_id}"

    def close(self) -> None:
        import pybullet as p

        try:
            p.disconnect(self.client_id)
        except p.error:  # already disconnected
            pass
        _WORLDS.pop(self.client_id, None)
        from .camera import forget_client

        forget_client(self.client_id)
        if self.texture_dir is not None:
            shutil.rmtree(self.texture_dir, ignore_errors=True)


_WORLDS: dict[int, World] = {}  # client id -> the World built in it (for voxwalk.sim.camera)


def world_of(client_id: int) -> World | None:
    """The :class:`World` that :func:`build_world` built in ``client_id`` (None if none)."""
    return _WORLDS.get(client_id)


def _add_textured_box(world: World, mesh: TexturedMesh, center, R: np.ndarray, tex_path: Path,
                      collision: bool = True) -> int:
    import cv2
    import pybullet as p

    from ..geometry import make_transform

    cid = world.client_id
    cv2.imwrite(str(tex_path), mesh.texture[:, :, ::-1])
    vis = p.createVisualShape(p.GEOM_MESH, vertices=mesh.vertices.tolist(), indices=mesh.indices.tolist(),
                              uvs=mesh.uvs.tolist(), normals=mesh.normals.tolist(), physicsClientId=cid)
    half = (np.max(mesh.vertices, axis=0) - np.min(mesh.vertices, axis=0)) / 2.0
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half.tolist(), physicsClientId=cid) if collision else -1
    q = _quat_from_matrix(R)
    body = p.createMultiBody(baseMass=0, baseCollisionShapeIndex=col, baseVisualShapeIndex=vis,
                             basePosition=list(map(float, center)), baseOrientation=q, physicsClientId=cid)
    tex = p.loadTexture(str(tex_path), physicsClientId=cid)
    p.changeVisualShape(body, -1, textureUniqueId=tex, rgbaColor=[1, 1, 1, 1], physicsClientId=cid)
    p.changeDynamics(body, -1, lateralFriction=1.0, physicsClientId=cid)
    world.meshes[body] = (mesh, make_transform(np.asarray(R, np.float64), center))
    return body


def _quat_from_matrix(R: np.ndarray) -> list[float]:
    """(x, y, z, w) quaternion of a rotation matrix."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(np.asarray(R)).as_quat().tolist()


def build_world(scene: SceneConfig, client_id: int | None = None, *, with_robots: bool = True) -> World:
    """Add ``scene`` to a PyBullet client (a new DIRECT one if ``client_id`` is None)."""
    import pybullet as p

    cid = connect() if client_id is None else client_id
    tex_dir = Path(tempfile.mkdtemp(prefix="voxwalk-tex-"))
    atexit.register(shutil.rmtree, tex_dir, True)
    world = World(cid, scene, texture_dir=tex_dir)
    _WORLDS[cid] = world
    rng = np.random.default_rng(scene.texture.seed)
    tx = scene.texture
    if scene.floor.enabled:
        fl = scene.floor
        mesh = box_mesh((fl.size_m[0], fl.size_m[1], FLOOR_THICKNESS_M), fl.texel_m, rng, tx.contrast,
                        tx.blur_texels, base_rgb=FLOOR_TINT_RGB)
        world.body_ids["floor"] = _add_textured_box(
            world, mesh, (fl.center_m[0], fl.center_m[1], -FLOOR_THICKNESS_M / 2), np.eye(3), tex_dir / "floor.png")
        world.floor_ids.add(world.body_ids["floor"])
    for g in scene.gates:
        for b in gate_boxes(g):
            mesh = box_mesh(b.size_m, tx.texel_m, rng, tx.contrast, tx.blur_texels, base_rgb=GATE_TINT_RGB)
            world.body_ids[b.name] = _add_textured_box(world, mesh, b.center_m, b.R,
                                                       tex_dir / f"{b.name.replace('/', '_')}.png")
    for k, bx in enumerate(scene.boxes):
        ob = [o for o in scene_boxes(scene) if o.kind == "box"][k]
        mesh = box_mesh(bx.size_m, tx.texel_m, rng, tx.contrast, tx.blur_texels)
        world.body_ids[bx.name if bx.name not in world.body_ids else f"{bx.name}{k}"] = _add_textured_box(
            world, mesh, ob.center_m, ob.R, tex_dir / f"box{k}.png")
    for k, c in enumerate(scene.chessboards):
        ob = chessboard_box(c)
        img = chessboard_texture(c.inner_corners, CHESS_PX_PER_SQUARE)
        mesh = box_mesh(ob.size_m, tx.texel_m, rng, tx.contrast, tx.blur_texels, front_image=img)
        world.body_ids[c.name if c.name not in world.body_ids else f"{c.name}{k}"] = _add_textured_box(
            world, mesh, ob.center_m, ob.R, tex_dir / f"chess{k}.png")
    if with_robots:
        for k, r in enumerate(scene.robots):
            bid = add_posed_robot(cid, r.robot, r.xy_m, r.yaw_rad, r.posture)
            world.body_ids[f"robot{k}"] = bid
            world.robot_ids[f"robot{k}"] = bid
    return world


def add_posed_robot(cid: int, robot: str, xy_m, yaw_rad: float, posture: str = "standard") -> int:
    """Load a robot (fixed base) standing on the floor at ``xy_m`` facing ``yaw_rad``."""
    import pybullet as p

    from ..geometry import make_transform
    from ..robot.config import load_robot
    from ..robot.model import load_model, pybullet_urdf

    cfg = load_robot(robot)
    model = load_model(cfg)
    q = model.standard_q(dict(cfg.folded_arms) if posture == "folded_arms" else None)
    world_from_base = make_transform(rot_z(yaw_rad), (xy_m[0], xy_m[1], 0.0)) @ model.frame_pose(q, cfg.base_link)
    urdf = pybullet_urdf(cfg)
    flags = p.URDF_USE_INERTIA_FROM_FILE
    bid = p.loadURDF(str(urdf), useFixedBase=True, flags=flags, physicsClientId=cid)
    # PyBullet places the base by its inertial frame: world_from_inertial = world_from_base @ base_from_inertial
    info = p.getDynamicsInfo(bid, -1, physicsClientId=cid)
    R_li = np.asarray(p.getMatrixFromQuaternion(info[4])).reshape(3, 3)
    world_from_inertial = world_from_base @ make_transform(R_li, info[3])
    p.resetBasePositionAndOrientation(bid, world_from_inertial[:3, 3].tolist(),
                                      _quat_from_matrix(world_from_inertial[:3, :3]), physicsClientId=cid)
    names = {p.getJointInfo(bid, j, physicsClientId=cid)[1].decode(): j
             for j in range(p.getNumJoints(bid, physicsClientId=cid))}
    for jname, jid in names.items():
        if model.model.existJointName(jname):
            jm = model.model.joints[model.model.getJointId(jname)]
            if jm.nq == 1:
                p.resetJointState(bid, jid, float(q[jm.idx_q]), physicsClientId=cid)
    return bid
