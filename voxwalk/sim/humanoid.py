"""A humanoid (from its robot config) in PyBullet, driven by joint position targets.

PyBullet details that matter (see ../shared/NOTES.md):
- the base pose PyBullet reports and resets is the base link's *inertial* frame: convert with
  ``getDynamicsInfo(body, -1)[3:5]``;
- inertia is taken from the URDF (``URDF_USE_INERTIA_FROM_FILE``), not from collision shapes;
- every joint's default velocity motor is replaced by position control whose force limit is
  the URDF effort limit (times ``force_scale``) and whose gains are PyBullet's normalised
  ``positionGain`` / ``velocityGain``;
- joints are matched to Pinocchio's configuration vector by name.
"""

from __future__ import annotations

import contextlib
import os
import sys
from dataclasses import dataclass

import numpy as np
import pybullet as pb

from ..errors import VoxwalkError
from ..geometry import GRAVITY_M_S2
from ..robot.model import RobotModel, pybullet_urdf


@contextlib.contextmanager
def _quiet_stdout():
    """Silence C-level stdout (file descriptor 1) for the duration of the block."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        yield
        return
    sys.stdout.flush()
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), fd)
            yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)


@dataclass(frozen=True)
class HumanoidSimParams:
    position_gain: float = 1.0     # PyBullet normalised position gain
    velocity_gain: float = 1.0     # PyBullet normalised velocity gain
    force_scale: float = 1.0       # motor force limit = URDF effort * force_scale
    foot_friction: float = 1.0     # lateral friction coefficient of the soles (rubber on floor)
    urdf: str = ""                 # URDF for the simulator (same joint names); empty = the robot's
    spinning_friction: float = 0.0  # torsional friction of the soles (PyBullet spinningFriction)
    contact_stiffness: float = 0.0  # sole contact stiffness [N/m] (0 = PyBullet's rigid default)
    contact_damping: float = 0.0    # sole contact damping [N s/m]


def connect(gui: bool = False, dt_s: float = 0.001, solver_iterations: int = 100) -> int:
    """A PyBullet client with gravity and a fixed step."""
    cid = pb.connect(pb.GUI if gui else pb.DIRECT)
    if cid < 0:
        raise VoxwalkError("PyBullet: cannot connect (GUI needs a display; drop --gui)")
    pb.setGravity(0, 0, -GRAVITY_M_S2, physicsClientId=cid)
    pb.setPhysicsEngineParameter(fixedTimeStep=dt_s, numSolverIterations=solver_iterations, numSubSteps=0,
                                 physicsClientId=cid)
    pb.setTimeStep(dt_s, physicsClientId=cid)
    return cid


def add_plane(cid: int, friction: float = 1.0) -> int:
    """A static floor z = 0 (used when no scene world is given)."""
    col = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=cid)
    vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=[30, 30, 0.001], visualFramePosition=[0, 0, -0.001],
                               rgbaColor=[0.82, 0.82, 0.78, 1], physicsClientId=cid)
    body = pb.createMultiBody(0, col, vis, physicsClientId=cid)
    set_floor_friction(cid, body, friction)
    return body


def set_floor_friction(cid: int, body: int, friction: float = 1.0) -> None:
    """Friction of a floor body; PyBullet multiplies the coefficients of the two bodies in
    contact, so the floor's spinning friction is 1 and the soles' value sets the torsional friction."""
    pb.changeDynamics(body, -1, lateralFriction=friction, spinningFriction=1.0, physicsClientId=cid)


class Humanoid:
    def __init__(self, cid: int, model: RobotModel, params: HumanoidSimParams = HumanoidSimParams()):
        self.cid, self.m, self.p = cid, model, params
        cfg = model.cfg
        urdf = params.urdf or str(pybullet_urdf(cfg))
        if params.urdf:
            from dataclasses import replace

            urdf = str(pybullet_urdf(replace(cfg, urdf=params.urdf)))
        with _quiet_stdout():  # PyBullet prints every merged link from C
            self.body = pb.loadURDF(urdf, [0, 0, 2], [0, 0, 0, 1], useFixedBase=False,
                                    flags=pb.URDF_USE_INERTIA_FROM_FILE | pb.URDF_MERGE_FIXED_LINKS,
                                    physicsClientId=cid)
        self.link_names: dict[int, str] = {-1: pb.getBodyInfo(self.body, physicsClientId=cid)[0].decode()}
        names_pb: dict[str, int] = {}
        self.effort: dict[str, float] = {}
        for j in range(pb.getNumJoints(self.body, physicsClientId=cid)):
            info = pb.getJointInfo(self.body, j, physicsClientId=cid)
            self.link_names[j] = info[12].decode()
            if info[2] != pb.JOINT_FIXED:
                names_pb[info[1].decode()] = j
                self.effort[info[1].decode()] = float(info[10])
        pm = model.model
        self.joint_names = [n for n in pm.names[2:] if n in names_pb]  # skip universe, root_joint
        if len(self.joint_names) != pm.nq - 7:
            missing = [n for n in pm.names[2:] if n not in names_pb]
            raise VoxwalkError(f"{urdf}: simulator URDF lacks joints of the robot model: {missing[:3]}")
        self.pb_idx = np.array([names_pb[n] for n in self.joint_names])
        self.q_idx = np.array([model.idx_q(n) for n in self.joint_names])
        self.v_idx = np.array([model.idx_v(n) for n in self.joint_names])
        self.forces = np.array([self.effort[n] * params.force_scale for n in self.joint_names])
        # base inertial frame (PyBullet's base pose) relative to the base link
        dyn = pb.getDynamicsInfo(self.body, -1, physicsClientId=cid)
        self.base_from_inertial = (dyn[3], dyn[4])
        self.inertial_from_base = pb.invertTransform(*self.base_from_inertial)
        # feet: the link holding each sole frame
        self.foot_links = {}
        for side, frame in (("left", cfg.left_sole_frame), ("right", cfg.right_sole_frame)):
            fr = pm.frames[pm.getFrameId(frame)]
            parent = pm.names[fr.parentJoint if hasattr(fr, "parentJoint") else fr.parent]
            self.foot_links[side] = names_pb[parent]
        for link in self.foot_links.values():
            pb.changeDynamics(self.body, link, lateralFriction=params.foot_friction,
                              spinningFriction=params.spinning_friction, physicsClientId=cid)
            if params.contact_stiffness > 0:
                pb.changeDynamics(self.body, link, contactStiffness=params.contact_stiffness,
                                  contactDamping=params.contact_damping, physicsClientId=cid)
        # replace the default velocity motors by position control (set in command())
        pb.setJointMotorControlArray(self.body, self.pb_idx.tolist(), pb.VELOCITY_CONTROL,
                                     forces=[0.0] * len(self.pb_idx), physicsClientId=cid)
        self.mass_kg = sum(pb.getDynamicsInfo(self.body, j, physicsClientId=cid)[0]
                           for j in range(-1, pb.getNumJoints(self.body, physicsClientId=cid)))

    # --- state ------------------------------------------------------------------------------
    def reset(self, q: np.ndarray) -> None:
        q = np.asarray(q, float)
        pos, orn = pb.multiplyTransforms(q[:3].tolist(), q[3:7].tolist(), *self.base_from_inertial)
        pb.resetBasePositionAndOrientation(self.body, pos, orn, physicsClientId=self.cid)
        pb.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0], physicsClientId=self.cid)
        for j, i in zip(self.pb_idx, self.q_idx):
            pb.resetJointState(self.body, int(j), float(q[i]), 0.0, physicsClientId=self.cid)

    def base_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), quaternion xyzw (4,)) of the base link (not its inertial frame)."""
        p, o = pb.getBasePositionAndOrientation(self.body, physicsClientId=self.cid)
        p, o = pb.multiplyTransforms(p, o, *self.inertial_from_base)
        return np.array(p), np.array(o)

    def q(self) -> np.ndarray:
        """Measured configuration in Pinocchio order."""
        q = np.zeros(self.m.model.nq)
        q[:3], q[3:7] = self.base_pose()
        states = pb.getJointStates(self.body, self.pb_idx.tolist(), physicsClientId=self.cid)
        q[self.q_idx] = [s[0] for s in states]
        return q

    def rpy(self) -> np.ndarray:
        _, o = self.base_pose()
        return np.array(pb.getEulerFromQuaternion(o.tolist()))

    # --- control ----------------------------------------------------------------------------
    def command(self, q_des: np.ndarray) -> None:
        """Position targets for every actuated joint from a Pinocchio configuration."""
        n = len(self.pb_idx)
        pb.setJointMotorControlArray(self.body, self.pb_idx.tolist(), pb.POSITION_CONTROL,
                                     targetPositions=np.asarray(q_des)[self.q_idx].tolist(),
                                     targetVelocities=[0.0] * n, forces=self.forces.tolist(),
                                     positionGains=[self.p.position_gain] * n,
                                     velocityGains=[self.p.velocity_gain] * n, physicsClientId=self.cid)
