"""The navigation loop's pure helpers: the stall detector and the no-progress stop."""

import math

import numpy as np
import pytest

from voxwalk.config import FieldError
from voxwalk.formats.plan import Plan, Pose2D, Stop, StopKind
from voxwalk.online.nav_config import NavRunConfig, idle_views, no_progress_stop, stalled


def test_steps_back_and_forth_are_a_stall_walking_on_is_not():
    rng = np.random.default_rng(0)
    # back and forth by up to 8 cm around (2, 1): every view moves, none gets anywhere
    jitter = [(2.0 + 0.08 * math.sin(k), 1.0 + 0.05 * rng.uniform(-1, 1)) for k in range(40)]
    assert not stalled(jitter[:29], 30, 0.15)  # fewer views than the window
    assert stalled(jitter, 30, 0.15)
    assert not stalled(jitter, 30, 0.05)
    walking = [(0.1 * k, 0.0) for k in range(40)]  # 10 cm per view
    assert not stalled(walking, 30, 0.15)
    # a stall that ends: the window slides past it
    assert not stalled(jitter[:20] + walking[:20], 30, 0.15)


def test_no_progress_stop_keeps_the_plans_kind():
    def plan(kind):
        return Plan(robot="r", start=Pose2D(0, 0, 0), initial_waist_height_m=0.8, steps=(),
                    stop=None if kind is None else Stop(1.0, "why", kind, 0.0))

    s = no_progress_stop(plan(StopKind.UNOBSERVED), 1.23456, -0.5, "stuck")
    assert s.kind == StopKind.UNOBSERVABLE and s.reason == "stuck: why" and s.x_m == 1.2346 and s.y_m == -0.5
    assert no_progress_stop(plan(StopKind.KINEMATICS), 0, 0, "x").kind == StopKind.KINEMATICS
    assert no_progress_stop(plan(None), 0, 0, "x").kind == StopKind.BLOCKED
    # plans that reach the goal on paper while the robot stays put: never a goal_reached stop
    g = no_progress_stop(plan(StopKind.GOAL_REACHED), 2.1, -0.6, "no progress")
    assert g.kind == StopKind.KINEMATICS and "did not move the robot" in g.reason
    # a final stop the planner held back (voxels observed too few times) stands once looking again
    # made no progress
    u = {"kind": "no_path", "reason": "no path: every way to the goal is blocked"}
    s = no_progress_stop(plan(StopKind.UNOBSERVED), 2.0, 0.1, "stuck", [None, u, None])
    assert s.kind == StopKind.NO_PATH and s.reason.startswith("stuck: no path: every way") and "observed fewer" in s.reason
    assert no_progress_stop(plan(StopKind.UNOBSERVED), 0, 0, "x", [None, None]).kind == StopKind.UNOBSERVABLE


def test_stall_fields_are_checked():
    with pytest.raises(FieldError, match="stall_views"):
        NavRunConfig(stall_views=1)
    with pytest.raises(FieldError, match="stall_radius_m"):
        NavRunConfig(stall_radius_m=float("nan"))


def test_views_walking_to_a_viewpoint_are_not_idle():
    """A view with no progress counts one more idle view, except while walking to a viewpoint (its
    first steps may only turn the robot round) or scanning; progress resets the count."""
    assert idle_views(3, False, False, False) == 4
    assert idle_views(3, False, True, False) == 0
    assert idle_views(3, False, False, True) == 0
    assert idle_views(3, True, False, False) == 0
