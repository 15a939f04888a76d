"""Leg IK reaches its targets within 1 mm; c_err cancels a known arm motion."""

import numpy as np
import pytest

from voxwalk.robot.config import load_robot
from voxwalk.robot.model import load_model
from voxwalk.walking.compensation import CoMCompensator, UpperBodyMap
from voxwalk.walking.ik import LegIK, pose_xyz_yaw
from voxwalk.walking.pattern import UpperBody


@pytest.fixture(scope="module")
def model():
    return load_model(load_robot("talos"))


def test_leg_ik_reaches_random_targets(model):
    """Targets made by forward kinematics of random leg angles (reachable by construction)."""
    rng = np.random.default_rng(1)
    cfg = model.cfg
    ik = LegIK(model)
    q_std = model.standard_q()
    legs = list(cfg.joints.left_leg) + list(cfg.joints.right_leg)
    for _ in range(20):
        q_true = q_std.copy()
        for j in legs:
            i = model.idx_q(j)
            q_true[i] += rng.uniform(-0.25, 0.25)
        q_true[model.idx_q(cfg.joints.left_leg[3])] = rng.uniform(0.4, 1.6)   # knee
        q_true[model.idx_q(cfg.joints.right_leg[3])] = rng.uniform(0.4, 1.6)
        q_true[:3] += rng.uniform(-0.05, 0.05, 3)
        left = model.frame_pose(q_true, cfg.left_sole_frame)
        right = model.frame_pose(q_true, cfg.right_sole_frame)
        waist = model.frame_pose(q_true, cfg.base_link)
        res = ik.solve(q_std, waist, left, right)
        assert res.err_m < 1e-3 and res.err_rad < 1e-3
        # check independently with forward kinematics
        for frame, T in ((cfg.left_sole_frame, left), (cfg.right_sole_frame, right)):
            M = model.frame_pose(res.q, frame)
            assert np.linalg.norm(M[:3, 3] - T[:3, 3]) < 1e-3
            assert np.allclose(M[:3, :3], T[:3, :3], atol=1e-3)
        assert np.allclose(res.q[:3], waist[:3, 3])


def test_leg_ik_reports_unreachable_target(model):
    ik = LegIK(model)
    q = model.standard_q()
    res = ik.solve(q, pose_xyz_yaw([0, 0, 1.30], 0.0), pose_xyz_yaw([0, 0.085, 0], 0), pose_xyz_yaw([0, -0.085, 0], 0))
    assert res.err_m > 0.1


def test_com_compensation_cancels_arm_motion(model):
    um = UpperBodyMap(model)
    comp = CoMCompensator(model, um)
    cfg = model.cfg
    up = UpperBody(extra={"arm_right_2_joint": -1.4, "arm_right_1_joint": 1.4, "arm_left_2_joint": 1.4})
    c_err = comp.c_err(up)
    assert np.linalg.norm(c_err[:2]) > 0.01  # a real, known deviation (forward and left)
    ik = LegIK(model)
    q = model.standard_q()
    lf = model.frame_pose(q, cfg.left_sole_frame)
    rf = model.frame_pose(q, cfg.right_sole_frame)
    target = np.array([0.01, 0.0])
    for yaw in (0.0, 0.4):
        for compensate, expect_small in ((True, True), (False, False)):
            wxy = comp.waist_xy(target, yaw, up, compensate)
            res = ik.solve(q, pose_xyz_yaw([wxy[0], wxy[1], q[2]], yaw), lf, rf, um.q_indices(up))
            # CoM of the real whole-body posture vs the point-mass CoM the pattern wants
            d = np.linalg.norm(model.com(res.q)[:2] - target)
            if expect_small:
                assert d < 0.2 * np.linalg.norm(c_err[:2])  # only the legs' own change is left over
            else:
                assert d > 0.8 * np.linalg.norm(c_err[:2])


def test_upper_body_map_blends_and_clamps(model):
    um = UpperBodyMap(model)
    cfg = model.cfg
    a0, a1 = um.angles(UpperBody(fold=0.0)), um.angles(UpperBody(fold=1.0))
    for j, v in cfg.folded_arms.items():
        assert a1[j] == pytest.approx(v)
    half = um.angles(UpperBody(fold=0.5))
    j = "arm_left_4_joint"
    assert half[j] == pytest.approx(0.5 * (a0[j] + a1[j]))
    big = um.angles(UpperBody(torso_yaw_rad=10.0))
    assert big[cfg.joints.waist_yaw] == pytest.approx(model.model.upperPositionLimit[model.idx_q(cfg.joints.waist_yaw)])
