"""The one leg IK, limits, knees and reach (robot/kinematics.py), each model owning its Data, and
the envelope cache reading back or recomputing."""

import json

import numpy as np
import pytest

from voxwalk.robot.cache import EnvelopeCache, envelope_key
from voxwalk.robot.config import load_robot
from voxwalk.robot.envelope import EnvelopeConfig, robot_envelope
from voxwalk.robot.kinematics import STANCE_IK, TRACKING_IK, Kinematics
from voxwalk.robot.model import load_model


@pytest.fixture(scope="module")
def kin():
    return Kinematics(load_model(load_robot("talos")))


def test_legs_and_knees_by_role(kin):
    cfg = load_robot("talos")
    for side in ("left", "right"):
        leg = kin.legs[side]
        assert leg.joints == tuple(getattr(cfg.joints, f"{side}_leg"))
        assert leg.knee == getattr(cfg.joints, f"{side}_knee") and leg.knee in leg.joints
        assert leg.sole_frame == getattr(cfg, f"{side}_sole_frame")
    assert kin.knee_limit_nm("left") == kin.knee_limit_nm("right") == 300.0


def test_each_model_owns_its_data():
    cfg = load_robot("talos")
    a, b = load_model(cfg), load_model(cfg)
    assert a.model is b.model                      # the URDF is parsed once
    assert a.data is not b.data                    # ... each user has its own Data
    assert Kinematics(a).data is not a.data


def test_stance_and_tracking_settings_reach_the_same_soles(kin):
    """Both users' settings of the one IK put the soles on the same targets: the stance (0.5 mm,
    free of the limits) and the walker's (1 um, clamped to the limits), warm-started from it."""
    q, ok = kin.stance(kin.q_std, 0.85, 0.2)
    assert ok
    q2 = q.copy()
    for side, dx in (("left", 0.1), ("right", -0.1)):
        target = kin.pin.SE3(np.eye(3), np.array([dx, kin.sole_y_m[side], 0.0]))
        sol = kin.solve_leg(q2, kin.legs[side], target, TRACKING_IK)
        assert sol.converged and sol.err_m < TRACKING_IK.tol_m
        assert np.all(q2[kin.legs[side].iq] >= kin.legs[side].lo) and np.all(q2[kin.legs[side].iq] <= kin.legs[side].hi)
    assert np.abs(q2 - q).max() < 5e-3            # the stance was already within 0.5 mm
    assert kin.within_limits(q, 0.05) is None


def test_limits_name_the_joint_and_reach_shrinks_with_the_waist(kin):
    q, _ = kin.stance(kin.q_std, 0.85)
    knee = kin.robot.idx_q(kin.legs["left"].knee)
    q[knee] = kin.hi[knee] + 0.1
    assert kin.within_limits(q, 0.05) == kin.legs["left"].knee
    reach = [kin.max_step_length_m(h, 0.05, 0.8) for h in (0.75, 0.80, 0.85)]
    assert reach[0] < reach[1] < reach[2]
    assert reach[0] == pytest.approx(robot_envelope("talos").step_length_limit_m(0.75), abs=0.03)
    assert STANCE_IK.max_dq_rad == 0.3 and TRACKING_IK.clamp_to_limits


def test_envelope_cache_reads_back_and_recomputes_a_broken_file(tmp_path):
    cfg = load_robot("talos")
    env = robot_envelope(cfg, cache=EnvelopeCache(tmp_path))
    path = tmp_path / f"talos-{envelope_key(cfg, EnvelopeConfig())}.json"
    assert path.is_file()
    again = EnvelopeCache(tmp_path).get(cfg, EnvelopeConfig())        # from the file
    assert again.summary() == env.summary()
    path.write_text("{not json")
    fresh = EnvelopeCache(tmp_path).get(cfg, EnvelopeConfig())        # broken file: recomputed
    assert fresh.summary() == env.summary()
    assert json.loads(path.read_text())["robot"] == "talos"
