"""GaitLimits loader and validation (no simulation), plus the measured Talos file's sanity."""

import pytest
import yaml

from voxwalk.errors import ConfigError, VoxwalkError
from voxwalk.robot.gait import GaitLimits, SwayEnvelope, class_sway_m, gait_from_dict, gait_path, load_gait

GOOD = {
    "robot": "toy",
    "max_forward_step_m": 0.2, "max_backward_step_m": 0.1, "max_side_step_m": 0.1, "max_turn_step_rad": 0.2,
    "nominal_feet_spread_m": 0.17, "min_feet_spread_m": 0.10, "safety_factor": 0.8, "sway_margin_m": 0.01,
    "limits_by_posture": {
        "standard": {"waist_height_m": 1.02, "max_forward_step_m": 0.3, "max_backward_step_m": 0.1,
                     "max_side_step_m": 0.15, "max_turn_step_rad": 0.3},
        "ducked": {"waist_height_m": 0.70, "max_forward_step_m": 0.2, "max_backward_step_m": 0.1,
                   "max_side_step_m": 0.1, "max_turn_step_rad": 0.2},
    },
    "max_forward_step_by_waist": [[0.70, 0.02], [0.80, 0.10], [1.02, 0.32]],
    "sway": {
        "side": {"standard": {"pelvis_left_m": 0.05, "pelvis_right_m": 0.09, "body_left_m": 0.06},
                 "ducked": {"pelvis_left_m": 0.07, "pelvis_right_m": 0.04, "body_right_m": 0.02}},
        "forward": {"standard": {"pelvis_forward_m": 0.06, "body_left_m": 0.03}},
    },
}


def write(tmp_path, data, name="toy_gait.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data))
    return p


def test_loads_and_queries(tmp_path):
    g = load_gait("toy", write(tmp_path, GOOD))
    assert isinstance(g, GaitLimits)
    assert g.limits_for("ducked").max_forward_step_m == 0.2
    assert g.limits_for("twisted_folded").max_forward_step_m == g.max_forward_step_m  # falls back to the top level
    assert g.sway_for("side", "standard").pelvis_right_m == 0.09
    # posture not measured for that step type: the worst over the measured postures
    s = g.sway_for("side", "twisted_folded")
    assert (s.pelvis_left_m, s.pelvis_right_m, s.body_left_m, s.body_right_m) == (0.07, 0.09, 0.06, 0.02)
    assert g.lateral_margin_m("standard") == (0.06, 0.0)
    assert g.lateral_margin_m("standard", "pelvis") == (0.05, 0.09)
    assert g.max_forward_step_at(0.75) == pytest.approx(0.06)
    assert g.max_forward_step_at(0.5) == pytest.approx(0.02)
    assert g.max_forward_step_at(1.02) == pytest.approx(0.3)  # capped by the standard posture's limit
    with pytest.raises(ConfigError, match="no measurement for step type 'turn'"):
        g.sway_for("turn", "standard")


@pytest.mark.parametrize("change, message", [
    ({"max_forward_step_m": -0.1}, r"max_forward_step_m: expected"),
    ({"max_forward_step_by_waist": [[0.8, 0.1], [0.7, 0.2]]}, r"max_forward_step_by_waist\[1\]: expected"),
    ({"max_forward_step_by_waist": [[0.8]]}, r"max_forward_step_by_waist\[0\]: expected a list of 2"),
    ({"max_forward_step_m": "far"}, r"max_forward_step_m: expected a number"),
    ({"min_feet_spread_m": 0.3}, r"min_feet_spread_m: expected 0 < min_feet_spread_m <= nominal"),
    ({"safety_factor": 1.5}, r"safety_factor: expected a fraction"),
    ({"max_side_step_m": 0.2}, r"max_side_step_m: expected at most limits_by_posture.ducked"),
    ({"speed": 1}, r"unknown key 'speed'"),
    ({"sway": {"hop": {}}}, r"sway: expected step types"),
    ({"sway": {"side": {"standard": {"pelvis_left_m": -0.01}}}}, r"sway.side.standard.pelvis_left_m: expected"),
    ({"sway": {"side": {"standard": {"pelvis_up_m": 0.01}}}}, r"unknown key 'sway.side.standard.pelvis_up_m'"),
    ({"limits_by_posture": {"crawling": {}}}, r"limits_by_posture: expected postures"),
])
def test_bad_input_is_one_line_naming_the_file_and_key(tmp_path, change, message):
    p = write(tmp_path, {**GOOD, **change})
    with pytest.raises(VoxwalkError, match=message) as e:
        load_gait("toy", p)
    assert str(p) in str(e.value) and "\n" not in str(e.value)


def test_missing_file_and_wrong_robot(tmp_path):
    with pytest.raises(ConfigError, match="no gait file for robot 'nobody'"):
        load_gait("nobody")
    with pytest.raises(ConfigError, match="absent.yaml: no gait file"):
        load_gait("toy", tmp_path / "absent.yaml")


def _sway(left, right, fwd, back):
    return {"body_left_m": left, "body_right_m": right, "body_forward_m": fwd, "body_back_m": back}


def test_class_sway_interpolates_the_measured_postures():
    data = dict(GOOD, sway={
        "forward": {"standard": _sway(0.06, 0.09, 0.08, 0.07), "ducked": _sway(0.08, 0.09, 0.01, 0.02),
                    "twisted_folded": _sway(0.03, 0.12, 0.04, 0.09)},
        "turn": {"standard": _sway(0.08, 0.05, 0.01, 0.01), "ducked": _sway(0.09, 0.09, 0.01, 0.02),
                 "twisted_folded": _sway(0.04, 0.10, 0.01, 0.04)},
        "side": {"standard": _sway(0.30, 0.30, 0.30, 0.30)}})  # side steps are not in a body image's sway
    g = gait_from_dict(data)
    # at each measured posture: the largest over forward and turn steps (forward and back either way)
    assert class_sway_m(g, 1.02, 0.0) == pytest.approx((0.08, 0.09, 0.08))
    assert class_sway_m(g, 0.70, 0.0) == pytest.approx((0.09, 0.09, 0.02))
    assert class_sway_m(g, 1.02, 1.0) == pytest.approx((0.04, 0.12, 0.09))
    # halfway down: halfway between standard and ducked; beyond the measured waists: clamped
    assert class_sway_m(g, 0.86, 0.0) == pytest.approx((0.085, 0.09, 0.05))
    assert class_sway_m(g, 0.50, 0.0) == pytest.approx(class_sway_m(g, 0.70, 0.0))
    # ducked and folded (not measured): the larger of the two per side
    assert class_sway_m(g, 0.70, 1.0) == pytest.approx((0.09, 0.12, 0.09))
    with pytest.raises(ConfigError, match="none of the step types"):
        class_sway_m(g, 1.0, 0.0, step_types=("backward",))


def test_measured_talos_file():
    """The committed file (benchmarks/gait.py --write) loads and holds plausible numbers."""
    if not gait_path("talos").is_file():
        pytest.skip("configs/robots/talos_gait.yaml not measured yet")
    g = load_gait("talos")
    assert g.robot == "talos"
    assert 0.1 <= g.limits_for("standard").max_forward_step_m <= 0.45
    assert g.max_forward_step_m <= g.limits_for("ducked").max_forward_step_m
    assert g.min_feet_spread_m < g.nominal_feet_spread_m
    assert set(g.limits_by_posture) == {"standard", "ducked", "twisted_folded"}
    assert g.limits_for("twisted_folded").arms == "folded"
    assert g.limits_by_posture["ducked"].waist_height_m < g.limits_by_posture["standard"].waist_height_m
    for kind in g.sway:
        for env in g.sway[kind].values():
            assert isinstance(env, SwayEnvelope)
            assert env.pelvis_left_m >= g.sway_margin_m - 1e-9


def _bench():
    import importlib.util

    from tests.conftest import ROOT

    spec = importlib.util.spec_from_file_location("bench_gait", ROOT / "benchmarks" / "gait.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("kind, size", [("forward", 0.3), ("backward", 0.2), ("side", 0.15), ("turn", 0.4)])
def test_benchmark_plans_are_what_they_claim(kind, size):
    """The hand-written plans of benchmarks/gait.py: every step has the claimed size (landing foot
    vs support foot in the support foot's frame), the feet end together, the walker accepts them."""
    import math

    import numpy as np

    from voxwalk.walking.config import WalkConfig
    from voxwalk.walking.wholebody import check_steps

    b = _bench()
    post = {"waist_height_m": 1.0, "torso_yaw_rad": 0.0, "arms": "standard"}
    plan, n_pre = b.build_plan(kind, size, post, 6, 0.085)
    assert n_pre == 0 and len(plan.steps) >= 6
    feet = {"left": (0.0, 0.085, 0.0), "right": (0.0, -0.085, 0.0)}
    sizes = []
    for st in plan.steps:
        sup = feet["right" if st.swing_foot == "left" else "left"]
        old = feet[st.swing_foot]
        c, s = math.cos(sup[2]), math.sin(sup[2])
        dx, dy = st.foot.x_m - sup[0], st.foot.y_m - sup[1]
        fwd, lat = c * dx + s * dy, -s * dx + c * dy
        if kind in ("forward", "backward"):
            sizes.append(abs(fwd))
        elif kind == "side":
            sizes.append(abs(st.foot.y_m - old[1]))
        else:
            sizes.append(abs(st.foot.yaw_rad - old[2]))
        if kind == "side":  # the outer foot widens the spread, the other one closes it again
            assert min(abs(abs(lat) - 0.17), abs(abs(lat) - 0.17 - size)) < 1e-9
        elif kind == "turn":  # both feet on the circle about the feet centre
            d = math.hypot(dx, dy)  # 0.17 with the feet parallel, 0.17 cos(size / 2) while turned apart
            assert min(abs(d - 0.17), abs(d - 0.17 * math.cos(size / 2))) < 1e-9
        else:
            assert abs(abs(lat) - 0.17) < 1e-9
        feet[st.swing_foot] = (st.foot.x_m, st.foot.y_m, st.foot.yaw_rad)
    assert max(sizes) == pytest.approx(size)
    l, r = np.array(feet["left"]), np.array(feet["right"])
    assert l[2] == pytest.approx(r[2])
    assert np.hypot(*(l[:2] - r[:2])) == pytest.approx(0.17)
    # the walking limits come from the robot's envelope (i13): a WalkConfig needs its robot
    check_steps(plan.steps, np.r_[0.0, 0.085, 0.0, 0.0], np.r_[0.0, -0.085, 0.0, 0.0],
                WalkConfig(envelope_robot="talos"))


@pytest.mark.slow
def test_short_side_step_walk_measures_sway():
    """One short walk through the benchmark's measurement (2 side steps of 0.10 m): it passes, the
    pelvis sways sideways by a few centimetres, and the upper body moves with it."""
    pytest.importorskip("pybullet")
    from voxwalk.robot.config import load_robot
    from voxwalk.robot.envelope import PostureModel
    from voxwalk.walking.config import load_walk_config

    b = _bench()
    robot = load_robot("talos")
    cfg = load_walk_config("talos", overrides={"video": False, "initial_hold_s": 0.3, "final_hold_s": 0.3})
    pm = PostureModel(robot)
    ub = b.UpperBody(pm)
    post = {"waist_height_m": pm.std_waist_height_m, "torso_yaw_rad": 0.0, "arms": "standard"}
    r = b.run_case("side", 0.10, post, 2, robot, cfg, pm, ub, 0.085, b.static_extents(pm, ub, post))
    assert r["ok"], r
    for side in ("left_m", "right_m"):
        assert 0.02 < r["pelvis"][side] < 0.15
        assert abs(r["body"][side] - r["pelvis"][side]) < 0.02
