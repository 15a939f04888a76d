"""Step planner (paper IV-B): waist height, step length, walking width and upper-body posture per
step, from the movable space of a grid map and the robot's posture envelope.

The robot walks straight along +x on the line ``y = start.y_m``. Per step, from the current
state (feet, waist height, width posture):

1. *Height.* For every slice of the walking planning space (from the body's back to
   ``lookahead_m`` ahead of its front) the free height at the minimum walking width (the narrowest
   posture + ``width_margin_m``) gives the highest allowed waist height there (the envelope's body
   height + ``height_margin_m`` must fit). Slices the next step's body sweep covers must already
   be satisfied; for a slice ``n`` steps further ahead the waist must come down by
   ``(h - h_allow) / n`` per step; the largest such rate (the minimum rate that satisfies every
   slice) is applied, capped at ``max_waist_change_m``, so the waist changes early and linearly
   instead of just before the obstacle. With nothing ahead it rises back by at most the same cap.
2. *Step length* from the joint ranges at the (lower of the old and new) waist height:
   ``min(nominal_step_length_m, step_reach_fraction x reach(h))``; 1 is repeated with it.
3. *Width.* At the chosen height, the widest free span about the path in every slice gives the
   widest allowed body width; the same minimum-rate rule (capped at ``max_width_change_m``)
   gives the target width, and the widest posture of the envelope's narrowing path (waist twist,
   then folded arms) that fits it is taken.
4. *Stop.* If a slice in the next sweep is too low even for the lowest safe waist height, too
   narrow even for the narrowest posture, or not observed enough (the map ends), the plan stops
   before it (the step is shortened first where that helps) and says why and where; a closing
   step brings the feet together.
5. *View.* The neck pitch follows eq. (8)-(10) for the camera height of the chosen posture.

Steps 1-4 of one step are :class:`voxwalk.planning.step_rules.StepRules`; this module walks them
step by step, adds the closing step and the view.

``plan_steps`` is a pure function of (map, envelope, config, state), so an online loop can call it
again whenever the map grows, from the state the last executed step left (``Plan.extra
["final_state"]`` or :class:`PlannerState`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import asdict, dataclass

import numpy as np

from ..config import check, field
from ..errors import VoxwalkError
from ..formats.plan import Plan, Pose2D, Step, Stop
from ..mapping.grid import GridMap
from ..robot.envelope import Envelope, EnvelopeConfig
from .movable import MovableConfig, MovableSpace, movable_space
from .step_rules import SliceTables, StepRules
from .view import neck_pitch_rad


@dataclass(frozen=True)
class PlanConfig:
    movable: MovableConfig = field(MovableConfig(), "movable space from the map")
    envelope: EnvelopeConfig = field(EnvelopeConfig(), "robot envelope from the URDF")
    height_margin_m: float = field(0.05, "clearance kept above the body's top [m]")
    width_margin_m: float = field(0.10, "clearance kept beside the body, both sides together [m]")
    depth_margin_m: float = field(0.03, "clearance ahead of / behind the body along x [m]")
    lookahead_m: float = field(3.0, "walking planning space: how far ahead of the body's front slices are "
                                    "considered [m]")
    nominal_step_length_m: float = field(0.20, "step length at the standard waist height [m]")
    step_reach_fraction: float = field(0.7, "at most this fraction of the joint ranges' longest step")
    min_step_length_m: float = field(0.03, "shortest step [m]")
    max_waist_change_m: float = field(0.03, "largest waist-height change per step [m]")
    max_width_change_m: float = field(0.08, "largest body-width change per step [m]")
    single_support_s: float = field(0.8, "single-support duration [s]")
    double_support_s: float = field(0.2, "double-support duration [s]")
    max_steps: int = field(400, "stop after this many steps")
    goal_x_m: float | None = field(None, "stop (normally) once the feet centre reaches this x [m]; null = walk "
                                         "until the map or the space ends")
    view_control: bool = field(True, "neck pitch from eq. (8)-(10); false = level")
    view_covers_margin: bool = field(True, "H of eq. (8)-(10) = standard height + height_margin_m (the height the "
                                           "planner must see free), else the standard height as in the paper")
    start_xy_m: tuple[float, float] | None = field(None, "start (feet centre) [m]; null = the scene's start_xy_m "
                                                         "when a scene is given, else (0, 0)")

    def __post_init__(self):
        for k in ("height_margin_m", "width_margin_m", "depth_margin_m"):
            check(getattr(self, k) >= 0, k, "a non-negative length in metres", getattr(self, k))
        check(self.lookahead_m > 0, "lookahead_m", "a positive distance in metres", self.lookahead_m)
        check(self.nominal_step_length_m > 0, "nominal_step_length_m", "a positive length in metres",
              self.nominal_step_length_m)
        check(0 < self.step_reach_fraction <= 1, "step_reach_fraction", "a fraction in (0, 1]", self.step_reach_fraction)
        check(0 < self.min_step_length_m <= self.nominal_step_length_m, "min_step_length_m",
              "0 < min_step_length_m <= nominal_step_length_m", self.min_step_length_m)
        check(self.max_waist_change_m > 0, "max_waist_change_m", "a positive length in metres", self.max_waist_change_m)
        check(self.max_width_change_m > 0, "max_width_change_m", "a positive length in metres", self.max_width_change_m)
        check(self.single_support_s > 0, "single_support_s", "a positive duration in seconds", self.single_support_s)
        check(self.double_support_s >= 0, "double_support_s", "a non-negative duration in seconds", self.double_support_s)
        check(self.max_steps >= 1, "max_steps", "at least 1", self.max_steps)


@dataclass(frozen=True)
class PlannerState:
    """Where the robot is: feet x positions on the line ``y_m`` (both ``x_m`` = feet together),
    waist height (None = standard), width posture (index into the envelope's narrowing path) and
    the next swing foot."""

    x_m: float
    y_m: float = 0.0
    yaw_rad: float = 0.0
    waist_height_m: float | None = None
    posture_u: float = 0.0
    left_x_m: float | None = None
    right_x_m: float | None = None
    next_swing: str = "left"


def _as_state(start) -> PlannerState:
    if isinstance(start, PlannerState):
        return start
    if isinstance(start, Pose2D):
        return PlannerState(start.x_m, start.y_m, start.yaw_rad)
    if isinstance(start, dict):
        return PlannerState(**start)
    try:
        vals = [float(v) for v in start]
    except TypeError:
        raise VoxwalkError(f"start: expected a PlannerState, a Pose2D or (x_m, y_m), got {start!r}") from None
    if len(vals) not in (2, 3):
        raise VoxwalkError(f"start: expected (x_m, y_m) or (x_m, y_m, yaw_rad), got {start!r}")
    return PlannerState(*vals)


def _finite(v: float) -> float | None:
    return None if v is None or not math.isfinite(v) else float(round(v, 6))


def _other(side: str) -> str:
    return "right" if side == "left" else "left"


@dataclass
class _Walk:
    """The state while planning: feet x, waist height, posture u and next swing foot, the steps so
    far and the posture u after each (for :func:`state_after`)."""

    feet: dict[str, float]
    waist_height_m: float
    posture_u: float
    swing: str
    steps: list[Step] = dataclasses.field(default_factory=list)
    us: list[float] = dataclasses.field(default_factory=list)

    @property
    def centre_x_m(self) -> float:
        return 0.5 * (self.feet["left"] + self.feet["right"])

    def state(self, y_m: float) -> PlannerState:
        return PlannerState(x_m=self.centre_x_m, y_m=y_m, waist_height_m=self.waist_height_m,
                            posture_u=self.posture_u, left_x_m=self.feet["left"], right_x_m=self.feet["right"],
                            next_swing=self.swing)


def _check_start(st: PlannerState, gridmap: GridMap, cfg: PlanConfig, env: Envelope) -> None:
    """The start heads along +x, inside the map, with a known swing foot and posture."""
    if abs(math.remainder(st.yaw_rad, 2 * math.pi)) > 1e-6:
        raise VoxwalkError(f"start yaw_rad: the planner walks along world +x, expected 0, got {st.yaw_rad}")
    spec = gridmap.spec
    xs_map, ys_map = spec.axis_centers(0), spec.axis_centers(1)
    res = spec.resolution_m
    x_lo_ok = xs_map[0] - res / 2 if cfg.movable.prior_free_until_m is None else -np.inf
    if not (x_lo_ok <= st.x_m <= xs_map[-1] + res / 2) or not (ys_map[0] - res / 2 <= st.y_m <= ys_map[-1] + res / 2):
        raise VoxwalkError(
            f"start ({st.x_m:.3f}, {st.y_m:.3f}) m is outside the map (x {xs_map[0]:.3f}..{xs_map[-1]:.3f}, "
            f"y {ys_map[0]:.3f}..{ys_map[-1]:.3f} m)")
    if st.next_swing not in ("left", "right"):
        raise VoxwalkError(f"start next_swing: expected 'left' or 'right', got {st.next_swing!r}")
    if not 0 <= st.posture_u <= len(env.width_postures) - 1:
        raise VoxwalkError(f"start posture_u: expected 0..{len(env.width_postures) - 1}, got {st.posture_u}")


def _window_space(gridmap: GridMap, env: Envelope, cfg: PlanConfig, st: PlannerState) -> MovableSpace:
    """The movable space of the slices the call can reach: the body's back .. max_steps nominal
    steps + front + lookahead; the space the robot stands in is free (unobserved slices behind its
    front count as free)."""
    xs_map, res = gridmap.spec.axis_centers(0), gridmap.spec.resolution_m
    prior = cfg.movable.prior_free_until_m
    own = st.x_m + env.x_front_m + cfg.depth_margin_m
    mcfg = dataclasses.replace(cfg.movable, prior_free_until_m=own if prior is None else max(prior, own))
    reach = st.x_m + cfg.max_steps * cfg.nominal_step_length_m + env.x_front_m + cfg.depth_margin_m + cfg.lookahead_m
    x_hi = min(xs_map[-1], max(reach + res, xs_map[0]))
    return movable_space(gridmap, mcfg, (st.x_m + env.x_back_m - cfg.depth_margin_m - 2 * res, x_hi))


def _start_waist(st: PlannerState, env: Envelope) -> float:
    """The start's waist height (None = standard) within the envelope, at plan.json's precision."""
    h_std, h_min = env.standard_waist_height_m, env.lowest_waist_height_m
    h = h_std if st.waist_height_m is None else float(st.waist_height_m)
    if not h_min - 1e-3 <= h <= h_std + 1e-3:
        raise VoxwalkError(f"start waist_height_m: expected {h_min:.3f}..{h_std:.3f} m (the envelope of "
                           f"{env.robot}), got {h}")
    return math.floor(min(max(h, h_min), h_std) * 1e6 + 1e-6) / 1e6  # the precision plan.json is written with


def _upper_body(env: Envelope, cfg: PlanConfig, waist_height_m: float, posture_u: float) -> dict:
    """The Step fields of the posture at a waist height and posture u: support durations, waist,
    torso, arms and the neck pitch of eq. (8)-(10) (step 5)."""
    view_h = env.standard_height_m + (cfg.height_margin_m if cfg.view_covers_margin else 0.0)
    wp = env.posture_at(posture_u)
    qn = (neck_pitch_rad(view_h, env.camera_height_at(waist_height_m), env.vfov_rad)[0]
          if cfg.view_control else 0.0)
    return {"single_support_s": cfg.single_support_s, "double_support_s": cfg.double_support_s,
            "waist_height_m": waist_height_m, "torso_yaw_rad": round(wp.torso_yaw_rad, 6),
            "torso_pitch_rad": round(env.standard_torso_pitch_rad, 6), "arms": wp.arms,
            "neck_pitch_rad": round(qn, 6)}


def _foot(env: Envelope, y0: float, side: str, x_m: float) -> Pose2D:
    half_spread = env.feet_spread_m / 2
    return Pose2D(x_m, round(y0 + (half_spread if side == "left" else -half_spread), 6), 0.0)


def _walk_ahead(rules: StepRules, env: Envelope, cfg: PlanConfig, y0: float, walk: _Walk) -> str | None:
    """Steps 1-5 for up to ``max_steps`` steps, appended to ``walk``; the stop reason (None: the
    goal is reached). The state is kept at the precision it is written with (1 um, 1 urad), so
    that replanning from a written plan (state_after) repeats the same decisions (the waist
    rounded down and the posture towards narrower: both on the safe side)."""
    last_u = len(env.width_postures) - 1.0
    for _ in range(cfg.max_steps):
        if cfg.goal_x_m is not None and walk.centre_x_m >= cfg.goal_x_m - 1e-9:
            return None
        h, k, swing = walk.waist_height_m, walk.posture_u, walk.swing
        decision, fail_reason, first_fail = rules.decide(walk.feet, swing, h, k)
        if decision is None:
            return fail_reason or first_fail or "no feasible step"
        c = decision.step
        L, land = round(c.length_m, 6), round(c.land_x_m, 6)
        h_next = math.floor(c.waist_height_m * 1e6 + 1e-6) / 1e6
        k_next = min(math.ceil(decision.posture_u * 1e6 - 1e-6) / 1e6, last_u)
        if L == 0.0 and abs(land - walk.feet[swing]) < 1e-9 and abs(h_next - h) < 1e-6 and abs(k_next - k) < 1e-9:
            return first_fail or fail_reason or "no progress possible"  # in place, nothing changes
        hf, wf_sw = rules.T.h_free[c.sweep], decision.free_width_m
        walk.us.append(k_next)
        walk.steps.append(Step(
            index=len(walk.steps), swing_foot=swing, foot=_foot(env, y0, swing, land),
            **_upper_body(env, cfg, h_next, k_next), step_length_m=L,
            free_height_m=_finite(float(hf.min())) if len(hf) else None,
            free_width_m=_finite(float(wf_sw.min())) if len(wf_sw) else None,
            robot_height_m=round(env.robot_height_m(h_next), 6),
            robot_width_m=round(env.width_at(h_next, k_next), 6)))
        walk.feet[swing] = land
        walk.waist_height_m, walk.posture_u = h_next, k_next
        walk.swing = _other(swing)
    return f"max_steps = {cfg.max_steps} reached"


def _close_feet(env: Envelope, cfg: PlanConfig, y0: float, walk: _Walk) -> None:
    """The closing step: the rear foot comes beside the front one (nothing if they are together)."""
    feet = walk.feet
    if abs(feet["left"] - feet["right"]) <= 1e-6:
        return
    rear = "left" if feet["left"] < feet["right"] else "right"
    front_x = max(feet.values())
    h, k = walk.waist_height_m, walk.posture_u
    last = walk.steps[-1] if walk.steps else Step(0, rear, Pose2D(0, 0), 1, 0, h)
    walk.us.append(k)
    walk.steps.append(Step(
        index=len(walk.steps), swing_foot=rear, foot=_foot(env, y0, rear, front_x), **_upper_body(env, cfg, h, k),
        step_length_m=0.0, free_height_m=last.free_height_m,
        free_width_m=last.free_width_m, robot_height_m=last.robot_height_m, robot_width_m=last.robot_width_m))
    feet[rear] = front_x
    walk.swing = _other(rear)


def plan_steps(gridmap: GridMap, envelope: Envelope, cfg: PlanConfig = PlanConfig(), start=(0.0, 0.0),
               movable: MovableSpace | None = None) -> Plan:
    """Plan the steps from ``start`` along +x through the map's movable space (see the module
    docstring). ``movable`` may pass a precomputed :func:`movable_space` of the same map."""
    env = envelope
    st = _as_state(start)
    _check_start(st, gridmap, cfg, env)
    ms = movable if movable is not None else _window_space(gridmap, env, cfg, st)
    y0 = st.y_m
    rules = StepRules(SliceTables(ms, env, cfg, y0), env, cfg, gridmap.spec.axis_centers(0),
                      ms.x_m[-1] + gridmap.spec.resolution_m / 2)
    feet = {"left": st.x_m if st.left_x_m is None else st.left_x_m,
            "right": st.x_m if st.right_x_m is None else st.right_x_m}
    walk = _Walk(feet, _start_waist(st, env), float(st.posture_u), st.next_swing)
    start_state = walk.state(y0)
    stop_reason = _walk_ahead(rules, env, cfg, y0, walk)
    _close_feet(env, cfg, y0, walk)
    stop = None
    if stop_reason is not None:
        x_end = walk.centre_x_m
        stop = Stop(float(round(x_end, 4)), f"{stop_reason}; stopped with the feet together at x = {x_end:.2f} m")
    h_std = env.standard_waist_height_m
    return Plan(robot=env.robot, start=Pose2D(st.x_m, st.y_m, 0.0),
                initial_waist_height_m=round(h_std if st.waist_height_m is None else st.waist_height_m, 6),
                steps=tuple(walk.steps), stop=stop,
                extra={"envelope": env.summary(), "start_state": asdict(start_state),
                       "final_state": asdict(walk.state(y0)), "posture_u": walk.us})


def state_after(plan: Plan, n_steps: int) -> PlannerState:
    """The robot's state once the first ``n_steps`` steps of ``plan`` are executed: the start for
    the next :func:`plan_steps` call of an online loop (0 = the plan's start)."""
    if not 0 <= n_steps <= len(plan.steps):
        raise VoxwalkError(f"state_after: n_steps: expected 0..{len(plan.steps)}, got {n_steps}")
    if n_steps == len(plan.steps) and "final_state" in plan.extra:
        return PlannerState(**plan.extra["final_state"])
    s0 = plan.extra.get("start_state")
    us = plan.extra.get("posture_u", [])
    if s0 is None or len(us) != len(plan.steps):
        raise VoxwalkError("state_after: the plan lacks start_state / posture_u (not written by plan_steps)")
    s0 = PlannerState(**s0)
    if n_steps == 0:
        return s0
    feet = {"left": s0.left_x_m, "right": s0.right_x_m}
    h, u, swing = s0.waist_height_m, s0.posture_u, s0.next_swing
    for s in plan.steps[:n_steps]:
        feet[s.swing_foot] = s.foot.x_m
        h = s.waist_height_m
        u = us[s.index]
        swing = _other(s.swing_foot)
    return PlannerState(x_m=0.5 * (feet["left"] + feet["right"]), y_m=plan.start.y_m, waist_height_m=h,
                        posture_u=u, left_x_m=feet["left"], right_x_m=feet["right"], next_swing=swing)
