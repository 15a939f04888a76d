"""Footstep placement where the feet stand apart: each foot's landings lie beyond the dense pose whose
foot place it stands on (``footsteps.foot_index``; before, nav/duck_twist_fold with ``feasible_widths``
stepped 4 mm back and forth between two waist heights view after view)."""

import numpy as np
import pytest

from voxwalk.planning.footsteps import foot_at, place_steps
from voxwalk.planning.navigate import NavConfig, navigator
from voxwalk.robot.config import load_robot
from voxwalk.robot.envelope import robot_envelope

RES = 0.02


def posture_key(waist_m, u_level):
    return round(float(waist_m), 4), int(u_level)


@pytest.fixture(scope="module")
def nav():
    robot = load_robot("talos")
    return navigator(robot, robot_envelope(robot), RES, NavConfig())


def _ducking_case(nav):
    """The twisted body fits ahead only with the waist 9 cm lower: the placement lowers it in place
    (three changes at the rate cap) before stepping on; every change of width meets an obstacle."""
    body, env = nav.body, nav.env
    K = len(body.classes)
    u_max = max(c.u for c in body.classes if c.arms == "standard")
    twisted = [c for c in body.classes if c.arms == "standard" and c.u == u_max]
    ul = int(np.searchsorted(body.u_levels, u_max - 1e-9))
    low = env.standard_waist_height_m - 0.09
    n = 151
    dense = np.column_stack([np.linspace(0.0, 1.5, n), np.zeros(n), np.zeros(n)])
    fk = np.zeros((n, K), bool)
    for c in twisted:
        fk[:, c.index] = c.waist_height_m <= low + 1e-9
        fk[:6, c.index] = True

    class Checker:
        def fits(self, *pose):
            return np.ones(K, bool), np.ones(K, bool)

        def transition_fits(self, x, y, yaw, a, b, s_lo=0.0, s_hi=1.0, check=0):
            return False

    # mid-stride, the right foot 0.2 m ahead: the waist goes down in place first
    feet = {"left": foot_at(dense[0], "left", env.feet_spread_m),
            "right": foot_at(dense[20], "right", env.feet_spread_m)}
    target = np.full(n, twisted[0].index, int)
    args = (dense, fk, fk.copy(), body, env, nav.limits, nav.rules, feet, "left", env.standard_waist_height_m, ul,
            60, Checker(), target)
    return args, ul, low


def _in_place_runs(steps, h0, u0):
    """Per run of changes in place: the postures it passed, the one before it first."""
    runs, cur, prev = [], None, posture_key(h0, u0)
    for s in steps:
        now = posture_key(s.waist_height_m, s.u_level)
        if s.in_place:
            cur = cur or [prev]
            cur.append(now)
        elif cur:
            runs.append(cur)
            cur = None
        prev = now
    return runs + ([cur] if cur else [])


def test_mid_stride_the_waist_goes_down_in_place_without_backing_up(nav):
    args, ul, low = _ducking_case(nav)
    h0 = nav.env.standard_waist_height_m
    pl = place_steps(*args)
    assert pl.stop_kind is None, pl.stop_reason
    runs = _in_place_runs(pl.steps, h0, ul)
    assert runs and all(len(set(r)) == len(r) for r in runs), runs
    first = posture_key(pl.steps[0].waist_height_m, pl.steps[0].u_level)
    assert pl.steps[0].in_place and first[0] < h0  # it lowers the waist in place first


def test_replans_from_each_executed_step_go_on_without_undoing_a_change_in_place(nav):
    """The loop's way: execute the first step, replan from the state it leaves (the path from the body's
    pose on): the waist goes down in place and the body gets past the place where it must be low."""
    args, ul, low = _ducking_case(nav)
    dense, fk, fo, body, env, lim, rules, feet, swing, h, u, max_steps, checker, target = args
    x = 0.0
    for _ in range(16):
        i0 = int(round(x / 0.01))
        fk_i = fk[i0:].copy()
        fk_i[0] = True  # the body stands where it stands
        pl = place_steps(dense[i0:], fk_i, fk_i.copy(), body, env, lim, rules, dict(feet), swing, h, u, max_steps,
                         checker, target[i0:])
        assert pl.steps, pl.stop_reason
        s = pl.steps[0]
        h, u, x = s.waist_height_m, s.u_level, s.body_pose[0]
        feet[s.swing] = s.foot
        swing = "right" if s.swing == "left" else "left"
        if x > 0.3:
            break
    assert x > 0.3 and h <= low + 1e-6


def test_a_landing_of_the_front_foot_lies_beyond_where_it_stands(nav):
    """Mid-stride, the front foot half a stride ahead of the body: its landings start beyond it
    (before, the placement counted the path from the body's pose for both feet, and a "landing" a few
    millimetres behind the front foot passed for progress: nav/duck_twist_fold stepped back and forth
    between two waist heights, 4 mm at a time, for 15 views)."""
    from voxwalk.planning.footsteps import foot_index

    env = nav.env
    n = 151
    dense = np.column_stack([np.linspace(0.0, 1.5, n), np.zeros(n), np.zeros(n)])
    left, right = foot_at(dense[0], "left", env.feet_spread_m), foot_at(dense[20], "right", env.feet_spread_m)
    assert foot_index(dense, left, "left", env.feet_spread_m) == 0
    assert foot_index(dense, right, "right", env.feet_spread_m) == 20
    assert foot_index(dense, foot_at(dense[-1], "left", env.feet_spread_m), "left", env.feet_spread_m) == n - 1
    # paths that start sideways or turning in place: the feet standing together stand on the first pose
    # (the landings' progress is not measured along the heading alone)
    side = np.column_stack([np.zeros(n), np.linspace(0.0, -1.5, n), np.zeros(n)])
    turn = np.column_stack([np.zeros(n), np.zeros(n), np.linspace(0.0, 1.5, n)])
    for path in (side, turn):
        for k in ("left", "right"):
            assert foot_index(path, foot_at(path[0], k, env.feet_spread_m), k, env.feet_spread_m) == 0
    args, ul, low = _ducking_case(nav)
    pl = place_steps(*args)
    assert pl.stop_kind is None, pl.stop_reason
    x = {"left": left.x_m, "right": right.x_m}
    for s in pl.steps:  # each foot: in place, or on ahead of where it stood
        assert s.in_place or s.foot.x_m > x[s.swing] + 1e-6, (s, x)
        x[s.swing] = s.foot.x_m
