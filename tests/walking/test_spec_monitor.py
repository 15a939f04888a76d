"""Walk specs -> plans, step validation, and the monitor's geometry (no simulation)."""

import numpy as np
import pytest

from voxwalk.errors import VoxwalkError
from voxwalk.formats.plan import Plan, Pose2D, Step, plan_from_json
from voxwalk.robot.config import load_robot
from voxwalk.robot.model import load_model
from voxwalk.sim.monitor import FallDetector, convex_hull, foot_rectangle, signed_distance_inside
from voxwalk.walking.config import WalkConfig, load_walk_config
from voxwalk.walking.spec import spec_to_plan
from voxwalk.walking.wholebody import check_steps, initial_stance


@pytest.fixture(scope="module")
def robot():
    return load_robot("talos")


def test_spec_to_plan_alternates_and_closes(robot):
    spec = {"format": "voxwalk-walk-spec", "step_length_m": 0.2, "max_height_change_m": 1.0,
            "segments": [{"distance_m": 1.0}, {"distance_m": 0.6, "waist_drop_m": 0.25, "arms": "folded"}]}
    plan = spec_to_plan(spec, robot)
    steps = plan.steps
    assert [s.swing_foot for s in steps[:4]] == ["left", "right", "left", "right"]
    assert steps[-1].foot.x_m == pytest.approx(1.6) and steps[-2].foot.x_m == pytest.approx(1.6)
    low = [s for s in steps if s.arms == "folded"]
    assert len(low) >= 3 and all(s.waist_height_m == pytest.approx(plan.initial_waist_height_m - 0.25) for s in low)
    # round trip through the plan.json contract
    again = plan_from_json(plan.to_json())
    assert again.steps == plan.steps


def test_spec_ramps_large_height_changes(robot):
    spec = {"format": "voxwalk-walk-spec", "step_length_m": 0.2, "max_height_change_m": 0.1,
            "segments": [{"distance_m": 0.4}, {"distance_m": 1.0, "waist_drop_m": 0.25}, {"distance_m": 0.8}]}
    z = np.array([s.waist_height_m for s in spec_to_plan(spec, robot).steps])
    assert np.all(np.abs(np.diff(np.r_[z[0], z])) <= 0.1 + 1e-9)
    assert z.min() == pytest.approx(z[0] - 0.25) and z[-1] == pytest.approx(z[0])


def test_spec_errors_name_the_key(robot):
    with pytest.raises(VoxwalkError, match="format"):
        spec_to_plan({"segments": []}, robot)
    with pytest.raises(VoxwalkError, match=r"segments\[0\]\.arms"):
        spec_to_plan({"format": "voxwalk-walk-spec", "segments": [{"distance_m": 1, "arms": "up"}]}, robot)


def _plan(robot, **step_kw):
    m = load_model(robot)
    base = dict(index=0, swing_foot="left", foot=Pose2D(0.2, 0.085), single_support_s=0.8, double_support_s=0.2,
                waist_height_m=1.0)
    base.update(step_kw)
    plan = Plan("talos", Pose2D(0, 0), 1.019, (Step(**base),))
    return plan, initial_stance(m, plan)


def test_impossible_steps_are_refused_naming_the_step(robot):
    cfg = load_walk_config("talos")
    plan, (l, r, z) = _plan(robot, foot=Pose2D(0.6, 0.085))
    with pytest.raises(VoxwalkError, match=r"steps\[0\].*max_step_length_m"):
        check_steps(plan.steps, l, r, cfg)
    plan, (l, r, z) = _plan(robot, waist_height_m=0.5)
    with pytest.raises(VoxwalkError, match=r"steps\[0\].*waist_height_m 0.500"):
        check_steps(plan.steps, l, r, cfg)
    plan, (l, r, z) = _plan(robot, foot=Pose2D(0.0, -0.05))
    with pytest.raises(VoxwalkError, match="collide"):
        check_steps(plan.steps, l, r, cfg)
    plan, (l, r, z) = _plan(robot)
    check_steps(plan.steps, l, r, cfg)  # a normal step passes


def test_walk_config_layers():
    cfg = load_walk_config("talos", overrides={"video": False, "k_com": None}, spec_overrides={"compensation": False})
    assert cfg.sim_urdf.endswith("_box.urdf")      # from configs/walk/talos.yaml
    assert cfg.video is False and cfg.compensation is False and cfg.k_com == WalkConfig().k_com


def test_support_polygon_geometry():
    a = foot_rectangle(0.0, 0.085, 0.0, 0.2, 0.1)
    b = foot_rectangle(0.2, -0.085, 0.0, 0.2, 0.1)
    hull = convex_hull(np.vstack([a, b]))
    assert len(hull) == 6  # two rectangles offset diagonally: a hexagon
    assert signed_distance_inside(np.array([0.1, 0.0]), hull) > 0
    assert signed_distance_inside(np.array([0.0, 0.085]), hull) == pytest.approx(0.05)
    assert signed_distance_inside(np.array([0.0, 0.2]), hull) == pytest.approx(-0.065)
    rot = foot_rectangle(0.0, 0.0, np.pi / 2, 0.2, 0.1)
    assert np.allclose(np.sort(np.abs(rot[:, 1])), [0.1] * 4)


def test_fall_detector():
    f = FallDetector(height_ratio=0.6, tilt_rad=0.7)
    assert not f.update(1.0, 1.0, 1.02, 0.1, 0.0, [])
    assert f.update(2.0, 1.0, 1.02, 0.0, -0.8, [])
    assert f.fell and f.time_s == 2.0 and "pitch" in f.cause
    g = FallDetector()
    assert g.update(0.5, 1.0, 1.0, 0.0, 0.0, ["arm_left_7_link"]) and "arm_left_7_link" in g.cause


def test_kinematic_check_refuses_unreachable_low_steps(robot):
    from voxwalk.walking.wholebody import kinematic_check

    m = load_model(robot)
    cfg = load_walk_config("talos")
    low = {"format": "voxwalk-walk-spec", "step_length_m": 0.15, "max_height_change_m": 0.2,
           "segments": [{"distance_m": 0.45, "waist_height_m": 0.72}]}
    plan = spec_to_plan(low, robot)
    l, r, z = initial_stance(m, plan)
    with pytest.raises(VoxwalkError, match=r"steps\[\d+\].*cannot follow.*leg_(left|right)_5_joint at its limit"):
        kinematic_check(m, cfg, plan.steps, l, r, z)
    ok = spec_to_plan(dict(low, segments=[{"distance_m": 0.45, "waist_height_m": 0.80}]), robot)
    assert kinematic_check(m, cfg, ok.steps, l, r, z) > 0
