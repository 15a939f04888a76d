"""GaitLimits loader and validation (no simulation), plus the measured Talos file's sanity."""

import pytest
import yaml

from voxwalk.errors import ConfigError, VoxwalkError
from voxwalk.robot.gait import GaitLimits, SwayEnvelope, gait_path, load_gait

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
    with pytest.raises(ConfigError, match="no measurement for step type 'turn'"):
        g.sway_for("turn", "standard")


@pytest.mark.parametrize("change, message", [
    ({"max_forward_step_m": -0.1}, r"max_forward_step_m: expected"),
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


def test_measured_talos_file():
    """The committed file (benchmarks/gait.py --write) loads and holds plausible numbers."""
    if not gait_path("talos").is_file():
        pytest.skip("configs/robots/talos_gait.yaml not measured yet")
    g = load_gait("talos")
    assert g.robot == "talos"
    assert 0.1 <= g.max_forward_step_m <= 0.45
    assert g.min_feet_spread_m < g.nominal_feet_spread_m
    assert set(g.limits_by_posture) == {"standard", "ducked"}
    assert g.limits_by_posture["ducked"].waist_height_m < g.limits_by_posture["standard"].waist_height_m
    for kind in g.sway:
        for env in g.sway[kind].values():
            assert isinstance(env, SwayEnvelope)
            assert env.pelvis_left_m >= g.sway_margin_m - 1e-9
