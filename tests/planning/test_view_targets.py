"""What the cameras must observe for a plan to go on: where the footstep placement stalled on a
posture change, the unobserved cells of the postures in between that change (the arms' and
waist's arc), besides the path's bodies ahead. Synthetic maps made here."""

import numpy as np
import pytest

from voxwalk.formats.plan import StopKind
from voxwalk.planning.footsteps import STALL_MARK
from voxwalk.mapping.grid import GridSpec
from voxwalk.planning.navigate import NavConfig, navigator
from voxwalk.planning.synthetic import scene_map
from voxwalk.planning.transitions import changes_upper_body
from voxwalk.planning.view_targets import VIEW_MAX_POINTS, change_targets, merge_targets
from voxwalk.robot.config import load_robot
from voxwalk.robot.envelope import robot_envelope
from voxwalk.scene import SceneConfig

RES = 0.02


@pytest.fixture(scope="module")
def nav():
    robot = load_robot("talos")
    return navigator(robot, robot_envelope(robot), RES, NavConfig())


def open_floor_fs(nav):
    spec = GridSpec.from_bounds((-1.0, -1.6, 0.0), (3.0, 1.6, 2.0), RES)
    return nav.free_space(scene_map(SceneConfig(), spec, observations=3), (0.0, 0.0))


def column_y(fs):
    return fs.y0_m + (np.arange(fs.known.shape[2]) - fs.pad) * fs.res_m


def test_change_targets_are_the_unobserved_cells_of_the_postures_in_between(nav):
    body = nav.body
    a = body.classes[0]  # standard
    b = next(c for c in body.classes if c.arms == "folded" and abs(c.waist_height_m - a.waist_height_m) < 1e-6
             and abs(c.torso_yaw_rad) > 0.3)
    assert changes_upper_body(a, b)
    pose = (1.0, 0.0, 0.0)
    fs = open_floor_fs(nav)
    assert change_targets(nav.transitions, fs, pose, (a.index, b.index)) == []  # all observed free: nothing to see
    # beside the body (|y| > 0.30 m) nothing was observed, nor observed occupied
    side = np.abs(column_y(fs)) > 0.30
    fs.known[:, :, side] = 0.0
    pts = np.concatenate(change_targets(nav.transitions, fs, pose, (a.index, b.index)))
    assert len(pts) > 0 and np.all(pts[:, 3] == 1.0)  # needed here: full weight
    assert np.all(np.abs(pts[:, 1]) > 0.30 - 1e-6), "only the cells not observed free"
    assert pts[:, 2].min() >= 0 and pts[:, 2].max() <= max(a.height_m, b.height_m) + 0.1
    # the arc's reach: the cells lie within the change's own body image
    model = nav.transitions[0].model(a.index, b.index)
    reach = (model.images.max(axis=0) > 0).nonzero()
    half = max(np.abs(reach[1] - model.half_y).max(), np.abs(reach[0] - model.half_x).max()) * RES
    assert np.hypot(pts[:, 0] - pose[0], pts[:, 1] - pose[1]).max() <= half * np.sqrt(2) + RES
    # observed occupied there: looking again cannot help, no targets
    fs.margins = fs.optimistic.copy()
    fs.margins[:, :, side] = 0.0
    assert change_targets(nav.transitions, fs, pose, (a.index, b.index)) == []
    assert change_targets(None, fs, pose, (a.index, b.index)) == []  # no transition images: none


def test_merge_keeps_the_heaviest_targets_once():
    rng = np.random.default_rng(5)
    pts = rng.uniform(0, 2, (VIEW_MAX_POINTS + 50, 4)).round(3)
    pts[:, 3] = np.linspace(0.1, 1.0, len(pts)).round(3)
    out = np.asarray(merge_targets([pts, pts[:10]]))
    assert len(out) == VIEW_MAX_POINTS
    assert out[:, 3].min() >= np.sort(pts[:, 3])[-VIEW_MAX_POINTS] - 1e-9
    assert merge_targets([]) == []


def test_a_plan_stalled_on_a_posture_change_asks_to_see_its_arc(nav):
    """A corridor observed free only 0.40 m either side of the path (the standard body with its sway
    does not fit: the arms must fold and the waist twist) whose sides were never observed: the
    placement cannot fold the arms in time where the arc of the change lies in the unobserved
    sides, and the plan's view targets hold that arc, beside the robot, at full weight."""
    fs = open_floor_fs(nav)
    ys = column_y(fs)
    side = np.abs(ys) > 0.40
    fs.known[:, :, side] = 0.0
    from voxwalk.planning.navigate import Goal, NavState

    st = NavState.standing(0.0, 0.0, 0.0, nav.env.feet_spread_m)
    gm = scene_map(SceneConfig(), GridSpec.from_bounds((-1.0, -1.6, 0.0), (3.0, 1.6, 2.0), RES), observations=3)
    plan = nav.plan(gm, st, Goal(2.5, 0.0), fs)
    assert plan.stop.kind == StopKind.UNOBSERVED and f"{STALL_MARK} (0.00, 0.00) m" in plan.stop.reason
    assert plan.extra["change_targets"] > 0
    t = np.asarray(plan.extra["view_targets_m"])
    arc = t[t[:, 3] >= 1.0 - 1e-9]
    assert len(arc) and np.all(np.abs(arc[:, 1]) > 0.40 - 1e-6)  # in the unobserved sides
    assert np.hypot(arc[:, 0], arc[:, 1]).max() < 1.0  # beside the robot, where it stands
