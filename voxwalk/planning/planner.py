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
from .movable import BLOCK_NAMES, BLOCK_UNOBSERVED, MovableConfig, MovableSpace, movable_space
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


class _Tables:
    """Per-slice quantities that do not depend on the step (the map is fixed during one call)."""

    def __init__(self, ms: MovableSpace, env: Envelope, cfg: PlanConfig, y0: float):
        self.ms, self.env, self.cfg, self.y0 = ms, env, cfg, y0
        last = len(env.width_postures) - 1
        self.narrowest_m = float(env.width_m[:, last].max())
        self.min_walk_width_m = self.narrowest_m + cfg.width_margin_m
        self.h_free, self.h_block = ms.height_at_width(self.min_walk_width_m, y0)
        H = np.maximum.accumulate(env.height_m.max(axis=1))
        hs = env.waist_heights_m
        body = self.h_free - cfg.height_margin_m
        if len(hs) == 1:
            allow = np.where(body >= H[0], hs[0], -np.inf)
        else:
            allow = np.interp(np.minimum(body, H[-1]), H, hs, left=-np.inf)
            allow = np.where(body >= H[-1], hs[-1], allow)
        self.h_allow = allow  # -inf: no safe waist height fits

    def width_allow(self, sl: slice, body_height_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        w, b = self.ms.width_at_height(body_height_m + self.cfg.height_margin_m, self.y0, sl)
        return w - self.cfg.width_margin_m, w, b


def _steps_until(xa: np.ndarray, front: float, L: float, cfg: PlanConfig) -> np.ndarray:
    """Steps after this one before the body's sweep reaches each slice ``xa`` (>= 1). A step in
    place (L = 0) exists to adapt the posture: what the next nominal step would sweep must be met
    at once."""
    n = np.maximum(np.ceil((xa - front) / max(L, cfg.min_step_length_m) - 1e-9), 1.0)
    if L == 0.0:
        n = np.where(xa <= front + cfg.nominal_step_length_m, 1.0, n)
    return n


def _shorter(L: float, min_step_m: float) -> float:
    """Next step length to try when the step is too long to adapt in time: halve it down to the
    shortest step, then 0 (the swing foot lands beside the stance foot: a step in place)."""
    if L <= min_step_m + 1e-9:
        return 0.0
    return max(min_step_m, L / 2)


def plan_steps(gridmap: GridMap, envelope: Envelope, cfg: PlanConfig = PlanConfig(), start=(0.0, 0.0),
               movable: MovableSpace | None = None) -> Plan:
    """Plan the steps from ``start`` along +x through the map's movable space (see the module
    docstring). ``movable`` may pass a precomputed :func:`movable_space` of the same map."""
    env = envelope
    st = _as_state(start)
    if abs(math.remainder(st.yaw_rad, 2 * math.pi)) > 1e-6:
        raise VoxwalkError(f"start yaw_rad: the planner walks along world +x, expected 0, got {st.yaw_rad}")
    spec = gridmap.spec
    xs_map, ys_map = spec.axis_centers(0), spec.axis_centers(1)
    res = spec.resolution_m
    prior = cfg.movable.prior_free_until_m
    x_lo_ok = xs_map[0] - res / 2 if prior is None else -np.inf
    if not (x_lo_ok <= st.x_m <= xs_map[-1] + res / 2) or not (ys_map[0] - res / 2 <= st.y_m <= ys_map[-1] + res / 2):
        raise VoxwalkError(
            f"start ({st.x_m:.3f}, {st.y_m:.3f}) m is outside the map (x {xs_map[0]:.3f}..{xs_map[-1]:.3f}, "
            f"y {ys_map[0]:.3f}..{ys_map[-1]:.3f} m)")
    if st.next_swing not in ("left", "right"):
        raise VoxwalkError(f"start next_swing: expected 'left' or 'right', got {st.next_swing!r}")
    if not 0 <= st.posture_u <= len(env.width_postures) - 1:
        raise VoxwalkError(f"start posture_u: expected 0..{len(env.width_postures) - 1}, got {st.posture_u}")

    # the space the robot stands in is free: unobserved slices behind its front count as free
    own = st.x_m + env.x_front_m + cfg.depth_margin_m
    mcfg = dataclasses.replace(cfg.movable, prior_free_until_m=own if prior is None else max(prior, own))
    # slices the call can reach: the body's back .. max_steps nominal steps + front + lookahead
    reach = st.x_m + cfg.max_steps * cfg.nominal_step_length_m + env.x_front_m + cfg.depth_margin_m + cfg.lookahead_m
    x_hi = min(xs_map[-1], max(reach + res, xs_map[0]))
    ms = movable if movable is not None else movable_space(
        gridmap, mcfg, (st.x_m + env.x_back_m - cfg.depth_margin_m - 2 * res, x_hi))
    T = _Tables(ms, env, cfg, st.y_m)
    h_std, h_min = env.standard_waist_height_m, env.lowest_waist_height_m
    hm, wm, dm = cfg.height_margin_m, cfg.width_margin_m, cfg.depth_margin_m
    y0 = st.y_m
    half_spread = env.feet_spread_m / 2
    view_h = env.standard_height_m + (hm if cfg.view_covers_margin else 0.0)

    feet = {"left": st.x_m if st.left_x_m is None else st.left_x_m,
            "right": st.x_m if st.right_x_m is None else st.right_x_m}
    h = h_std if st.waist_height_m is None else float(st.waist_height_m)
    if not h_min - 1e-3 <= h <= h_std + 1e-3:
        raise VoxwalkError(f"start waist_height_m: expected {h_min:.3f}..{h_std:.3f} m (the envelope of "
                           f"{env.robot}), got {h}")
    h = math.floor(min(max(h, h_min), h_std) * 1e6 + 1e-6) / 1e6  # the precision plan.json is written with
    k = float(st.posture_u)  # position along the envelope's narrowing path
    start_state = PlannerState(x_m=0.5 * (feet["left"] + feet["right"]), y_m=st.y_m, waist_height_m=h, posture_u=k,
                               left_x_m=feet["left"], right_x_m=feet["right"], next_swing=st.next_swing)
    swing = st.next_swing
    steps: list[Step] = []
    us: list[float] = []  # posture u after each step (for state_after)
    stop_reason: str | None = None
    table_end = ms.x_m[-1] + res / 2

    def step_length(hh: float) -> float:
        reach = env.step_length_limit_m(hh)
        return max(cfg.min_step_length_m, min(cfg.nominal_step_length_m, cfg.step_reach_fraction * reach))

    def first_bad(sl: slice, mask: np.ndarray) -> int:
        return sl.start + int(np.argmax(mask))

    def height_reason(i: int) -> str:
        x = ms.x_m[i]
        if T.h_block[i] == BLOCK_UNOBSERVED:
            return (f"space at x = {x:.2f} m is not observed enough (map x {xs_map[0]:.2f}..{xs_map[-1]:.2f} m)")
        return (f"free height {T.h_free[i]:.2f} m at x = {x:.2f} m (at the minimum walking width "
                f"{T.min_walk_width_m:.2f} m) is below the lowest safe posture's {env.lowest_height_m:.2f} m "
                f"+ margin {hm:.2f} m")

    for _ in range(cfg.max_steps):
        stance = "right" if swing == "left" else "left"
        p = 0.5 * (feet["left"] + feet["right"])
        if cfg.goal_x_m is not None and p >= cfg.goal_x_m - 1e-9:
            break
        w = env.width_at(h, k)
        L_try = step_length(h)
        decided = None
        fail_reason, fail_x = None, None
        first_fail = None  # why the full-length step was refused (reported if nothing works)
        for attempt in range(8):
            h_next = h
            for _it in range(2):
                L = L_try if attempt else min(L_try, step_length(min(h, h_next)))
                land = feet[stance] + L
                back = p + env.x_back_m - dm
                front = land + env.x_front_m + dm
                if front > table_end:
                    fail_reason, fail_x = (f"space at x = {front:.2f} m is not observed enough (map x "
                                           f"{xs_map[0]:.2f}..{xs_map[-1]:.2f} m)"), front
                    break
                sw = ms.slices_between(back, front)
                ahead = ms.slices_between(front + 1e-9, front + cfg.lookahead_m)
                ha_sw = T.h_allow[sw]
                if np.any(~np.isfinite(ha_sw)):
                    i = first_bad(sw, ~np.isfinite(ha_sw))
                    fail_reason, fail_x = height_reason(i), ms.x_m[i]
                    break
                lim_sw = float(ha_sw.min()) if len(ha_sw) else h_std
                if h > lim_sw + 1e-6:
                    i = first_bad(sw, ha_sw < h - 1e-9)
                    fail_reason, fail_x = (f"cannot lower the waist in time: {h:.3f} m > {lim_sw:.3f} m allowed at "
                                           f"x = {ms.x_m[i]:.2f} m"), ms.x_m[i]
                    break
                ha = T.h_allow[ahead]
                bad = ~np.isfinite(ha)
                n_ok = int(np.argmax(bad)) if bad.any() else len(ha)
                ha = ha[:n_ok]
                xa = ms.x_m[ahead][:n_ok]
                limiting = ha < h_std - 1e-9  # slices allowing the standard height do not limit rising
                ha, xa = ha[limiting], xa[limiting]
                if len(ha):
                    n = _steps_until(xa, front, L, cfg)
                    r = float(np.max((h - ha) / n))
                else:
                    r = -np.inf
                dh = float(np.clip(r, -cfg.max_waist_change_m, cfg.max_waist_change_m)) if math.isfinite(r) \
                    else -cfg.max_waist_change_m
                h_next = float(np.clip(h - dh, h_min, h_std))
                h_next = min(h_next, lim_sw)
                fail_reason = None
            if fail_reason is not None:
                first_fail = first_fail or fail_reason
                if fail_reason.startswith("cannot") and L_try > 0:
                    L_try = _shorter(L_try, cfg.min_step_length_m)
                    continue
                break
            # width at the chosen height
            body_h = env.robot_height_m(max(h, h_next))
            wa_sw, wf_sw, wb_sw = T.width_allow(sw, body_h)
            w_narrow = env.width_at(h_next, len(env.width_postures) - 1)
            if np.any(wa_sw < w_narrow - 1e-9):
                i = first_bad(sw, wa_sw < w_narrow - 1e-9)
                j = i - sw.start
                if wb_sw[j] == BLOCK_UNOBSERVED:
                    fail_reason = (f"free width {wf_sw[j]:.2f} m at x = {ms.x_m[i]:.2f} m is bounded by space not "
                                   f"observed enough (narrowest posture {w_narrow:.2f} m + margin {wm:.2f} m)")
                else:
                    fail_reason = (f"free width {wf_sw[j]:.2f} m at x = {ms.x_m[i]:.2f} m (at height "
                                   f"{body_h + hm:.2f} m, {BLOCK_NAMES[int(wb_sw[j])]}) is below the narrowest "
                                   f"posture's {w_narrow:.2f} m + margin {wm:.2f} m")
                fail_x = ms.x_m[i]
                break
            lim_w = float(wa_sw.min()) if len(wa_sw) else np.inf
            if w > lim_w + 1e-6:
                first_fail = first_fail or (f"cannot narrow in time: body {w:.3f} m > {lim_w:.3f} m allowed")
                if L_try > 0:
                    L_try = _shorter(L_try, cfg.min_step_length_m)
                    continue
                i = first_bad(sw, wa_sw < w - 1e-9)
                fail_reason, fail_x = (f"cannot narrow in time: body {w:.3f} m > {lim_w:.3f} m allowed at "
                                       f"x = {ms.x_m[i]:.2f} m"), ms.x_m[i]
                break
            # ahead, the body will be no higher than the waist allowed there
            ha_all = T.h_allow[ahead]
            h_there = np.minimum(h_next, np.where(np.isfinite(ha_all), ha_all, h_min))
            wa, _, _ = T.width_allow(ahead, env.body_height_table(h_there))
            okmask = np.isfinite(ha_all) & (wa >= w_narrow - 1e-9)
            n_ok = int(np.argmax(~okmask)) if (~okmask).any() else len(wa)
            wa = wa[:n_ok]
            xa = ms.x_m[ahead][:n_ok]
            limiting = wa < env.width_at(h_next, 0) - 1e-9  # slices allowing the standard width
            wa, xa = wa[limiting], xa[limiting]
            if len(wa):
                n = _steps_until(xa, front, L, cfg)
                rw = float(np.max((w - np.minimum(wa, 1e6)) / n))
            else:
                rw = -np.inf
            # the minimum rate the space ahead demands, capped; never wider than the sweep allows
            drw = float(np.clip(rw, -cfg.max_width_change_m, cfg.max_width_change_m)) if math.isfinite(rw) \
                else -cfg.max_width_change_m
            w_target = min(w - drw, lim_w)
            k_next = env.u_for_width(h_next, w_target)
            decided = (L, land, h_next, k_next, sw, body_h, wf_sw)
            break
        if decided is None:
            stop_reason = fail_reason or first_fail or "no feasible step"
            break
        L, land, h_next, k_next, sw, body_h, wf_sw = decided
        # the state is kept at the precision it is written with (1 um, 1 urad), so that replanning
        # from a written plan (state_after) repeats the same decisions
        # (the waist rounded down and the posture towards narrower: both on the safe side)
        L, land = round(L, 6), round(land, 6)
        h_next = math.floor(h_next * 1e6 + 1e-6) / 1e6
        k_next = min(math.ceil(k_next * 1e6 - 1e-6) / 1e6, len(env.width_postures) - 1.0)
        if L == 0.0 and abs(land - feet[swing]) < 1e-9 and abs(h_next - h) < 1e-6 and abs(k_next - k) < 1e-9:
            stop_reason = first_fail or fail_reason or "no progress possible"  # in place, nothing changes
            break
        wp = env.posture_at(k_next)
        cam = env.camera_height_at(h_next)
        qn = neck_pitch_rad(view_h, cam, env.vfov_rad)[0] if cfg.view_control else 0.0
        hf = T.h_free[sw]
        us.append(k_next)
        steps.append(Step(
            index=len(steps), swing_foot=swing,
            foot=Pose2D(land, round(y0 + (half_spread if swing == "left" else -half_spread), 6), 0.0),
            single_support_s=cfg.single_support_s, double_support_s=cfg.double_support_s,
            waist_height_m=h_next, torso_yaw_rad=round(wp.torso_yaw_rad, 6),
            torso_pitch_rad=round(env.standard_torso_pitch_rad, 6), arms=wp.arms,
            neck_pitch_rad=round(qn, 6), step_length_m=L,
            free_height_m=_finite(float(hf.min())) if len(hf) else None,
            free_width_m=_finite(float(wf_sw.min())) if len(wf_sw) else None,
            robot_height_m=round(env.robot_height_m(h_next), 6),
            robot_width_m=round(env.width_at(h_next, k_next), 6)))
        feet[swing] = land
        h, k = h_next, k_next
        swing = stance
    else:
        stop_reason = f"max_steps = {cfg.max_steps} reached"

    # closing step: the rear foot comes beside the front one
    if abs(feet["left"] - feet["right"]) > 1e-6:
        rear = "left" if feet["left"] < feet["right"] else "right"
        front_x = max(feet.values())
        wp = env.posture_at(k)
        qn = (neck_pitch_rad(view_h, env.camera_height_at(h), env.vfov_rad)[0]
              if cfg.view_control else 0.0)
        last = steps[-1] if steps else Step(0, rear, Pose2D(0, 0), 1, 0, h)
        us.append(k)
        steps.append(Step(
            index=len(steps), swing_foot=rear,
            foot=Pose2D(front_x, round(y0 + (half_spread if rear == "left" else -half_spread), 6), 0.0),
            single_support_s=cfg.single_support_s, double_support_s=cfg.double_support_s,
            waist_height_m=h, torso_yaw_rad=round(wp.torso_yaw_rad, 6),
            torso_pitch_rad=round(env.standard_torso_pitch_rad, 6), arms=wp.arms, neck_pitch_rad=round(qn, 6),
            step_length_m=0.0, free_height_m=last.free_height_m,
            free_width_m=last.free_width_m, robot_height_m=last.robot_height_m, robot_width_m=last.robot_width_m))
        feet[rear] = front_x
        swing = "right" if rear == "left" else "left"
    stop = None
    if stop_reason is not None:
        x_end = 0.5 * (feet["left"] + feet["right"])
        stop = Stop(float(round(x_end, 4)), f"{stop_reason}; stopped with the feet together at x = {x_end:.2f} m")
    final = PlannerState(x_m=0.5 * (feet["left"] + feet["right"]), y_m=y0, waist_height_m=h,
                         posture_u=k, left_x_m=feet["left"], right_x_m=feet["right"],
                         next_swing=swing)
    return Plan(robot=env.robot, start=Pose2D(st.x_m, st.y_m, 0.0),
                initial_waist_height_m=round(h_std if st.waist_height_m is None else st.waist_height_m, 6),
                steps=tuple(steps), stop=stop,
                extra={"envelope": env.summary(), "start_state": asdict(start_state), "final_state": asdict(final),
                       "posture_u": us})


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
        swing = "right" if s.swing_foot == "left" else "left"
    return PlannerState(x_m=0.5 * (feet["left"] + feet["right"]), y_m=plan.start.y_m, waist_height_m=h,
                        posture_u=u, left_x_m=feet["left"], right_x_m=feet["right"], next_swing=swing)
