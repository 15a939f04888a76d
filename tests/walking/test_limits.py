"""The walker and the planner read one set of limits: the robot envelope's lowest waist and reach."""

import math

import numpy as np
import pytest

from voxwalk.errors import VoxwalkError
from voxwalk.formats.plan import Plan, Pose2D, Step
from voxwalk.robot.config import load_robot
from voxwalk.robot.envelope import robot_envelope
from voxwalk.robot.model import load_model
from voxwalk.walking.config import WalkConfig, load_walk_config, step_limits
from voxwalk.walking.spec import spec_to_plan
from voxwalk.walking.wholebody import check_steps, initial_stance, kinematic_check


@pytest.fixture(scope="module")
def robot():
    return load_robot("talos")


def _one_step(robot, waist_height_m: float, step_length_m: float):
    """A left step ``step_length_m`` ahead of the right foot (feet apart along x), at the given waist."""
    m = load_model(robot)
    probe = Plan("talos", Pose2D(0, 0), 1.0, ())
    left, right, _ = initial_stance(m, probe)
    st = Step(index=0, swing_foot="left", foot=Pose2D(float(right[0]) + step_length_m, float(left[1])),
              single_support_s=0.8, double_support_s=0.2, waist_height_m=waist_height_m)
    return (st,), left, right


def test_walker_limits_are_the_envelopes(robot):
    env = robot_envelope("talos")
    cfg = load_walk_config("talos")
    lim = step_limits(cfg)
    assert lim.min_waist_height_m == env.lowest_waist_height_m
    for h in np.linspace(env.lowest_waist_height_m, env.standard_waist_height_m, 7):
        reach = math.hypot(env.step_length_limit_m(h), env.feet_spread_m)
        assert lim.max_step_length_m(h) == pytest.approx(min(reach, cfg.max_step_length_m), abs=1e-9)
    # an explicit number still wins over the envelope's lowest waist
    assert step_limits(WalkConfig(min_waist_height_m=0.9, envelope_robot="talos")).min_waist_height_m == 0.9
    with pytest.raises(VoxwalkError, match="min_waist_height_m"):
        step_limits(WalkConfig())


def test_walker_accepts_exactly_the_planners_lowest_waist_and_longest_step(robot):
    env = robot_envelope("talos")
    cfg = load_walk_config("talos")
    h = env.lowest_waist_height_m
    reach = env.step_length_limit_m(h)
    steps, left, right = _one_step(robot, h, reach - 1e-3)
    check_steps(steps, left, right, cfg)
    steps, left, right = _one_step(robot, h - 0.01, reach - 1e-3)
    with pytest.raises(VoxwalkError, match=r"steps\[0\].*waist_height_m"):
        check_steps(steps, left, right, cfg)
    steps, left, right = _one_step(robot, h, reach + 0.01)
    with pytest.raises(VoxwalkError, match=r"steps\[0\].*max_step_length_m"):
        check_steps(steps, left, right, cfg)


def test_walker_legs_follow_the_longest_step_at_the_lowest_waist(robot):
    """The walker's own leg IK over the whole pattern (kinematic check) at the envelope's lowest
    waist with the envelope's longest step there: the planner's extreme is walkable."""
    env = robot_envelope("talos")
    h = env.lowest_waist_height_m
    reach = math.floor(env.step_length_limit_m(h) * 1e4) / 1e4
    spec = {"format": "voxwalk-walk-spec", "step_length_m": reach, "max_height_change_m": 0.4,
            "segments": [{"distance_m": 3 * reach, "waist_height_m": round(h + 5e-5, 4)}]}
    plan = spec_to_plan(spec, robot)
    m = load_model(robot)
    left, right, z0 = initial_stance(m, plan)
    cfg = load_walk_config("talos")
    check_steps(plan.steps, left, right, cfg)
    assert min(s.waist_height_m for s in plan.steps) == pytest.approx(h, abs=1e-4)
    assert kinematic_check(m, cfg, plan.steps, left, right, z0) > 0
