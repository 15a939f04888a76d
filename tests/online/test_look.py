"""Moving the body to look: viewpoints for space the robot cannot see from where it stands are
poses facing it beyond the stereo matcher's nearest depth, whose body fits the observed free
space and whose cameras see it; the walk there is planned on the known map."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from voxwalk.mapping.grid import GridMap, GridSpec, Label
from voxwalk.online.gaze import Gaze
from voxwalk.online.look import VIEW_RADII_M, _checker, moved_cameras, step_back_to_look, viewpoints
from voxwalk.online.nav_config import NavRunConfig, nav_state_after
from voxwalk.planning.navigate import NavConfig, NavState, navigator
from voxwalk.robot.config import load_robot
from voxwalk.robot.envelope import PostureModel, robot_envelope

RES = 0.02
NEAR_M = 1.0


def _camera_at(x, y, yaw, height=1.4, pitch_down=0.35):
    """world_from_cam of a camera above (x, y) looking along ``yaw``, pitched down."""
    look = np.array([math.cos(yaw) * math.cos(pitch_down), math.sin(yaw) * math.cos(pitch_down), -math.sin(pitch_down)])
    right = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
    down = np.cross(look, right)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([right, down, look])
    T[:3, 3] = (x, y, height)
    return T


@pytest.fixture(scope="module")
def run():
    robot = load_robot("talos")
    env = robot_envelope(robot)
    nav = navigator(robot, env, RES, NavConfig())
    # a room observed free everywhere (a ray crossed every voxel), a wall across at x = 3.2
    gm = GridMap.empty(GridSpec.from_bounds((-1.5, -2.0, 0.0), (3.5, 2.0, 2.0), RES), p_thd=0.5)
    zs = gm.spec.axis_centers(2)
    above = zs > 0.03
    gm.labels[:, :, above], gm.cnt_vacant[:, :, above] = Label.OBSERVED, 3
    wall = np.abs(gm.spec.axis_centers(0) - 3.2) < 0.05
    gm.labels[wall], gm.cnt_occupied[wall], gm.cnt_vacant[wall] = Label.OBSERVED, 3, 0
    fs = nav.free_space(gm, (0.0, 0.0))
    gaze = Gaze(NavRunConfig(), env, PostureModel(robot), robot, min_range_m=NEAR_M)
    gaze.grid = gm
    state = NavState.standing(0.0, 0.0, math.pi, env.feet_spread_m)
    # the robot faces away from the targets, along -x (its cameras: neck pitch down p, yaw left q)
    return SimpleNamespace(nav=nav, env=env, state=state, last_fs=fs, gaze=gaze, executed=[],
                           cam_pose=lambda p, q: _camera_at(-0.05, 0.0, math.pi + q, pitch_down=p), cfg=NavRunConfig())


TARGETS = np.array([[1.6, -0.3, 0.4, 1.0], [1.7, -0.2, 0.5, 1.0], [1.6, -0.4, 0.6, 0.5]])


def test_moved_cameras_follow_the_body():
    T0 = _camera_at(0.05, 0.0, 0.0)
    cam = moved_cameras(lambda p, q: T0, (0.0, 0.0, 0.0), (1.0, 2.0, math.pi / 2))
    assert cam(0, 0)[:3, 3] == pytest.approx([1.0, 2.05, 1.4])
    assert cam(0, 0)[:3, 2] == pytest.approx(_camera_at(0, 0, math.pi / 2)[:3, 2])


def test_viewpoints_face_the_targets_beyond_the_nearest_depth_and_see_them(run):
    assert run.gaze.best_view(run.cam_pose, TARGETS) is None, "looking away: not seen from here"
    vps = viewpoints(run, TARGETS)
    assert vps, "the open room has viewpoints"
    c = TARGETS[:, :3].mean(axis=0)
    radii = [NEAR_M + r for r in VIEW_RADII_M]
    ck_dist = [math.hypot(x, y) for x, y, _ in vps]
    assert ck_dist == sorted(ck_dist), "nearest to the robot first"
    for x, y, yaw in vps:
        d = math.hypot(x - c[0], y - c[1])
        assert min(abs(d - r) for r in radii) < 1e-6
        facing = math.atan2(c[1] - y, c[0] - x)
        assert abs(math.remainder(facing - yaw, 2 * math.pi)) < 1e-6
        assert x < 3.2 - 0.3, "not through the wall"
        cls, unk = _checker(run).best(x, y, yaw)
        assert cls >= 0 and not unk, "the body there fits the observed free space"
        assert run.gaze.best_view(moved_cameras(run.cam_pose, (0.0, 0.0, math.pi), (x, y, yaw)), TARGETS) is not None


def test_step_back_to_look_walks_towards_the_nearest_viewpoint(run):
    vp = viewpoints(run, TARGETS)[0]
    plan = step_back_to_look(run, TARGETS, 40)
    assert plan is not None and plan.steps and plan.extra["step_back_to_look"] == pytest.approx(list(vp), abs=1e-3)
    end = nav_state_after(plan, len(plan.steps)).body_pose
    start_d = math.hypot(vp[0], vp[1])
    assert math.hypot(end[0] - vp[0], end[1] - vp[1]) < min(0.15, start_d)
    assert plan.extra["viewpoint_reached"]
    short = step_back_to_look(run, TARGETS, 3)
    assert len(short.steps) == 3 and not short.extra["viewpoint_reached"]
    # the walk goes on to the same viewpoint (given as the goal) over the next views
    other = viewpoints(run, TARGETS)[-1]
    on = step_back_to_look(run, TARGETS, 3, goal=other)
    assert on.extra["step_back_to_look"] == pytest.approx(list(other), abs=1e-3)
