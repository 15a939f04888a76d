"""Navigation to a goal on synthetic maps made here (ground truth known): body images against a
NumPy reference, the path search's choices (detour vs duck), typed stops, unknown space not free,
footsteps inside the walker's limits, plan.json version 2."""

import math

import numpy as np
import pytest

from voxwalk.errors import VoxwalkError
from voxwalk.formats.plan import StopKind, load_plan, plan_from_json
from voxwalk.mapping.grid import GridMap, GridSpec, Label
from voxwalk.planning.navigate import Goal, NavConfig, NavState, navigator
from voxwalk.planning.synthetic import scene_map
from voxwalk.robot.config import load_robot
from voxwalk.robot.envelope import robot_envelope
from voxwalk.scene import Box, SceneConfig

RES = 0.02
BEAM_UNDERSIDE_M = 1.55


@pytest.fixture(scope="module")
def nav():
    robot = load_robot("talos")
    env = robot_envelope(robot)
    return navigator(robot, env, RES, NavConfig())


def gt_map(boxes, lo=(-1.0, -1.6), hi=(5.0, 1.6), top=2.0) -> GridMap:
    spec = GridSpec.from_bounds((lo[0], lo[1], 0.0), (hi[0], hi[1], top), RES)
    return scene_map(SceneConfig(boxes=tuple(boxes)), spec, observations=3)


def start_state(nav, x=0.0, y=0.0, yaw=0.0):
    return NavState.standing(x, y, yaw, nav.env.feet_spread_m)


def check_steps(nav, plan):
    """Feet never closer than the walker allows, no step longer than it executes, every step's
    body inside known free space (clearance >= 0, margins included)."""
    st = NavState.from_json(plan.extra["start_state"])
    feet = {"left": st.left, "right": st.right}
    for s in plan.steps:
        other = feet["right" if s.swing_foot == "left" else "left"]
        d = math.hypot(s.foot.x_m - other.x_m, s.foot.y_m - other.y_m)
        reach = math.hypot(nav.env.step_length_limit_m(s.waist_height_m), nav.env.feet_spread_m)
        assert 0.10 <= d <= min(0.40, reach) + 1e-6, (s, d)
        ahead = math.cos(other.yaw_rad) * (s.foot.x_m - other.x_m) + math.sin(other.yaw_rad) * (s.foot.y_m - other.y_m)
        assert s.step_length_m == pytest.approx(ahead, abs=1e-5), s
        feet[s.swing_foot] = s.foot
        if s.body_clearance_m is not None:
            assert s.body_clearance_m >= -1e-6, s


def test_compiled_first_fit_and_fits_match_numpy_reference(nav):
    rng = np.random.default_rng(3)
    body = nav.body
    layers, rows, cols = len(body.cfg.levels_m), 2 * body.radius_cells + 12, 2 * body.radius_cells + 14
    K = len(body.classes)
    n_diff = 0
    for trial in range(60):
        # free heights: mostly free, with seeded low blocks and unobserved holes
        free = np.full((layers, rows, cols), np.inf, np.float32)
        for _ in range(rng.integers(0, 6)):
            i, j = rng.integers(0, rows - 10), rng.integers(0, cols - 10)
            h = rng.uniform(0.0, 1.8)
            free[:, i:i + rng.integers(2, 30), j:j + rng.integers(2, 30)] = np.minimum(
                free[:, i:i + 1, j:j + 1], h)
        order = rng.permutation(K) if trial % 2 else np.arange(K)
        i, j, hb = rows // 2 + rng.integers(-3, 4), cols // 2 + rng.integers(-3, 4), int(rng.integers(0, 24))
        a = body.first_fit(free, i, j, hb, order)
        b = body.first_fit_numpy(free, i, j, hb, order)
        n_diff += a != b
        free2 = np.where(rng.random(free.shape) < 0.002, 0.0, free).astype(np.float32)
        c = nav.core.first_fit_with(free2, body, free, i, j, hb, order)
        both = nav.core.fits(free2, i, j, hb) & body.fits(free, i, j, hb)
        ok = both[order]
        n_diff += c != (int(order[int(np.argmax(ok))]) if ok.any() else -1)
        n_diff += not np.array_equal(body.fits_compiled(free, i, j, hb), body.fits(free, i, j, hb))
        n_diff += not np.array_equal(nav.core.fits_compiled(free2, i, j, hb), nav.core.fits(free2, i, j, hb))
    assert n_diff == 0


def test_body_images_match_the_envelope(nav):
    env, body = nav.env, nav.body
    std = body.classes[0]
    assert std.waist_height_m == pytest.approx(env.standard_waist_height_m, abs=1e-4)
    assert std.height_m == pytest.approx(env.standard_height_m, abs=0.03)
    assert std.width_m == pytest.approx(env.standard_width_m, abs=0.06)
    narrow = min(body.classes, key=lambda c: c.width_m)
    assert narrow.arms == "folded" and narrow.width_m < 0.65
    low = min(body.classes, key=lambda c: c.height_m)
    assert low.height_m == pytest.approx(env.lowest_height_m, abs=0.03)
    # the legs' cells are checked from the floor, the hands' from higher layers
    assert body.levels[0].max() >= 1 and body.levels[0][body.half_x, body.half_y] == 0


def test_each_posture_class_carries_the_sway_measured_for_it(nav):
    """With ``body.sway_from_gait`` the body images grow by the walker's measured sway of their own
    posture (configs/robots/talos_gait.yaml); by default by the config's one sway; the core body
    (what must be observed free) by none."""
    import dataclasses

    from voxwalk.planning.body import body_model
    from voxwalk.robot.gait import class_sway_m, load_gait

    cfg0 = nav.body.cfg
    assert all(c.sway_m == (cfg0.sway_left_m, cfg0.sway_right_m, cfg0.sway_forward_m) for c in nav.body.classes)
    gait = load_gait("talos")
    body = body_model(load_robot("talos"), nav.env, RES, dataclasses.replace(cfg0, sway_from_gait=True))
    u_max = max(len(nav.env.width_postures) - 1, 1)
    for c in body.classes:
        assert c.sway_m == pytest.approx(class_sway_m(gait, c.waist_height_m, c.u / u_max)), c
    std = body.classes[0]
    ducked = min(body.classes, key=lambda c: (c.waist_height_m, c.u))
    assert ducked.sway_m[2] < std.sway_m[2] - 0.03  # a ducked walk sways little along the heading
    assert all(c.sway_m == (0.0, 0.0, 0.0) for c in nav.core.classes)
    # the image's extent: the raw body plus the class's sway and margins, rounded up to whole cells
    img = body.images[std.index] > 0
    core = nav.core.images[std.index] > 0
    cfg, res = body.cfg, body.res_m
    grow_left = np.nonzero(img.any(axis=0))[0].max() - np.nonzero(core.any(axis=0))[0].max()
    want = math.ceil((std.sway_m[0] + cfg.side_margin_m) / res - 1e-9) - math.ceil(nav.core.cfg.side_margin_m / res - 1e-9)
    assert grow_left == want


def test_open_floor_reaches_the_goal_with_a_turn(nav):
    gm = gt_map([])
    plan = nav.plan(gm, start_state(nav), Goal(3.0, 0.8, math.pi / 2))
    assert plan.stop.kind == StopKind.GOAL_REACHED
    end = NavState.from_json(plan.extra["nav_state"])
    x, y, yaw = end.body_pose
    assert math.hypot(x - 3.0, y - 0.8) <= 0.10 + 1e-6
    assert abs(math.remainder(yaw - math.pi / 2, 2 * math.pi)) <= 0.2
    assert end.feet_together()
    assert all(s.waist_height_m == pytest.approx(nav.env.standard_waist_height_m, abs=1e-3) for s in plan.steps)
    check_steps(nav, plan)


def test_ducks_under_a_beam_that_spans_the_way(nav):
    beam = Box(center_m=(2.0, 0.0, BEAM_UNDERSIDE_M + 0.25), size_m=(1.0, 4.0, 0.5))
    plan = nav.plan(gt_map([beam]), start_state(nav), Goal(4.0, 0.0))
    assert plan.stop.kind == StopKind.GOAL_REACHED
    under = [s for s in plan.steps if 1.5 <= s.foot.x_m <= 2.5]
    assert under and max(s.robot_height_m for s in under) < BEAM_UNDERSIDE_M
    assert min(s.waist_height_m for s in plan.steps) < nav.env.standard_waist_height_m - 0.1
    check_steps(nav, plan)


def test_detours_around_a_beam_when_it_is_cheaper(nav):
    beam = Box(center_m=(2.0, 0.0, BEAM_UNDERSIDE_M + 0.25), size_m=(1.0, 1.6, 0.5))
    plan = nav.plan(gt_map([beam], lo=(-1.0, -3.0), hi=(5.0, 3.0)), start_state(nav), Goal(4.0, 0.0))
    assert plan.stop.kind == StopKind.GOAL_REACHED
    path = np.asarray(plan.extra["path"])
    assert np.abs(path[:, 1]).max() > 0.8 + 0.3  # went around the beam's end (|y| <= 0.8)
    # not ducked under it: passing below the beam takes the waist down by at least the standard
    # body's excess over the underside (0.14 m); near the beam's end the twist and its change may
    # take a few centimetres (a posture change is checked with every posture in between)
    duck_under_m = nav.env.standard_height_m - BEAM_UNDERSIDE_M
    assert min(s.waist_height_m for s in plan.steps) > nav.env.standard_waist_height_m - duck_under_m


def test_typed_stops_for_impossible_goals(nav):
    block = Box(center_m=(2.5, 0.0, 0.5), size_m=(1.0, 1.0, 1.0))
    gm = gt_map([block])
    inside = nav.plan(gm, start_state(nav), Goal(2.5, 0.0))
    assert inside.stop.kind == StopKind.UNREACHABLE_GOAL and not inside.steps
    outside = nav.plan(gm, start_state(nav), Goal(40.0, 0.0))
    assert outside.stop.kind == StopKind.UNREACHABLE_GOAL and "outside the map" in outside.stop.reason
    walls = [Box(center_m=(1.5, 1.0, 1.0), size_m=(3.6, 0.1, 2.0)), Box(center_m=(1.5, -1.0, 1.0), size_m=(3.6, 0.1, 2.0)),
             Box(center_m=(3.3, 0.0, 1.0), size_m=(0.1, 2.1, 2.0)), Box(center_m=(-0.5, 0.0, 1.0), size_m=(0.1, 2.1, 2.0))]
    dead = nav.plan(gt_map(walls), start_state(nav), Goal(4.2, 0.0))
    assert dead.stop.kind == StopKind.NO_PATH and not dead.steps
    with pytest.raises(VoxwalkError, match="goal x_m"):
        Goal(float("nan"), 0.0)


def test_unobserved_space_is_not_stepped_into(nav):
    gm = gt_map([])
    xs = gm.spec.axis_centers(0)
    far = xs > 2.0
    gm.labels[far] = Label.OUT_OF_VIEW
    gm.cnt_occupied[far] = 0
    gm.cnt_vacant[far] = 0
    plan = nav.plan(gm, start_state(nav), Goal(4.0, 0.0))
    assert plan.stop.kind == StopKind.UNOBSERVED
    assert plan.steps, "the observed part is walked"
    assert len(plan.extra["view_targets_m"]) > 0
    targets = np.asarray(plan.extra["view_targets_m"])
    assert targets[:, 0].min() > 2.0 - 0.05  # what must be looked at lies in the unobserved part
    end = NavState.from_json(plan.extra["nav_state"])
    # the body itself (0.2 m ahead of the feet centre) stays in observed space; only its sway
    # margin may reach into space not observed (and not observed occupied either)
    assert end.body_pose[0] < 2.0 - 0.15
    check_steps(nav, plan)


def test_replanning_from_a_mid_state_continues_to_the_goal(nav):
    from voxwalk.online.navigation import nav_state_after

    beam = Box(center_m=(2.0, 0.0, BEAM_UNDERSIDE_M + 0.25), size_m=(1.0, 4.0, 0.5))
    gm = gt_map([beam])
    first = nav.plan(gm, start_state(nav), Goal(4.0, 0.0))
    mid = nav_state_after(first, len(first.steps) // 2)
    again = nav.plan(gm, mid, Goal(4.0, 0.0), previous_path=first.extra["path"])
    assert again.stop.kind == StopKind.GOAL_REACHED
    assert again.extra["search"]["reused"]
    a = NavState.from_json(first.extra["nav_state"]).body_pose
    b = NavState.from_json(again.extra["nav_state"]).body_pose
    assert math.hypot(a[0] - b[0], a[1] - b[1]) < 0.1


def test_plan_json_version_2_roundtrip(nav, tmp_path):
    plan = nav.plan(gt_map([]), start_state(nav), Goal(1.0, 0.0))
    p = plan.save(tmp_path / "plan.json")
    back = load_plan(p)
    assert back.stop.kind == StopKind.GOAL_REACHED and len(back.steps) == len(plan.steps)
    assert back.steps[0].posture_class == plan.steps[0].posture_class
    d = plan.to_json()
    assert d["version"] == 2 and d["stop"]["kind"] == "goal_reached" and "path" in d
    d["version"] = 3
    with pytest.raises(VoxwalkError, match="version"):
        plan_from_json(d, "x.json")
    d["version"] = 2
    d["stop"]["kind"] = "teleported"
    with pytest.raises(VoxwalkError, match="stop.kind"):
        plan_from_json(d, "x.json")


def _unobserve(gm, mask3):
    gm.labels[mask3] = Label.OUT_OF_VIEW
    gm.cnt_occupied[mask3] = 0
    gm.cnt_vacant[mask3] = 0


def test_start_disks_free_only_where_the_cameras_looked_over(nav):
    """Within the body's reach the start is free a priori; out to the blind radius only in columns
    whose upper part was observed free (a wall never looked at stays unknown)."""
    from voxwalk.planning.freespace import seen_columns

    gm = gt_map([])
    spec = gm.spec
    xs, ys, zs = spec.axis_centers(0), spec.axis_centers(1), spec.axis_centers(2)
    r_free, r_seen = nav.cfg.start_free_radius_m, nav.cfg.start_seen_radius_m
    assert 0.4 < r_free < r_seen < 2.0
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    d = np.hypot(X, Y)
    # near field: nothing below 0.5 m observed anywhere within 1.8 m; behind the robot nothing at all
    _unobserve(gm, (d[..., None] < 1.8) & (zs[None, None, :] < 0.5))
    behind = (X < -0.3)
    _unobserve(gm, behind[..., None] & np.ones_like(zs, bool)[None, None, :])
    fs = nav.free_space(gm, (0.0, 0.0))
    known = fs.unpadded("known")
    ring = (d > r_free + 0.05) & (d < r_seen - 0.05)
    assert np.all(known[ring & ~behind] > 1.5), "looked-over columns in the blind ring are free"
    assert np.all(known[ring & behind] < 0.1), "columns never looked at stay unknown"
    assert np.all(known[(d < r_free - 0.05)] > 1.5), "the body's reach is free a priori"
    assert np.all(known[(d > r_seen + 0.05) & (d < 1.75)] < 0.1), "beyond the blind radius nothing is assumed"
    seen = seen_columns(gm, nav.cfg.movable, np.ones(known.shape, bool))
    assert not seen[behind].any() and seen[~behind].all()


def test_blind_radius_is_where_the_lowest_image_row_meets_the_floor():
    """The blind radius from the kinematics: the floor point at that distance ahead projects onto
    the image's last row with the neck pitched to its limit; 5 cm nearer it is below the image."""
    from voxwalk.planning.view import GAZE_LIMIT_MARGIN_RAD, nearest_floor_seen_m
    from voxwalk.robot.envelope import PostureModel, Posture

    robot = load_robot("talos")
    env = robot_envelope(robot)
    pm = PostureModel(robot)
    h = env.standard_waist_height_m
    r = nearest_floor_seen_m(pm, h)
    q, _ = pm.pose(Posture(h))
    iq = pm.robot.idx_q(robot.joints.neck_pitch)
    q[iq] = pm.hi[iq] - GAZE_LIMIT_MARGIN_RAD
    T = pm.robot.world_from_rig(q) @ robot.rig.rig_from_cam("left")
    cam = robot.rig.camera

    def row(dist):
        p = np.linalg.inv(T) @ np.array([dist, T[1, 3], 0.0, 1.0])
        return cam.K[1, 1] * p[1] / p[2] + cam.K[1, 2]

    assert 0.5 < r < 2.0
    assert row(r) == pytest.approx(cam.height_px - 0.5, abs=2.0)
    assert row(r - 0.05) > cam.height_px
    assert nearest_floor_seen_m(pm, env.lowest_waist_height_m) < r  # a lower head sees nearer floor


def test_nudged_strides_pass_a_gap_off_the_side_step_lattice(nav):
    """A wall with an opening that the folded body fits only a few centimetres off the start's
    lateral lattice (side steps of 0.1 m): the search shifts a stride sideways and passes. (With
    posture changes costed, ``change_cost_s`` 0.5, it turns sideways through the gap in the
    standard posture instead.)"""
    body = nav.body
    folded = [c for c in body.classes if c.arms == "folded" and c.waist_height_m == max(body.waist_levels_m)][0]
    img = body.images[folded.index]
    jj = np.nonzero(img.max(axis=0) > 0)[0]
    width = (jj.max() - jj.min() + 1) * RES
    gap = width    # the folded body with its sway and margins: fits only 0.05..0.08 m to the left
    centre = 0.05  # halfway between two lattice rows (0 and 0.1 m)
    wall = lambda name, y0, y1: Box(name, (2.0, (y0 + y1) / 2, 1.0), (0.1, y1 - y0, 2.0))  # noqa: E731
    boxes = [wall("l", centre + gap / 2, 1.6), wall("r", -1.6, centre - gap / 2)]
    plan = nav.plan(gt_map(boxes), start_state(nav), Goal(3.5, 0.0))
    assert plan.stop.kind == StopKind.GOAL_REACHED, plan.stop
    path = np.asarray(plan.extra["path"])
    at_wall = path[np.argmin(np.abs(path[:, 0] - 2.0))]
    assert 0.045 < at_wall[1] < 0.085, at_wall
    check_steps(nav, plan)


def test_posture_changes_cost_so_a_box_is_passed_wide_in_the_standard_posture(nav):
    """A box on the line with room beside it: with posture changes free the path passes close,
    twisted (1.26 rad), which the placement can then fail to follow (the box-on-the-line world with
    stereo); costed per ladder level (``change_cost_s`` 0.5 s; 0 by default) it goes round wider,
    untwisted, for a little more path."""
    boxes = [Box("box", (1.9, 0.1, 0.4), (0.5, 0.6, 0.8))]
    gm = gt_map(boxes)
    assert nav.cfg.change_cost_s == 0.0
    costed = navigator(load_robot("talos"), nav.env, RES, NavConfig(change_cost_s=0.5))
    plans = {"free": nav.plan(gm, start_state(nav), Goal(3.6, 0.0)),
             "costed": costed.plan(gm, start_state(costed), Goal(3.6, 0.0))}
    twist = {k: max(abs(s.torso_yaw_rad or 0.0) for s in p.steps) for k, p in plans.items()}
    wide = {k: float(np.abs(np.asarray(p.extra["path"])[:, 1]).max()) for k, p in plans.items()}
    assert all(p.stop.kind == StopKind.GOAL_REACHED for p in plans.values())
    assert twist["free"] > 1.0 and twist["costed"] < 0.1, twist
    assert wide["costed"] > wide["free"] + 0.15, wide
    check_steps(costed, plans["costed"])


def test_pose_between_heading_bins_is_checked_with_both(nav):
    """Off a bin's heading the cheapest class must fit the body images of both neighbouring bins
    (the compiled two-bin search agrees with the per-class fits of both)."""
    from voxwalk.planning.search import PoseChecker

    rng = np.random.default_rng(11)
    boxes = [Box(f"b{k}", (rng.uniform(0.5, 3.5), rng.uniform(-1.2, 1.2), rng.uniform(0.2, 1.6)),
                 (rng.uniform(0.1, 0.5), rng.uniform(0.1, 0.5), rng.uniform(0.1, 0.4))) for k in range(12)]
    fs = nav.free_space(gt_map(boxes), (0.0, 0.0))
    ck = PoseChecker(fs, nav.body, nav.class_cost, nav.time_per_m, 1.0, nav.core)
    w = 2 * math.pi / nav.body.cfg.heading_bins
    n_two = n_fit = 0
    for _ in range(150):
        x, y = rng.uniform(0.5, 3.5), rng.uniform(-1.0, 1.0)
        yaw = (rng.integers(0, nav.body.cfg.heading_bins) + rng.uniform(0.2, 0.8)) * w
        hbs = ck.bins(yaw)
        assert len(hbs) == 2
        n_two += 1
        ok_k, ok_o = ck.fits(x, y, yaw)
        cls, unk = ck.best(x, y, yaw)
        order = ck.order
        want = (int(order[np.argmax(ok_k[order])]), False) if ok_k.any() else \
            ((int(order[np.argmax(ok_o[order])]), True) if ok_o.any() else (-1, False))
        assert (cls, unk) == want
        n_fit += cls >= 0
        i, j = fs.index(x, y)
        for hb in hbs:  # a fit at both bins is a fit at each
            if cls >= 0 and not unk:
                assert nav.core.fits(fs.known, i, j, hb)[cls] and nav.body.fits(fs.optimistic, i, j, hb)[cls]
    assert n_two == 150 and 0 < n_fit < 150
    assert ck.bins(0.0) == (0,) and len(ck.bins(0.5 * w)) == 2


def test_blind_disk_around_the_robot_stops_at_an_overhangs_underside(nav):
    """Around the robot (not the start) the columns looked over are free a priori (HIDDEN and never
    seen voxels too: behind its own legs and arms, above the view), but within 1.5 m of an
    observed overhang (1.0 m) only up to its underside (its depth beyond the front edge is unknown)."""
    gm = gt_map([], lo=(2.0, -1.0), hi=(5.0, 1.0))
    zs, xs = gm.spec.axis_centers(2), gm.spec.axis_centers(0)
    low, mid, top = zs < 0.4, (zs >= 0.4) & (zs < 1.2), zs >= 1.2
    for k_sel, lab in ((low, Label.HIDDEN), (top, Label.OUT_OF_VIEW)):
        m = np.broadcast_to(k_sel[None, None, :], gm.spec.shape)
        gm.labels[m], gm.cnt_occupied[m], gm.cnt_vacant[m] = lab, 0, 0
    assert (gm.cnt_vacant[:, :, mid] > 0).all()
    around = np.ones(gm.spec.shape[:2], bool)
    known = nav.free_space(gm, None, None, around).unpadded("known")
    assert np.all(known > 1.9), "no overhang: whole columns looked over"
    # an overhang's front face, measured: occupied at 1.2 m and up over observed free space (x < 2.1)
    face = (xs < 2.1)[:, None, None] & top[None, None, :] & np.ones(gm.spec.shape, bool)
    gm.labels[face], gm.cnt_occupied[face] = Label.OBSERVED, 3
    known = nav.free_space(gm, None, None, around).unpadded("known")
    near, far = (xs > 2.15) & (xs < 2.1 + 0.9), xs > 2.1 + 1.1
    assert np.allclose(known[near], 1.19, atol=0.03), "up to the underside near it"
    assert np.all(known[far] > 1.9)
    assert np.all(nav.free_space(gm, None).unpadded("known")[near] < 0.1), "without the disk nothing is free"


def test_blind_disk_is_not_capped_by_a_wall_face_measured_in_front_of_itself(nav, monkeypatch):
    """A board standing on the floor (x 2.59..2.66, observed occupied from the floor up), whose face
    stereo measured one voxel in front of itself from 0.3 m up while the rays to its foot passed
    under (x 2.58: occupied over a free run): the face of a wall, not an overhang, so the blind disk
    around the robot (observed free below 0.4 m only) is not capped at 0.29 m (on nav/gates_walled
    with stereo that left a posture change's knee sweep unobserved 0.9 m from gate 1). A true
    overhang beside it still caps the disk at its underside."""
    import voxwalk.planning.freespace as F

    gm = gt_map([], lo=(1.0, -1.0), hi=(3.0, 1.0))
    zs, xs = gm.spec.axis_centers(2), gm.spec.axis_centers(0)
    cols = lambda sel: sel[:, None, None] & np.ones(gm.spec.shape, bool)  # noqa: E731
    board = cols((xs > 2.59) & (xs < 2.66))
    gm.labels[board], gm.cnt_occupied[board], gm.cnt_vacant[board] = Label.OBSERVED, 3, 0
    front = cols(np.abs(xs - 2.58) < 0.011) & (zs > 0.3)[None, None, :]
    gm.labels[front], gm.cnt_occupied[front], gm.cnt_vacant[front] = Label.OBSERVED, 3, 0
    near = (xs > 1.8) & (xs < 2.25)
    unseen = cols(near) & (zs > 0.4)[None, None, :]
    gm.labels[unseen], gm.cnt_occupied[unseen], gm.cnt_vacant[unseen] = Label.OUT_OF_VIEW, 0, 0
    k = F.overhang_bottoms(gm.labels, gm.cnt_occupied, gm.cnt_vacant, float(gm.p_thd),
                           int(np.searchsorted(zs, F.OVERHANG_MIN_M)), int(Label.OBSERVED))
    assert (k[np.abs(xs - 2.58) < 0.011] >= 0).all(), "column by column the measured face looks like an overhang"
    around = np.ones(gm.spec.shape[:2], bool)
    known = nav.free_space(gm, None, None, around).unpadded("known")
    assert np.all(known[near] > 1.9), "whole columns looked over: no cap from a wall's face"
    with monkeypatch.context() as m:
        m.setattr(F, "face_of_a_wall", lambda gm, cfg, window, bottoms: np.zeros(bottoms.shape, bool))
        capped = nav.free_space(gm, None, None, around).unpadded("known")
    assert np.allclose(capped[near], 0.41, atol=0.03), "taken for an overhang, the face capped the disk"
    # a slab at 1.2 m over observed free space beside the board (x 2.3..2.5): an overhang, still capping
    slab = cols((xs > 2.3) & (xs < 2.5)) & ((zs > 1.2) & (zs < 1.3))[None, None, :]
    gm.labels[slab], gm.cnt_occupied[slab], gm.cnt_vacant[slab] = Label.OBSERVED, 3, 0
    known = nav.free_space(gm, None, None, around).unpadded("known")
    assert np.allclose(known[near], 1.19, atol=0.03), "up to the slab's underside near it"


def test_blind_disk_assumes_nothing_under_an_observed_surface(nav):
    """A box's top observed occupied (0.8 m), its inside hidden, rays passing above it: the blind
    disk around the robot does not free the box's columns below the top (the hand of a ducked,
    twisted Talos grazed such a box with stereo, the map's side face unmeasured); columns beside it
    and an overhang's columns (observed free space under it) keep their assumption."""
    gm = gt_map([], lo=(1.0, -1.0), hi=(3.0, 1.0))
    zs, xs, ys = gm.spec.axis_centers(2), gm.spec.axis_centers(0), gm.spec.axis_centers(1)
    box = ((xs > 1.65) & (xs < 2.15))[:, None] & ((ys > -0.2) & (ys < 0.4))[None, :]
    inside, topk = zs < 0.79, np.argmax(zs > 0.79)
    gm.labels[box[:, :, None] & inside[None, None, :]] = Label.HIDDEN
    gm.cnt_vacant[box[:, :, None] & inside[None, None, :]] = 0
    top = np.zeros(gm.spec.shape, bool)
    top[box, topk] = True
    gm.labels[top], gm.cnt_occupied[top], gm.cnt_vacant[top] = Label.OBSERVED, 3, 0
    # an overhang: a slab at 1.2 m over observed free space (x 2.5..2.7)
    slab = ((xs > 2.5) & (xs < 2.7))[:, None, None] & np.ones(gm.spec.shape[1], bool)[None, :, None] & \
        ((zs > 1.2) & (zs < 1.3))[None, None, :]
    gm.labels[slab], gm.cnt_occupied[slab], gm.cnt_vacant[slab] = Label.OBSERVED, 3, 0
    around = np.ones(gm.spec.shape[:2], bool)
    known = nav.free_space(gm, None, None, around).unpadded("known")
    assert np.all(known[box] < 0.1), "nothing assumed inside the box"
    beside = ((xs > 1.7) & (xs < 2.1))[:, None] & ((ys < -0.3) | (ys > 0.5))[None, :]
    assert np.all(known[beside] > 1.1), "beside it the columns looked over stay free"
    under = ((xs > 2.52) & (xs < 2.68))[:, None] & np.ones(len(ys), bool)[None, :]
    assert np.allclose(known[under], 1.2, atol=0.03), "under the slab: up to its underside"


def test_swept_column_is_free_on_above_the_body_where_observed_free(nav):
    """A column the robot's body filled to 1.0 m (``prior_heights_m``: free a priori up to there),
    HIDDEN near the floor (behind its own feet) and observed free above: the known free run goes
    on past 1.0 m as far as the map observed it free (it used to end at the prior's 1.0 m, which
    stopped the robot in front of its own arm's sweep). An unobserved band above stops it there;
    an obstacle below the prior's height still ends it at the obstacle."""
    gm = gt_map([], lo=(2.0, -0.5), hi=(3.0, 0.5))
    zs = gm.spec.axis_centers(2)
    low = np.broadcast_to((zs < 0.3)[None, None, :], gm.spec.shape)
    gm.labels[low], gm.cnt_occupied[low], gm.cnt_vacant[low] = Label.HIDDEN, 0, 0
    ph = np.full(gm.spec.shape[:2], 1.0, np.float32)
    ph[:, : gm.spec.shape[1] // 2] = 0.0  # half the columns were never swept
    swept = ph > 0
    known = nav.free_space(gm, None, prior_heights_m=ph).unpadded("known", 0)
    assert np.all(known[swept] > 1.9) and np.all(known[~swept] < 0.1)
    band = np.broadcast_to(((zs > 1.3) & (zs < 1.4))[None, None, :], gm.spec.shape)
    gm.labels[band], gm.cnt_vacant[band] = Label.UNKNOWN, 0
    known = nav.free_space(gm, None, prior_heights_m=ph).unpadded("known", 0)
    assert np.allclose(known[swept], zs[zs > 1.3][0] - RES / 2, atol=1e-4), "up to the unobserved band"
    obst = np.zeros(gm.spec.shape, bool)
    obst[:, :, np.argmax(zs > 0.6)] = True
    gm.labels[obst], gm.cnt_occupied[obst], gm.cnt_vacant[obst] = Label.OBSERVED, 3, 0
    known = nav.free_space(gm, None, prior_heights_m=ph).unpadded("known", 0)
    assert np.allclose(known[swept], zs[zs > 0.6][0] - RES / 2, atol=1e-4), "an obstacle under the prior's top"


def test_looked_over_columns_close_holes_no_ray_crossed():
    """seen_columns: a column no ray crossed, between columns rays did cross, counts as looked over
    up to looked_over_gap_m (5 cm: holes of 1 and 2 columns at 2 cm); a wider hole does not (its
    middle), and nothing outside the asked mask is returned."""
    import dataclasses

    from voxwalk.planning.freespace import seen_columns
    from voxwalk.planning.movable import MovableConfig

    gm = gt_map([], lo=(0.0, -0.5), hi=(1.0, 0.5))
    nx, ny = gm.spec.shape[:2]
    holes = {(10, 10): 1, (20, 10): 2, (30, 10): 5}  # (i, j) corner: hole width in columns
    for (i, j), n in holes.items():
        gm.labels[i:i + n, j:j + n], gm.cnt_vacant[i:i + n, j:j + n] = Label.OUT_OF_VIEW, 0
    mask = np.zeros((nx, ny), bool)
    mask[: nx - 5] = True
    seen = seen_columns(gm, MovableConfig(), mask)
    assert seen[10, 10] and seen[20:22, 10:12].all(), "1- and 2-column holes count as looked over"
    assert not seen[32, 12] and seen[30:35, 10:15].sum() < 25, "a 10 cm hole does not"
    assert not seen[nx - 5:].any() and seen[: nx - 5].sum() > 0.9 * (nx - 5) * ny
    off = seen_columns(gm, dataclasses.replace(MovableConfig(), looked_over_gap_m=0.0), mask)
    assert not off[10, 10] and not off[20:22, 10:12].any(), "gap 0: only columns a ray crossed"


def test_an_obstacle_measured_once_does_not_end_the_run_but_blocks_the_steps(nav):
    """optimistic_min_observations (nav.stereo_optimistic_min_observations: 3 here): a cluster of voxels observed
    occupied in one view (a stereo outlier) in the goal's body does not make the goal unreachable
    (the search may plan through it), but the body's margins where it steps stay clear of it (the
    pose fits only 'through unobserved space'); measured occupied three times it is an obstacle."""
    from voxwalk.online.nav_config import NavRunConfig, planner_config
    from voxwalk.planning.search import PoseChecker

    cfg = planner_config(NavRunConfig(stereo_optimistic_min_observations=3), stereo=True)
    assert cfg.movable.optimistic_min_observations == 3 and nav.cfg.movable.optimistic_min_observations == 1
    assert planner_config(NavRunConfig(), stereo=False) == NavRunConfig().planner, "exact depth: unchanged"
    nav = navigator(load_robot("talos"), nav.env, RES, cfg)
    gm = gt_map([], lo=(-1.0, -1.0), hi=(4.0, 1.0))
    xs, ys, zs = (gm.spec.axis_centers(a) for a in range(3))
    blob = ((np.abs(xs - 3.0) < 0.1)[:, None, None] & (np.abs(ys) < 0.1)[None, :, None]
            & ((zs > 1.0) & (zs < 1.2))[None, None, :])
    goal = Goal(3.0, 0.0)
    for n_views, want in ((1, None), (3, StopKind.UNREACHABLE_GOAL)):
        gm.labels[blob], gm.cnt_occupied[blob], gm.cnt_vacant[blob] = Label.OBSERVED, n_views, 0
        fs = nav.free_space(gm, (0.0, 0.0))
        i, j = fs.index(3.0, 0.0)
        assert fs.not_occupied[0, i, j] < 1.1, "the margins' reading sees it from one measurement on"
        plan = nav.plan(gm, start_state(nav), goal, fs)
        ck = PoseChecker(fs, nav.body, nav.class_cost, nav.time_per_m, 0.0, nav.core)
        cls, unknown = ck.best(3.0, 0.0, 0.0)
        if want is None:
            assert fs.optimistic[0, i, j] > 1.9 and plan.stop.kind != StopKind.UNREACHABLE_GOAL
            assert cls >= 0 and unknown, "fits only as unobserved space: no step stands there"
        else:
            assert plan.stop.kind == want and cls < 0


def test_the_robots_own_pose_fits_where_it_stands_between_two_heading_bins(nav):
    """traversed_mask (the columns the robot's body filled are free a priori up to its top) covers
    both heading bins' images of a pose between two bins, as the planner checks such a pose: with
    nothing else observed, the standing posture fits the known map at the robot's own pose (with
    one bin's image only, the other bin's shoulder cells were unobserved and the planner demanded a
    posture change before the first step: `examples/navigate_in_code.py` stopped 'kinematics')."""
    from voxwalk.online.nav_config import traversed_mask
    from voxwalk.planning.search import PoseChecker

    gm = gt_map([], lo=(-1.0, -1.0), hi=(1.0, 1.0))
    gm.labels[:], gm.cnt_occupied[:], gm.cnt_vacant[:] = Label.UNKNOWN, 0, 0
    for yaw in (-0.6152, 0.0):
        assert len(PoseChecker(nav.free_space(gm, None), nav.body, nav.class_cost, nav.time_per_m, 0.0,
                               nav.core).bins(yaw)) == (2 if yaw else 1)
        trav = traversed_mask(gm.spec, [(0.1, -0.05, yaw)], 0.0, nav.core, [0])
        fs = nav.free_space(gm, None, prior_heights_m=trav)
        ck = PoseChecker(fs, nav.body, nav.class_cost, nav.time_per_m, 0.0, nav.core)
        ok_known, _ = ck.fits(0.1, -0.05, yaw)
        assert ok_known[0], f"yaw {yaw}: the standing body fits where it stands"


def test_a_spent_search_budget_is_not_a_no_path_stop(nav):
    """When the search spends max_expansions before reaching the goal, that proves nothing: the plan
    follows the path to the expanded pose nearest the goal (a typed max_steps stop, not final in the
    loop, with steps towards the goal), and it is never reused as a path to the goal. With the
    budget the same open floor gives the goal."""
    import dataclasses

    gm = gt_map([], lo=(-1.0, -1.6), hi=(6.0, 1.6))
    goal = Goal(5.0, 0.0)
    small = navigator(load_robot("talos"), nav.env, RES,
                      dataclasses.replace(nav.cfg, max_expansions=5))
    fs = small.free_space(gm, (0.0, 0.0))
    plan = small.plan(gm, start_state(small), goal, fs)
    assert plan.stop.kind == StopKind.MAX_STEPS and "search budget" in plan.stop.reason
    assert plan.extra["search"]["partial"] and len(plan.steps) > 0
    end = plan.extra["path"][-1]
    assert 0.3 < end[0] < goal.x_m - 0.5, "towards the goal, short of it"
    from voxwalk.planning.reuse import reuse_path

    assert reuse_path(None, (0.0, 0.0, 0.0), plan.extra["path"], (goal.x_m, goal.y_m), small.cfg.goal_tol_m) is None, \
        "a partial path is not reused"
    full = nav.plan(gm, start_state(nav), goal, nav.free_space(gm, (0.0, 0.0)))
    assert full.stop.kind == StopKind.GOAL_REACHED


def test_compiled_overhang_scan_matches_numpy_reference():
    """freespace.overhang_bottoms (Numba, one scan up each column) against its NumPy reference on
    seeded maps: random labels and counts, with hand-set beams over free runs."""
    from voxwalk.planning.freespace import overhang_bottoms, overhang_bottoms_numpy

    rng = np.random.default_rng(11)
    found = 0
    for trial in range(20):
        shape = (int(rng.integers(3, 30)), int(rng.integers(3, 30)), int(rng.integers(4, 60)))
        labels = rng.choice([int(Label.OBSERVED), int(Label.HIDDEN), int(Label.OUT_OF_VIEW)], size=shape,
                            p=[0.8, 0.1, 0.1]).astype(np.uint8)
        occ = rng.integers(0, 4, shape).astype(np.uint16)
        vac = rng.integers(0, 6, shape).astype(np.uint16)
        beam_z = int(rng.integers(0, shape[2]))
        occ[:, :, beam_z], vac[:, :, beam_z] = 5, 0  # a beam
        vac[:, :, :beam_z], occ[:, :, :beam_z] = np.where(rng.random((shape[0], shape[1], beam_z)) < 0.7, 4, 0), 0
        thd, k_lo = float(rng.uniform(0.3, 0.9)), int(rng.integers(0, shape[2]))
        a = overhang_bottoms_numpy(labels, occ, vac, thd, k_lo)
        b = overhang_bottoms(labels, occ, vac, thd, k_lo, int(Label.OBSERVED))
        assert np.array_equal(a, b), trial
        found += int((a >= 0).sum())
    assert found > 100  # the maps have overhangs to find


def test_posture_change_body_holds_the_postures_in_between(nav):
    """The body of a change from folded arms to standard arms with more waist twist (the walker
    blends yaw and fold share together over the step) holds both ends and, beyond them, where the
    hand swings out in between: measured on the posed robot (the walker's own blend of the joints)."""
    from voxwalk.planning.transitions import TRANSITION_SAMPLES, changes_upper_body
    from voxwalk.robot.envelope import Posture, PostureModel

    body = nav.body
    cls = body.classes
    a = next(c for c in cls if c.arms == "folded" and abs(c.torso_yaw_rad) > 0.2)
    b = max((c for c in cls if c.arms == "standard" and abs(c.waist_height_m - a.waist_height_m) < 1e-6),
            key=lambda c: abs(c.torso_yaw_rad))
    assert changes_upper_body(a, b) and not changes_upper_body(a, a)
    small = next(c for c in cls if c.arms == a.arms and 0 < abs(c.torso_yaw_rad - a.torso_yaw_rad) < 0.2)
    assert not changes_upper_body(a, small)  # a small twist, arms kept: inside both ends
    core_t, full_t = (t.model(a.index, b.index) for t in nav.transitions)
    n = len(full_t.classes)
    assert n == TRANSITION_SAMPLES - 1 and list(nav.transitions[0].intervals(0.55, 0.6)) == [4]
    assert list(nav.transitions[0].intervals(0.0, 1.0)) == list(range(n))
    assert np.all(full_t.images[0] >= body.images[a.index] - 1e-6), "the change starts at a"
    assert np.all(full_t.images[-1] >= body.images[b.index] - 1e-6), "and ends at b"
    union = np.maximum(body.images[a.index], body.images[b.index])
    outside = (full_t.images.max(axis=0) > 0) & (union <= 0)
    assert outside.sum() > 10, "the postures in between reach beyond both ends"
    # the walker at mid change: the left hand's floor cell is in the change's body, not in either end's
    pm = PostureModel(load_robot("talos"))
    s = 0.6
    q, _ = pm.pose(Posture(a.waist_height_m, a.torso_yaw_rad + (b.torso_yaw_rad - a.torso_yaw_rad) * s, None,
                           fold=1.0 - s))
    hand = pm.robot.frame_pose(q, "gripper_left_base_link")[:3, 3]
    i, j = int(round(hand[0] / body.res_m)) + body.half_x, int(round(hand[1] / body.res_m)) + body.half_y
    k = int(s * n)  # the interval holding share 0.6 (shares 0.5..0.625 with 9 samples: k = 4)
    assert full_t.images[k, i, j] >= hand[2] and core_t.images[k, i, j] >= hand[2]
    assert union[i, j] < hand[2], "neither end holds the hand there"
    # the fold share is refused outside [0, 1]
    with pytest.raises(VoxwalkError, match="fold: expected a share in"):
        pm.pose(Posture(a.waist_height_m, fold=1.5))


def test_a_stalled_placement_says_where_it_stalled(nav):
    """When no step can be placed although the body fits further than a longest step ahead, the
    stop names where the posture could not change (the placement retries on it) beside the space
    ahead (whose kind it keeps: the loop goes on looking)."""
    from voxwalk.planning.footsteps import STALL_MARK, _Placer

    body = nav.body
    dense = np.column_stack([np.linspace(0.0, 3.0, 61), np.zeros(61), np.zeros(61)])
    fk = np.ones((61, len(body.classes)), bool)
    fo = fk.copy()
    fk[50:] = False  # from x = 2.5 m the body needs space not observed yet
    P = _Placer(dense, fk, fo, body, nav.env, nav.limits, nav.rules, None)
    kind, reason = P.stop_at(0, nav.env.standard_waist_height_m, 0)
    assert kind == StopKind.UNOBSERVED and "(2.50, 0.00) m" in reason, reason
    assert f"{STALL_MARK} (0.00, 0.00) m" in reason, reason
    near = int(round(0.5 * nav.limits.max_distance_m / 0.05))  # within a step: no stall, the space ahead
    kind, reason = P.stop_at(50 - near, nav.env.standard_waist_height_m, 0)
    assert kind == StopKind.UNOBSERVED and "(2.50, 0.00) m" in reason and STALL_MARK not in reason, reason


def test_a_posture_change_in_place_keeps_the_feet_within_the_new_waists_reach(nav):
    """A lower waist reaches less: lowering it in place with the feet a long stride apart would
    give the walker a step beyond its reach (nav/bar_corridor with stereo: 0.197 m against 0.191 m
    at the lowest waist), so the swing foot is brought beside the stance foot instead."""
    from voxwalk.formats.plan import Pose2D
    from voxwalk.planning.footsteps import _Placer

    env, lim, body = nav.env, nav.limits, nav.body
    dense = np.column_stack([np.linspace(0.0, 1.0, 101), np.zeros(101), np.zeros(101)])
    fk = np.ones((101, len(body.classes)), bool)
    P = _Placer(dense, fk, fk.copy(), body, env, lim, nav.rules, None)
    lo, half = env.lowest_waist_height_m, env.feet_spread_m / 2
    reach_lo = math.hypot(env.step_length_limit_m(lo), env.feet_spread_m)
    ahead = math.sqrt((reach_lo + 0.006) ** 2 - env.feet_spread_m ** 2)  # 6 mm beyond the lowest waist's reach
    k = int(round(ahead / 0.01))
    feet = {"left": Pose2D(dense[k, 0], half, 0.0), "right": Pose2D(0.0, -half, 0.0)}
    idx = {"left": k, "right": 0}
    h_mid = lo + 0.05
    d = math.hypot(feet["left"].x_m, 2 * half)
    assert P.dmax(lo, lo) < d <= P.dmax(h_mid, h_mid)
    # lowering the waist to the lowest: the right foot moves up beside the left one
    j, land, _, _, _ = P.in_place(feet, idx, "right", k // 2, h_mid, 0, lo, 0)
    assert j == k and land.x_m == pytest.approx(dense[k, 0]) and land.y_m == pytest.approx(-half)
    # a change that keeps the reach leaves the foot where it stands
    j, land, _, _, _ = P.in_place(feet, idx, "right", k // 2, h_mid, 0, h_mid + 0.02, 0)
    assert j == 0 and land == feet["right"]


def test_posture_change_arcs_go_through_unobserved_space_only_as_the_last_attempt(nav):
    """When every placement keeping a posture change's in-between postures in observed free space
    stalls (with stereo the space beside the body stays unobserved), the last attempt checks them
    on space not observed occupied when ``changes_through_unobserved`` is on (off by default: the
    placement stops)."""
    import dataclasses

    from voxwalk.planning.footsteps import PLACEMENT_ATTEMPTS, STALL_MARK, place_steps
    from voxwalk.planning.search import CHANGE_NOT_OCCUPIED

    body, env = nav.body, nav.env
    K = len(body.classes)
    dense = np.column_stack([np.linspace(0.0, 2.0, 201), np.zeros(201), np.zeros(201)])
    fk = np.ones((201, K), bool)
    # no posture with the arms standard and untwisted fits from 5 cm on, at any waist: the width must change
    fk[6:, [c.index for c in body.classes if c.u == 0]] = False

    class Checker:
        asked = []

        def fits(self, *pose):
            return np.ones(K, bool), np.ones(K, bool)

        def transition_fits(self, x, y, yaw, a, b, s_lo=0.0, s_hi=1.0, check=0):
            self.asked.append(check)
            return check == CHANGE_NOT_OCCUPIED  # the arc lies in unobserved space

    feet = {"left": foot_at_(dense[0], "left", env), "right": foot_at_(dense[0], "right", env)}
    args = (dense, fk, fk.copy(), body, env, nav.limits)
    tail = (feet, "left", env.standard_waist_height_m, 0, 40)
    assert not nav.rules.changes_through_unobserved  # off by default (a contact on nav/l_corridor with stereo)
    on = place_steps(*args, dataclasses.replace(nav.rules, changes_through_unobserved=True), *tail, Checker(),
                     np.ones(201, int))
    assert on.steps and on.stop_kind is None and CHANGE_NOT_OCCUPIED in Checker.asked, (on.stop_kind, on.stop_reason)
    assert PLACEMENT_ATTEMPTS[on.attempt][1] == CHANGE_NOT_OCCUPIED  # the plan says which attempt gave it
    assert all(s.u_level >= 1 for s in on.steps[1:])
    off = place_steps(*args, nav.rules, *tail, Checker(), np.ones(201, int))
    assert off.stop_kind is not None and (off.stop_kind == StopKind.KINEMATICS or STALL_MARK in off.stop_reason)


def test_placement_ducks_in_place_when_the_searched_width_is_out_of_reach(nav):
    """Beside an obstacle the search's class ahead (arms folded) can be out of reach: the arms'
    arc from the twisted posture meets the obstacle at every pose. Where the current width fits
    at a lower waist, the steps in place lower the waist at the rate cap and the walk goes on
    (before, the in-place steps rose towards the folded class's waist and back, and the
    placement stopped ``kinematics``)."""
    from voxwalk.planning.footsteps import place_steps

    body, env = nav.body, nav.env
    K = len(body.classes)
    twisted = [c for c in body.classes if c.arms == "standard" and c.u == max(
        d.u for d in body.classes if d.arms == "standard")]
    folded = [c.index for c in body.classes if c.arms == "folded"]
    ul = int(np.searchsorted(body.u_levels, twisted[0].u - 1e-9))
    low = env.standard_waist_height_m - 0.09  # the twisted body fits only this low from 5 cm on
    dense = np.column_stack([np.linspace(0.0, 1.5, 151), np.zeros(151), np.zeros(151)])
    fk = np.zeros((151, K), bool)
    fk[:, folded] = True
    for c in twisted:
        fk[:, c.index] = c.waist_height_m <= low + 1e-9
        fk[:6, c.index] = True

    class Checker:  # every change of width meets the obstacle; the bodies themselves fit
        def fits(self, *pose):
            return np.ones(K, bool), np.ones(K, bool)

        def transition_fits(self, x, y, yaw, a, b, s_lo=0.0, s_hi=1.0, check=0):
            return False

    # mid-stride: the right foot 0.2 m ahead (a landing there moves no foot; it must not undo a change in place)
    feet = {"left": foot_at_(dense[0], "left", env), "right": foot_at_(dense[20], "right", env)}
    target = np.full(151, folded[0], int)  # the search's cheapest class: folded, at the standard waist
    pl = place_steps(dense, fk, fk.copy(), body, env, nav.limits, nav.rules, feet, "left",
                     env.standard_waist_height_m, ul, 60, Checker(), target)
    assert pl.stop_kind is None, (pl.stop_kind, pl.stop_reason)
    assert all(s.u_level == ul for s in pl.steps)  # the width never changed
    moved = [s for s in pl.steps if s.body_pose[0] > 0.16]
    assert moved and all(s.waist_height_m <= low + 1e-6 for s in moved)
    waists = [env.standard_waist_height_m] + [s.waist_height_m for s in pl.steps]
    assert max(abs(a - b) for a, b in zip(waists, waists[1:])) <= nav.rules.max_waist_change_m + 1e-6
    first = next(k for k, st in enumerate(pl.steps) if st.body_pose[0] > 0.16)
    phase = waists[:first + 1]  # the changes in place before the first step on: never backing up in between
    assert all(b <= a + 1e-9 for a, b in zip(phase, phase[1:])), phase


def foot_at_(pose, side, env):
    from voxwalk.planning.footsteps import foot_at

    return foot_at(pose, side, env.feet_spread_m)


def test_feasible_widths_fold_the_arms_before_a_gate_that_traps_the_twisted_body(nav):
    """A gate that the body twisted far with its arms down passes, after which only folded postures
    fit, where folding there would sweep the hand through the board (nav/gates_walled with stereo:
    a stop in the gate): with ``feasible_widths`` the arms fold before the gate and the placement
    goes through; without it (the default) it takes the twisted body in and stalls there."""
    import dataclasses

    from voxwalk.planning.footsteps import STALL_MARK, place_steps

    body, env = nav.body, nav.env
    K, n = len(body.classes), 201
    dense = np.column_stack([np.linspace(0.0, 2.0, n), np.zeros(n), np.zeros(n)])
    twisted = {6.0, 7.0}  # standard arms, waist twisted 1.17 / 1.26 rad
    fk = np.ones((n, K), bool)
    gate, after = slice(60, 91), slice(91, n)  # the gate 0.6-0.9 m ahead, a few strides from the start
    fk[gate] = [[c.u in twisted or c.u == max(body.u_levels) for c in body.classes]] * 31  # twisted, or folded flat
    fk[after] = [[c.arms == "folded" for c in body.classes]] * (n - 91)

    class Checker:
        def fits(self, *pose):
            return np.ones(K, bool), np.ones(K, bool)

        def transition_fits(self, x, y, yaw, a, b, s_lo=0.0, s_hi=1.0, check=0):
            fold = body.classes[a].arms != body.classes[b].arms
            return not (fold and 0.55 <= x <= 0.95)  # the hand's arc meets the board there

    feet = {"left": foot_at_(dense[0], "left", env), "right": foot_at_(dense[0], "right", env)}
    args = (dense, fk, fk.copy(), body, env, nav.limits)
    tail = (feet, "left", env.standard_waist_height_m, 0, 40, Checker(), np.ones(n, int))
    assert not nav.rules.feasible_widths  # off by default
    off = place_steps(*args, nav.rules, *tail)
    assert off.stop_kind is not None and (off.stop_kind == StopKind.KINEMATICS or STALL_MARK in off.stop_reason)
    on = place_steps(*args, dataclasses.replace(nav.rules, feasible_widths=True), *tail)
    assert on.steps and on.stop_kind is None, (on.stop_kind, on.stop_reason)
    in_gate = [s for s in on.steps if 0.6 <= s.body_pose[0] <= 0.9]
    assert in_gate and all(body.classes[s.body_class].arms == "folded" for s in in_gate)
