"""Movable space, step planner, view control on synthetic maps made here (ground truth known)."""

import math

import numpy as np
import pytest

from voxwalk.errors import VoxwalkError
from voxwalk.geometry import view_pitch_rad
from voxwalk.mapping.grid import GridMap, GridSpec, Label
from voxwalk.planning.movable import BLOCK_OCCUPIED, BLOCK_UNOBSERVED, MovableConfig, movable_space
from voxwalk.planning.planner import PlanConfig, PlannerState, plan_steps
from voxwalk.planning.synthetic import scene_map
from voxwalk.planning.view import neck_pitch_rad
from voxwalk.robot.envelope import robot_envelope
from voxwalk.scene import gate_summary, load_scene

RES = 0.02


def board_map(hole_w=0.8, hole_h=1.2, x_board=2.0, thick=0.06, length=4.0, top=2.0, seed=None):
    """A board across the path with a centred hole, on a 2 m wide corridor map."""
    spec = GridSpec.from_bounds((0.0, -1.0, 0.0), (length, 1.0, top), RES)
    xs, ys, zs = (spec.axis_centers(a) for a in range(3))
    X, Y, Z = np.meshgrid(xs, ys, zs, indexing="ij")
    occ = (np.abs(X - x_board) <= thick / 2) & ~((np.abs(Y) < hole_w / 2) & (Z < hole_h))
    occ |= Z <= RES / 2  # floor
    labels = np.full(spec.shape, Label.OBSERVED, np.uint8)
    return GridMap(spec, labels, np.where(occ, 4, 0).astype(np.uint16), np.where(occ, 0, 4).astype(np.uint16), 0.8)


@pytest.fixture(scope="module")
def talos():
    return robot_envelope("talos")


@pytest.fixture(scope="module")
def hrp2():
    from voxwalk.robot.envelope import envelope_from_numbers
    from voxwalk.robot.config import robot_config_path

    return envelope_from_numbers(robot_config_path("hrp2_envelope"))


# --- movable space ---------------------------------------------------------------------------

def test_movable_space_measures_the_hole():
    gm = board_map(hole_w=0.8, hole_h=1.2)
    ms = movable_space(gm, MovableConfig())
    i = ms.slice_index(2.0)
    h, b = ms.height_at_width(0.5, 0.0)
    assert h[i] == pytest.approx(1.2, abs=RES) and b[i] == BLOCK_OCCUPIED
    assert h[ms.slice_index(1.0)] == pytest.approx(2.0 + RES / 2, abs=1e-9)  # map top
    w, _ = ms.width_at_height(1.0, 0.0)
    assert w[i] == pytest.approx(0.8, abs=2 * RES)
    assert w[ms.slice_index(1.0)] == pytest.approx(2.0 + RES, abs=1e-9)
    # off-centre path: the usable width is symmetric about the path
    w2, _ = ms.width_at_height(1.0, 0.2)
    assert w2[i] == pytest.approx(2 * (0.4 - 0.2), abs=2 * RES)
    # above the hole nothing is free
    w3, _ = ms.width_at_height(1.3, 0.0)
    assert w3[i] == 0.0


def test_unobserved_voxels_are_not_free_unless_configured():
    gm = board_map()
    gm.labels[:, :, 60:] = Label.UNKNOWN  # above 1.2 m unknown everywhere
    ms = movable_space(gm, MovableConfig())
    h, b = ms.height_at_width(0.5, 0.0)
    i = ms.slice_index(1.0)
    assert h[i] == pytest.approx(60 * RES - RES / 2, abs=1e-9) and b[i] == BLOCK_UNOBSERVED
    ms2 = movable_space(gm, MovableConfig(unobserved_is_free=True))
    assert ms2.height_at_width(0.5, 0.0)[0][i] > 1.9
    # observed too rarely counts as unobserved
    gm2 = board_map()
    gm2.cnt_vacant[:] = np.minimum(gm2.cnt_vacant, 1)
    ms3 = movable_space(gm2, MovableConfig(min_observations=3))
    assert ms3.height_at_width(0.5, 0.0)[0][i] <= MovableConfig().ground_clearance_m + 1e-9


# --- view control ------------------------------------------------------------------------------

def test_view_direction_paper_numbers():
    q, D = view_pitch_rad(1.5, 1.2, math.radians(25.4))
    assert D == pytest.approx(3.27, abs=0.01) and math.degrees(q) == pytest.approx(7.46, abs=0.02)
    q2, D2 = neck_pitch_rad(1.5, 1.2, math.radians(25.4))
    assert (q2, D2) == (q, D)
    # eq. (8) holds: the lower ray meets the floor at D, the upper one reaches H at D
    tl = math.atan(1.2 / D)
    assert math.tan(math.radians(25.4) - tl) == pytest.approx((1.5 - 1.2) / D, rel=1e-9)
    # a lower camera (lower waist) must look up more to keep the standard height in view
    assert neck_pitch_rad(1.5, 1.0, math.radians(25.4))[0] < q
    assert neck_pitch_rad(1.5, 1.2, math.radians(25.4), limits_rad=(0.0, 0.1))[0] == 0.1


# --- planner -----------------------------------------------------------------------------------

def _check_margins(plan, cfg):
    for s in plan.steps:
        if s.free_height_m is not None:
            assert s.free_height_m - s.robot_height_m >= cfg.height_margin_m - 1e-6, s
        if s.free_width_m is not None:
            assert s.free_width_m - s.robot_width_m >= cfg.width_margin_m - 1e-6, s


def test_talos_gates_duck_narrow_stop(talos):
    scene = load_scene("gates")
    spec = GridSpec.from_bounds((0.0, -1.0, 0.0), (11.0, 1.0, 2.1), RES)
    cfg = PlanConfig()
    plan = plan_steps(scene_map(scene, spec), talos, cfg, scene.start_xy_m)
    g1, g2, g3 = gate_summary(scene)
    at = lambda x: [s for s in plan.steps if abs(s.foot.x_m - x) < 0.35]
    # gate 1: lower than the opening, the waist well below standard
    assert all(s.robot_height_m <= g1["opening_height_m"] - cfg.height_margin_m + 1e-6 for s in at(g1["distance_m"]))
    assert min(s.waist_height_m for s in plan.steps) < talos.standard_waist_height_m - 0.15
    # gate 2: narrower than the opening (and narrower than standard)
    assert all(s.robot_width_m <= g2["opening_width_m"] - cfg.width_margin_m + 1e-6 for s in at(g2["distance_m"]))
    assert any(s.torso_yaw_rad > 0.5 or s.arms == "folded" for s in at(g2["distance_m"]))
    # gate 3: the plan stops before it, body clear of the board
    assert plan.stop is not None and plan.stop.x_m + talos.x_front_m < g3["distance_m"] - g3["thickness_m"] / 2
    assert plan.stop.x_m > g2["distance_m"]
    assert "x = 9.9" in plan.stop.reason or "x = 10.0" in plan.stop.reason
    _check_margins(plan, cfg)
    # smooth: the waist never changes more than the limit per step; it starts early
    hs = [plan.initial_waist_height_m] + [s.waist_height_m for s in plan.steps]
    assert max(abs(np.diff(hs))) <= cfg.max_waist_change_m + 1e-6
    first_low = next(s for s in plan.steps if s.waist_height_m < talos.standard_waist_height_m - 1e-6)
    assert first_low.foot.x_m < g1["distance_m"] - 1.5
    # step length shrinks with the waist
    low = [s for s in plan.steps if s.waist_height_m < 0.8]
    assert low and max(s.step_length_m for s in low) < cfg.nominal_step_length_m
    # feet alternate and end together
    assert all(a.swing_foot != b.swing_foot for a, b in zip(plan.steps, plan.steps[1:]))
    assert plan.steps[-1].foot.x_m == plan.steps[-2].foot.x_m


def test_hrp2_paper_behaviour(hrp2):
    scene = load_scene("gates_hrp2")
    spec = GridSpec.from_bounds((0.0, -1.0, 0.0), (11.0, 1.0, 2.1), RES)
    cfg = PlanConfig()
    plan = plan_steps(scene_map(scene, spec), hrp2, cfg, scene.start_xy_m)
    g1, g2, g3 = gate_summary(scene)
    at = lambda x: [s for s in plan.steps if abs(s.foot.x_m - x) < 0.3]
    assert hrp2.standard_height_m == 1.5 and hrp2.standard_width_m == 0.75
    assert all(s.robot_height_m < 1.2 - 0.05 + 1e-6 for s in at(4.0))           # ducks at gate 1
    # 1.0 m is wide enough: at most the start of the slow twist for gate 2 (seen 3 m ahead)
    assert all(s.torso_yaw_rad < 0.15 and s.robot_width_m > 0.72 for s in at(4.0))
    assert all(s.robot_width_m <= 0.8 - 0.1 + 1e-6 and s.torso_yaw_rad > 0 for s in at(7.0))  # twists at gate 2
    assert all(s.robot_height_m == pytest.approx(1.5) for s in at(7.0))         # standing tall at gate 2
    assert plan.stop is not None and 7.0 < plan.stop.x_m < 10.0 - 0.2
    _check_margins(plan, cfg)


def test_stops_when_no_posture_fits(talos):
    gm = board_map(hole_w=1.2, hole_h=1.0)
    plan = plan_steps(gm, talos, PlanConfig(), (0.0, 0.0))
    assert plan.stop is not None and "free height" in plan.stop.reason and "x = 1.9" in plan.stop.reason
    assert plan.stop.x_m + talos.x_front_m < 1.97
    gm = board_map(hole_w=0.5, hole_h=1.9)
    plan = plan_steps(gm, talos, PlanConfig(), (0.0, 0.0))
    assert plan.stop is not None and "width" in plan.stop.reason


def test_plan_ends_before_unobserved_space(talos):
    gm = board_map(hole_w=1.8, hole_h=1.95, length=3.0)
    plan = plan_steps(gm, talos, PlanConfig(), (0.0, 0.0))
    assert plan.stop is not None and "not observed" in plan.stop.reason
    assert plan.stop.x_m > 2.0


def test_goal_and_online_continuation(talos):
    gm = board_map(hole_w=1.8, hole_h=1.95, length=6.0)
    cfg = PlanConfig(goal_x_m=1.0)
    p1 = plan_steps(gm, talos, cfg, (0.0, 0.0))
    assert p1.stop is None and p1.extra["final_state"]["x_m"] >= 1.0
    st = PlannerState(**p1.extra["final_state"])
    p2 = plan_steps(gm, talos, PlanConfig(goal_x_m=2.0), st)
    assert p2.steps[0].foot.x_m > st.x_m and p2.extra["final_state"]["x_m"] >= 2.0


def test_bad_start(talos):
    gm = board_map()
    with pytest.raises(VoxwalkError, match="outside the map"):
        plan_steps(gm, talos, PlanConfig(), (-3.0, 0.0))
    with pytest.raises(VoxwalkError, match="outside the map"):
        plan_steps(gm, talos, PlanConfig(), (0.5, 1.5))
    with pytest.raises(VoxwalkError, match="yaw"):
        plan_steps(gm, talos, PlanConfig(), (0.5, 0.0, 1.0))


def test_planning_masks_agree_with_gridmap_rule():
    """The sparse p >= p_thd evaluation equals GridMap.occupied on random seeded counters."""
    from voxwalk.planning.movable import planning_masks

    rng = np.random.default_rng(3)
    spec = GridSpec((0.0, 0.0, 0.0), 0.1, (7, 6, 5))
    labels = rng.choice([int(m) for m in Label], size=spec.shape).astype(np.uint8)
    o = rng.integers(0, 6, spec.shape).astype(np.uint16)
    v = rng.integers(0, 6, spec.shape).astype(np.uint16)
    o[labels != Label.OBSERVED] = 0
    v[labels != Label.OBSERVED] = 0
    gm = GridMap(spec, labels, o, v, 0.6)
    for min_obs in (1, 3):
        for thd in (None, 0.3, 0.8):
            occ, unobs = planning_masks(gm, MovableConfig(min_observations=min_obs, p_thd=thd))
            n = o.astype(int) + v
            enough = (labels == Label.VACANT) | (labels == Label.OCCUPIED) | ((labels == Label.OBSERVED) & (n >= min_obs))
            assert np.array_equal(occ, gm.occupied(thd) & enough)
            assert np.array_equal(unobs, ~enough)


def test_speckle_noise_below_p_thd_does_not_change_the_plan(talos):
    """Stereo-like false hits in free space (seeded, p = 1/5 < p_thd) are not obstacles."""
    gm = board_map(hole_w=1.0, hole_h=1.5, length=4.0)
    clean = plan_steps(gm, talos, PlanConfig(), (0.0, 0.0))
    rng = np.random.default_rng(1)
    free = gm.cnt_occupied == 0
    hit = free & (rng.random(gm.labels.shape) < 0.05)
    gm.cnt_occupied[hit] = 1
    gm.cnt_vacant[hit] = 4
    noisy = plan_steps(gm, talos, PlanConfig(), (0.0, 0.0))
    assert [s.waist_height_m for s in noisy.steps] == [s.waist_height_m for s in clean.steps]
    gm.cnt_occupied[hit] = 4  # now p = 0.5 with p_thd 0.8: still free
    gm.cnt_vacant[hit] = 4
    assert plan_steps(gm, talos, PlanConfig(), (0.0, 0.0)).steps == noisy.steps
    assert plan_steps(gm, talos, PlanConfig(movable=MovableConfig(p_thd=0.4)), (0.0, 0.0)).stop.x_m < 0.5


def test_online_replanning_reproduces_the_offline_plan(talos):
    """Replanning after every step from state_after() gives the same steps as one offline call
    (the planner is a function of map and state)."""
    from voxwalk.planning.planner import state_after

    gm = board_map(hole_w=0.9, hole_h=1.55, length=4.0)
    cfg = PlanConfig()
    offline = plan_steps(gm, talos, cfg, (0.0, 0.0))
    st = state_after(offline, 0)
    got = []
    for n in range(len(offline.steps) - 1):
        one = plan_steps(gm, talos, PlanConfig(max_steps=1), st)
        got.append(one.steps[0])
        st = state_after(one, 1)
        if one.stop is not None and "max_steps" not in one.stop.reason:
            break
    key = lambda s: (s.swing_foot, s.foot.x_m, s.waist_height_m, s.torso_yaw_rad, s.arms, s.step_length_m)
    n = len(offline.steps) - 1  # the offline closing step is not part of the walk itself
    assert [key(s) for s in got[:n]] == [key(s) for s in offline.steps[:n]]
