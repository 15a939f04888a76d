"""Final stops (no path, goal in an obstacle) must hold on the reading that counts a voxel as
occupied only after ``MovableConfig.final_min_observations`` observations (``voxwalk run`` with
stereo: ``nav.stereo_final_min_observations``): a stereo mismatch seen once does not end a run, and
the steps still keep clear of it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from voxwalk.formats.plan import FINAL_STOP_KINDS, StopKind
from voxwalk.mapping.grid import GridMap, GridSpec, Label
from voxwalk.online.nav_config import NavRunConfig, planner_config
from voxwalk.planning.freespace import confirmed_space
from voxwalk.planning.navigate import Goal, NavConfig, NavState, navigator
from voxwalk.planning.synthetic import scene_map
from voxwalk.robot.config import load_robot
from voxwalk.robot.envelope import robot_envelope
from voxwalk.scene import SceneConfig

RES = 0.02


@pytest.fixture(scope="module")
def navs():
    robot = load_robot("talos")
    env = robot_envelope(robot)
    stereo = planner_config(NavRunConfig(), stereo=True)
    return navigator(robot, env, RES, NavConfig()), navigator(robot, env, RES, stereo)


def open_map(lo=(-1.0, -1.2), hi=(4.0, 1.2)) -> GridMap:
    spec = GridSpec.from_bounds((lo[0], lo[1], 0.0), (hi[0], hi[1], 2.0), RES)
    return scene_map(SceneConfig(), spec, observations=3)


def box_mask(gm, x, y, z):
    """(nx, ny, nz) bool: voxel centres inside the (lo, hi) ranges x, y, z [m]."""
    c = [gm.spec.axis_centers(a) for a in range(3)]
    inside = [(ci > lo) & (ci < hi) for ci, (lo, hi) in zip(c, (x, y, z))]
    return inside[0][:, None, None] & inside[1][None, :, None] & inside[2][None, None, :]


def observe(gm, mask, n_views):
    gm.labels[mask], gm.cnt_occupied[mask], gm.cnt_vacant[mask] = Label.OBSERVED, n_views, 0


def start(nav):
    return NavState.standing(0.0, 0.0, 0.0, nav.env.feet_spread_m)


def test_stereo_runs_confirm_final_stops_and_exact_depth_does_not(navs):
    exact, stereo = navs
    assert NavRunConfig().stereo_final_min_observations == 2
    assert stereo.cfg.movable.final_min_observations == 2 and exact.cfg.movable.final_min_observations == 1
    gm = open_map()
    assert confirmed_space(gm, exact.free_space(gm, (0.0, 0.0)), exact.cfg.movable) is None
    fs = stereo.free_space(gm, (0.0, 0.0))
    conf = confirmed_space(gm, fs, stereo.cfg.movable)
    assert conf.known is fs.known and np.array_equal(conf.not_occupied, fs.not_occupied)


@pytest.mark.parametrize("n_views", [1, 2])
def test_a_goal_in_voxels_seen_once_is_not_refused_and_not_stepped_into(navs, n_views):
    """A blob of voxels at head height at the goal, observed occupied in ``n_views`` views: once,
    the goal is not refused (the plan walks towards it and stops before the blob, which its steps
    keep clear of); twice, the goal is refused as inside an obstacle."""
    _, nav = navs
    gm = open_map()
    blob = box_mask(gm, (2.9, 3.1), (-0.15, 0.15), (1.0, 1.3))
    observe(gm, blob, n_views)
    plan = nav.plan(gm, start(nav), Goal(3.0, 0.0))
    if n_views == 2:
        assert plan.stop.kind == StopKind.UNREACHABLE_GOAL and not plan.steps
        assert "unconfirmed_stop" not in plan.extra
        return
    assert plan.extra["unconfirmed_stop"]["kind"] == "unreachable_goal"
    assert plan.stop.kind not in FINAL_STOP_KINDS and plan.steps, plan.stop
    fs = nav.free_space(gm, (0.0, 0.0))
    for s in plan.steps:  # every step's body clear of the blob: clearance measured on its reading
        assert s.body_clearance_m is None or s.body_clearance_m >= -1e-6, s
    assert plan.stop.x_m < 3.0 - 0.1, "stops before the goal it cannot yet stand on"
    assert max(s.foot.x_m for s in plan.steps) < 3.0
    i, j = fs.index(3.0, 0.0)
    assert fs.not_occupied[0, i, j] < 1.1, "the margins' reading holds the blob from one observation on"


@pytest.mark.parametrize("n_views", [1, 2])
def test_a_wall_seen_once_does_not_make_a_final_no_path(navs, n_views):
    """A wall across the whole map between start and goal: seen in one view, the run goes on (the
    plan walks up to the wall, not through it); seen twice, no path."""
    _, nav = navs
    gm = open_map()
    observe(gm, box_mask(gm, (1.9, 2.0), (-5.0, 5.0), (0.05, 2.0)), n_views)
    plan = nav.plan(gm, start(nav), Goal(3.0, 0.0))
    if n_views == 2:
        assert plan.stop.kind == StopKind.NO_PATH
        return
    assert plan.extra["unconfirmed_stop"]["kind"] == "no_path" and plan.stop.kind not in FINAL_STOP_KINDS
    feet_x = [s.foot.x_m for s in plan.steps]
    assert not feet_x or max(feet_x) < 1.9, "no foot beyond the wall"
    for s in plan.steps:
        assert s.body_clearance_m is None or s.body_clearance_m >= -1e-6, s


def test_final_min_observations_is_checked():
    from voxwalk.config import FieldError
    from voxwalk.planning.movable import MovableConfig

    with pytest.raises(FieldError, match="final_min_observations"):
        MovableConfig(final_min_observations=0)
    with pytest.raises(FieldError, match="stereo_final_min_observations"):
        NavRunConfig(stereo_final_min_observations=0)
    assert dataclasses.replace(MovableConfig(), final_min_observations=3).final_min_observations == 3
