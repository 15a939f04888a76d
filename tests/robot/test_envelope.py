"""The posture envelope against PyBullet's bounding boxes of the same posed URDF, and its rules."""

import numpy as np
import pytest

from voxwalk.robot.config import load_robot
from voxwalk.robot.envelope import (EnvelopeConfig, NumericEnvelope, NumericWidthPosture, Posture, PostureModel,
                                    narrowing_path, robot_envelope)


@pytest.fixture(scope="module")
def pm():
    return PostureModel(load_robot("talos"))


@pytest.fixture(scope="module")
def bullet():
    pybullet = pytest.importorskip("pybullet")
    from voxwalk.robot.model import pybullet_urdf

    cid = pybullet.connect(pybullet.DIRECT)
    body = pybullet.loadURDF(str(pybullet_urdf(load_robot("talos"))), physicsClientId=cid)
    yield pybullet, cid, body
    pybullet.disconnect(cid)


def bullet_bounds(bullet, pm, q):
    """Union of PyBullet's link AABBs with the robot set to Pinocchio configuration q."""
    pb, cid, body = bullet
    # PyBullet places the base by its inertial frame
    info = pb.getDynamicsInfo(body, -1, physicsClientId=cid)
    R = np.asarray(pb.getMatrixFromQuaternion(q[3:7].tolist())).reshape(3, 3)
    pos = q[:3] + R @ np.asarray(info[3])
    orn = pb.multiplyTransforms([0, 0, 0], q[3:7].tolist(), [0, 0, 0], info[4])[1]
    pb.resetBasePositionAndOrientation(body, pos.tolist(), orn, physicsClientId=cid)
    for j in range(pb.getNumJoints(body, physicsClientId=cid)):
        name = pb.getJointInfo(body, j, physicsClientId=cid)[1].decode()
        if pm.model.existJointName(name) and pm.model.joints[pm.model.getJointId(name)].nq == 1:
            pb.resetJointState(body, j, float(q[pm.robot.idx_q(name)]), physicsClientId=cid)
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for link in range(-1, pb.getNumJoints(body, physicsClientId=cid)):
        if not pb.getCollisionShapeData(body, link, physicsClientId=cid):
            continue
        a, b = pb.getAABB(body, link, physicsClientId=cid)
        lo, hi = np.minimum(lo, a), np.maximum(hi, b)
    return lo, hi


@pytest.mark.parametrize("posture", [Posture(1.0193), Posture(0.80), Posture(1.0, 0.9), Posture(0.9, 0.0, None, "folded"),
                                     Posture(0.95, 1.2, 0.3, "standard", 0.3)])
def test_bounds_match_pybullet(pm, bullet, posture):
    q, ok = pm.pose(posture)
    assert ok
    b = pm.bounds(q)
    lo, hi = bullet_bounds(bullet, pm, q)
    # PyBullet's link AABBs are world boxes around rotated local boxes of the collision shapes
    # (plus a few mm of collision margin): they contain the exact vertex bounds and exceed them
    # by a few centimetres at most.
    ours_lo = np.array([b.x_min_m, b.y_min_m, b.z_min_m])
    ours_hi = np.array([b.x_max_m, b.y_max_m, b.z_max_m])
    assert np.all(lo <= ours_lo + 0.005) and np.all(hi >= ours_hi - 0.005)
    assert np.all(ours_lo - lo < 0.04) and np.all(hi - ours_hi < 0.04)


def test_pose_puts_soles_flat_on_the_floor(pm):
    for p in (Posture(0.85), Posture(0.9, step_length_m=0.3)):
        q, ok = pm.pose(p)
        assert ok
        for side, dx in (("left", p.step_length_m / 2), ("right", -p.step_length_m / 2)):
            T = pm.robot.frame_pose(q, pm.sole[side])
            assert abs(T[2, 3]) < 1e-3 and abs(T[0, 3] - dx) < 1e-3
            assert np.allclose(T[:3, :3], np.eye(3), atol=2e-3)
        assert abs(q[2] - p.waist_height_m) < 1e-12


def test_lower_waist_is_lower_and_loads_the_knee_more(pm):
    q1, _ = pm.pose(Posture(1.0))
    q2, _ = pm.pose(Posture(0.8))
    assert pm.bounds(q1).height_m - pm.bounds(q2).height_m == pytest.approx(0.2, abs=0.01)
    assert pm.knee_torque_nm(q2) > pm.knee_torque_nm(q1) > 0


def test_knee_torque_is_weight_times_lever(pm):
    """Independent check: the whole robot's weight at its CoM, less the shank and foot (their own
    CoM from Pinocchio's subtree quantities, expressed in the knee frame), about the knee's y axis."""
    import pinocchio as pin

    q, _ = pm.pose(Posture(0.85))
    jk = pm.model.getJointId(pm.knee["left"])
    c = pin.centerOfMass(pm.model, pm.data, q, True).copy()
    M, ms = pm.data.mass[0], pm.data.mass[jk]
    knee = pm.data.oMi[jk]
    cs = knee.act(pm.data.com[jk])  # pin 4.1: subtree CoMs in the joint's own frame
    assert cs[2] < knee.translation[2] and abs(cs[2] - 0.5 * knee.translation[2]) < 0.15  # shank + foot
    c_up = (M * c - ms * cs) / (M - ms)
    axis = knee.rotation[:, 1]
    tau = axis @ np.cross(c_up - knee.translation, np.array([0, 0, -9.81 * (M - ms)]))
    assert abs(abs(tau) - pm.knee_torque_nm(q)) < 1e-6 * max(1.0, abs(tau))
    assert pm.knee_torque_nm(q) == pytest.approx((M - ms) * 9.81 * abs(c_up[0] - knee.translation[0]), rel=0.01)


def test_talos_envelope_numbers():
    env = robot_envelope("talos")
    s = env.summary()
    assert s["standard_height_m"] == pytest.approx(1.693, abs=0.01)
    assert s["standard_waist_height_m"] == pytest.approx(1.019, abs=0.005)
    assert s["narrowest_width_m"] < s["standard_width_m"] - 0.3
    assert env.lowest_waist_height_m < env.standard_waist_height_m - 0.2
    # the rules hold at the lowest height and break just below it
    pm = PostureModel(load_robot("talos"), EnvelopeConfig())
    q, ok = pm.pose(Posture(env.lowest_waist_height_m))
    assert ok and pm.within_limits(q) is None
    assert env.knee_torque_nm[0] <= 0.8 * 300 + 1e-6
    assert pm.max_step_length_m(env.lowest_waist_height_m) >= 0.05
    below = env.lowest_waist_height_m - 0.01
    q, ok = pm.pose(Posture(below))
    assert (pm.within_limits(q) is not None or pm.knee_torque_nm(q) > 240 or pm.max_step_length_m(below) < 0.05)
    # widths along the narrowing path decrease; the cache returns the same numbers
    w = env.width_m.max(axis=0)
    assert np.all(np.diff(w) < 0)
    assert robot_envelope("talos").summary() == s


def test_narrowing_path_is_monotone():
    arms = ["standard", "standard", "standard", "folded", "folded"]
    widths = np.array([1.0, 0.9, 0.7, 0.8, 0.6])
    assert narrowing_path(arms, widths) == [0, 1, 2, 4]


def test_numeric_envelope():
    e = NumericEnvelope(name="hrp2", standard_waist_height_m=0.7, standard_height_m=1.5, lowest_waist_height_m=0.4,
                        width_postures=(NumericWidthPosture(0, "standard", 0.75),
                                        NumericWidthPosture(0.8, "standard", 0.6))).envelope()
    assert e.standard_height_m == 1.5 and e.lowest_height_m == pytest.approx(1.2)
    assert e.waist_for_height(1.3) == pytest.approx(0.5)
    assert e.waist_for_height(1.1) is None
    assert e.narrowest_width_m == 0.6
