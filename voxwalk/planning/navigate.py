"""Whole-body navigation to a goal on the 3D grid map: ``plan_to_goal(map, ...) -> Plan``.

1. *Free space* (:mod:`.freespace`): per map column the free height from the floor, once with
   only observed free space free (``known``) and once with unexplored space free (``optimistic``).
2. *Body* (:mod:`.body`): the posed robot's collision geometry from its URDF, voxelised per
   posture class of a ladder (waist heights x width postures), with clearance margins and the
   walker's sway.
3. *Path* (:mod:`.search`): hybrid A* over body poses (x, y, heading) with forward, turning, side
   and in-place moves; each pose costs the walking time of its cheapest fitting posture times
   that posture's cost (so a detour beats ducking when it is cheaper, and the robot ducks where
   there is no way around), with a penalty where it passes only through unobserved space.
4. *Footsteps and posture* (:mod:`.footsteps`): the paper's rules along the path (waist as high as
   the space allows, changed early at the minimum rate; step length from the height; width by
   twisting, then folding the arms), placed only where the body fits the *known* map.
5. *Stop*: a typed :class:`~voxwalk.formats.plan.StopKind` with its position and a reason for
   people; when the next steps need unobserved space, ``plan.extra["view_targets_m"]`` lists the
   3-D points the cameras must see (the loop looks there).

The plan's ``extra["nav_state"]`` is the robot's state after the last step: the next call's start.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import asdict, dataclass

import numpy as np

from ..config import check, field
from ..errors import VoxwalkError
from ..formats.plan import FINAL_STOP_KINDS, Plan, Pose2D, Step, Stop, StopKind
from ..mapping.grid import GridMap
from ..robot.envelope import Envelope
from .body import CORE_BODY, BodyConfig, BodyModel, body_model
from .dense_path import densify, spread_fits
from .footsteps import PostureRules, StepLimits, foot_at, mid_pose, place_steps
from .freespace import FreeSpace, confirmed_space, free_space
from .ladder import PostureLadder
from .movable import MovableConfig
from .nav_state import NavState
from .reuse import reuse_path
from .search import PoseChecker, SearchParams, search, wrap
from .view import neck_pitch_rad
from .view_targets import change_targets, merge_targets, path_targets



@dataclass(frozen=True)
class NavConfig:
    movable: MovableConfig = field(MovableConfig(p_thd=0.8, min_observations=1, free_above_map=True,
                                                 unknown_gap_voxels=2),
                                   "what is free in the map (unobserved_is_free is ignored: both readings are used; "
                                   "stereo holes of up to 2 voxels inside observed free columns count as free; "
                                   "`voxwalk run` with stereo sets optimistic_min_observations from "
                                   "nav.stereo_optimistic_min_observations)")
    body: BodyConfig = field(BodyConfig(), "the body images of the posture ladder (margins, sway)")
    stride_m: float = field(0.20, "search: length of a stride [m]")
    short_stride_m: float = field(0.10, "search: length of a short stride [m]")
    side_step_m: float = field(0.10, "search: length of a side step [m]")
    key_res_m: float = field(0.10, "search: lattice of the closed set [m]")
    heading_bins: int = field(24, "search: headings of the lattice (a turn primitive is one bin)")
    max_expansions: int = field(40000, "search: give up after this many expanded poses")
    heuristic_weight: float = field(1.5, "search: weight of the heuristic (1 = optimal A*, more = faster, "
                                         "paths at most this factor costlier)")
    goal_tol_m: float = field(0.10, "the goal is reached when the feet centre is this close [m]")
    goal_yaw_tol_rad: float = field(0.20, "... and, when a goal heading is given, the heading this close [rad]")
    unknown_penalty: float = field(1.0, "extra cost factor of a move whose body passes unobserved space")
    side_cost_factor: float = field(1.5, "cost factor of side steps against forward strides")
    turn_cost_s: float = field(0.6, "cost of turning by one heading bin in place [s]")
    duck_cost: float = field(2.0, "extra cost factor at the lowest safe waist height (linear in between)")
    twist_cost: float = field(0.5, "extra cost factor at the largest waist twist (linear in between)")
    fold_cost: float = field(1.0, "extra cost factor with the arms folded")
    change_cost_s: float = field(0.0, "search: cost of a posture change per ladder level (waist or width) "
                                      "between consecutive poses [s]; 0 = changes are free (0.5 passes a box on "
                                      "the line wide and untwisted, but stalls nav/bar_corridor: README)")
    check_transitions: bool = field(True, "a step that moves the arms or twists the waist must fit every posture in "
                                          "between (the hand swings out while the arms fold), not just both ends")
    nominal_step_length_m: float = field(0.20, "step length at the standard waist height [m]")
    step_reach_fraction: float = field(0.7, "at most this fraction of the joint ranges' longest step")
    min_step_length_m: float = field(0.03, "shortest step [m]")
    max_waist_change_m: float = field(0.03, "largest waist-height change per step [m]")
    posture_changes_through_unobserved: bool = field(
        False, "when no placement keeps the postures in between a change (the arms' and waist's arc between two "
               "postures that each fit observed free space) in observed free space, place them in space not "
               "observed occupied (with stereo the space beside the body, nearer than the matcher's range, often "
               "stays unobserved). Off by default: on nav/l_corridor with stereo it let the left hand untwist "
               "into the unobserved corner of the inner wall (a contact); false: the placement stops there")
    feasible_widths: bool = field(
        False, "narrow only to width levels that lead on along the path (a backward pass over it: the levels that "
               "fit and can change one ladder step at a time, each change's arc clear of observed occupied space; "
               "PostureLadder.feasible_widths), not to the widest that fits here. Off by default: replayed, it "
               "passes the nav/gates_walled stereo run's gate-2 trap, but closed loop with exact depth "
               "nav/gates_walled and nav/duck_twist_fold stop kinematics (x = 6.44 and 3.16 m), where the "
               "placement's in-place posture changes undo each other view after view")
    lookahead_m: float = field(3.0, "walking planning space: how far along the path the posture rules look [m]")
    max_side_step_m: float = field(0.10, "largest lateral step beyond the nominal feet spread [m]")
    max_backward_step_m: float = field(0.05, "largest step backwards [m]")
    min_feet_spread_m: float = field(0.15, "feet never closer than this, centre to centre [m]")
    max_turn_step_rad: float = field(0.30, "largest foot yaw change in one step [rad]")
    max_step_distance_m: float = field(0.40, "largest distance from the landing foot to the support foot (the "
                                             "walker's max_step_length_m; below it the envelope's reach at the "
                                             "waist height) [m]")
    single_support_s: float = field(0.8, "single-support duration [s]")
    double_support_s: float = field(0.2, "double-support duration [s]")
    max_steps: int = field(400, "steps planned in one call at most")
    start_free_radius_m: float | None = field(None, "a disk this large around the start is free a priori where the "
                                                    "map has seen no obstacle [m] (the robot stands there and can turn "
                                                    "in place; beside it its own arms hide that space from its "
                                                    "cameras); null = the reach of the body itself (its turning radius) plus a short "
                                                    "stride: the room it turns and starts in")
    start_seen_radius_m: float | None = field(None, "... and out to this radius where the cameras have looked over "
                                                    "the column (its floor is below their view) [m]; null = the "
                                                    "cameras' blind radius (the nearest floor they can see at the "
                                                    "standard posture, from the kinematics)")
    free_above_camera: bool = field(True, "in the known reading, space above the standard camera height that was "
                                          "not observed but is not HIDDEN counts as free: above the cameras' horizon "
                                          "stereo rarely has a surface to measure free space against (the head's top "
                                          "is above its cameras); space behind a measured surface (above an "
                                          "overhang's underside) still blocks")
    view_control: bool = field(True, "neck pitch from eq. (8)-(10) when nothing needs looking at; false = level")

    def __post_init__(self):
        for k in ("stride_m", "short_stride_m", "side_step_m", "key_res_m", "goal_tol_m", "goal_yaw_tol_rad",
                  "turn_cost_s", "nominal_step_length_m", "min_step_length_m", "max_waist_change_m", "lookahead_m",
                  "min_feet_spread_m", "max_turn_step_rad", "single_support_s", "max_step_distance_m"):
            v = getattr(self, k)
            check(isinstance(v, (int, float)) and math.isfinite(v) and v > 0, k, "a positive finite number", v)
        for k in ("unknown_penalty", "side_cost_factor", "duck_cost", "twist_cost", "fold_cost", "change_cost_s",
                  "max_side_step_m",
                  "max_backward_step_m", "double_support_s"):
            v = getattr(self, k)
            check(isinstance(v, (int, float)) and math.isfinite(v) and v >= 0, k, "a non-negative finite number", v)
        for k in ("start_free_radius_m", "start_seen_radius_m"):
            v = getattr(self, k)
            check(v is None or (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0), k,
                  "null or a non-negative length in metres", v)
        check(math.isfinite(self.heuristic_weight) and self.heuristic_weight >= 1, "heuristic_weight",
              "a factor >= 1", self.heuristic_weight)
        check(self.side_cost_factor >= 1, "side_cost_factor", "a factor >= 1", self.side_cost_factor)
        check(0 < self.step_reach_fraction <= 1, "step_reach_fraction", "a fraction in (0, 1]", self.step_reach_fraction)
        check(self.min_step_length_m <= self.nominal_step_length_m, "min_step_length_m",
              "<= nominal_step_length_m", self.min_step_length_m)
        check(1 <= self.max_expansions <= 10_000_000, "max_expansions", "an integer in 1..1e7", self.max_expansions)
        check(4 <= self.heading_bins <= 360, "heading_bins", "an integer in 4..360", self.heading_bins)
        check(1 <= self.max_steps <= 100_000, "max_steps", "an integer in 1..1e5", self.max_steps)


@dataclass(frozen=True)
class Goal:
    x_m: float
    y_m: float
    yaw_rad: float | None = None

    def __post_init__(self):
        for k in ("x_m", "y_m") + (("yaw_rad",) if self.yaw_rad is not None else ()):
            v = getattr(self, k)
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise VoxwalkError(f"goal {k}: expected a finite number, got {v!r}")


def navigator(robot, env: Envelope, res_m: float, cfg: NavConfig = NavConfig(), env_cfg=None) -> "Navigator":
    """A :class:`Navigator` for ``robot`` at a map resolution: the full body model (margins and
    sway from ``cfg.body``) and the core one (the body itself), both cached."""
    from ..robot.envelope import EnvelopeConfig
    from .transitions import TransitionImages

    ec = env_cfg if env_cfg is not None else EnvelopeConfig()
    full = body_model(robot, env, res_m, cfg.body, ec)
    core = body_model(robot, env, res_m, dataclasses.replace(cfg.body, **CORE_BODY), ec)
    if cfg.start_free_radius_m is None:
        cfg = dataclasses.replace(cfg, start_free_radius_m=round(core.reach_m() + cfg.short_stride_m, 3))
    if cfg.free_above_camera and cfg.movable.unobserved_free_above_m is None:
        z_cam = round(float(env.camera_height_at(env.standard_waist_height_m)), 3)
        cfg = dataclasses.replace(cfg, movable=dataclasses.replace(cfg.movable, unobserved_free_above_m=z_cam))
    if cfg.start_seen_radius_m is None:
        from ..robot.posture import PostureModel
        from .view import nearest_floor_seen_m

        r = nearest_floor_seen_m(PostureModel(robot, ec), env.standard_waist_height_m)
        cfg = dataclasses.replace(cfg, start_seen_radius_m=round(r, 3) if math.isfinite(r) else 0.0)
    changes = (TransitionImages(robot, core, ec), TransitionImages(robot, full, ec)) if cfg.check_transitions else None
    return Navigator(env, full, cfg, core, changes)


class Navigator:
    """Plans on one robot and one map resolution; keeps the body models and the costs."""

    def __init__(self, env: Envelope, body: BodyModel, cfg: NavConfig = NavConfig(), core: BodyModel | None = None,
                 transitions: tuple | None = None):
        if cfg.start_free_radius_m is None or cfg.start_seen_radius_m is None:
            raise VoxwalkError("Navigator: start_free_radius_m, start_seen_radius_m: expected radii in metres "
                               "(navigator() resolves null from the body and the cameras)")
        self.env, self.body, self.cfg = env, body, cfg
        self.ladder = PostureLadder(body)
        self.core = core if core is not None else body
        self.transitions = transitions  # (core, full) TransitionImages of posture changes (None: not checked)
        h_std, h_min = env.standard_waist_height_m, env.lowest_waist_height_m
        ymax = max((abs(w.torso_yaw_rad) for w in env.width_postures if w.arms == "standard"), default=0.0) or 1.0
        cost, tpm = [], []
        for c in body.classes:
            duck = (h_std - c.waist_height_m) / max(h_std - h_min, 1e-9)
            twist = abs(c.torso_yaw_rad) / ymax if c.arms == "standard" else 0.0
            cost.append(1.0 + cfg.duck_cost * duck + cfg.twist_cost * twist + cfg.fold_cost * (c.arms == "folded"))
            tpm.append((cfg.single_support_s + cfg.double_support_s) / self.step_length_m(c.waist_height_m))
        self.class_cost, self.time_per_m = np.array(cost), np.array(tpm)
        self.limits = StepLimits(cfg.nominal_step_length_m, cfg.max_backward_step_m, cfg.max_side_step_m,
                                 cfg.min_feet_spread_m, cfg.max_turn_step_rad, cfg.max_step_distance_m)
        self.rules = PostureRules(cfg.max_waist_change_m, cfg.lookahead_m, cfg.nominal_step_length_m,
                                  cfg.step_reach_fraction, cfg.min_step_length_m,
                                  changes_through_unobserved=cfg.posture_changes_through_unobserved,
                                  feasible_widths=cfg.feasible_widths)
        self.params = SearchParams(cfg.stride_m, cfg.short_stride_m, cfg.side_step_m, cfg.key_res_m, cfg.goal_tol_m,
                                   cfg.goal_yaw_tol_rad, cfg.unknown_penalty, cfg.side_cost_factor, cfg.turn_cost_s,
                                   cfg.max_expansions, cfg.heuristic_weight, cfg.heading_bins, cfg.change_cost_s)

    def step_length_m(self, waist_m: float) -> float:
        c = self.cfg
        return max(c.min_step_length_m, min(c.nominal_step_length_m,
                                            c.step_reach_fraction * self.env.step_length_limit_m(waist_m)))

    # ------------------------------------------------------------------------------------
    def free_space(self, gm: GridMap, start_xy: tuple[float, float] | None = None,
                   prior_mask: np.ndarray | None = None, seen_prior_mask: np.ndarray | None = None,
                   prior_heights_m: np.ndarray | None = None) -> FreeSpace:
        """The map's free space (:func:`~.freespace.free_space`) with the start disk of
        ``cfg.start_free_radius_m`` free a priori, and out to ``cfg.start_seen_radius_m`` where the
        cameras have looked over it."""
        if abs(gm.spec.resolution_m - self.body.res_m) > 1e-9:
            raise VoxwalkError(f"map resolution {gm.spec.resolution_m} m: expected the body model's "
                               f"{self.body.res_m} m")
        c = self.cfg
        disks = [] if start_xy is None else [(start_xy[0], start_xy[1], c.start_free_radius_m)]
        seen_disks = [] if start_xy is None else [(start_xy[0], start_xy[1], c.start_seen_radius_m)]
        return free_space(gm, c.movable, self.body.radius_cells + 2, self.body.cfg.levels_m, disks, prior_mask,
                          seen_prior_mask, seen_disks, prior_heights_m)

    def plan(self, gm: GridMap, state: NavState, goal: Goal, fs: FreeSpace | None = None,
             previous_path: np.ndarray | None = None) -> Plan:
        """Plan from ``state`` to ``goal`` on ``gm`` (see the module docstring). With
        ``previous_path`` (the ``extra["path"]`` of an earlier plan), its rest from the pose nearest
        the robot is reused when every pose of its sweep still fits (else a new search runs)."""
        env, cfg = self.env, self.cfg
        h = env.standard_waist_height_m if state.waist_height_m is None else float(state.waist_height_m)
        if not env.lowest_waist_height_m - 1e-3 <= h <= env.standard_waist_height_m + 1e-3:
            raise VoxwalkError(f"start waist_height_m: expected {env.lowest_waist_height_m:.3f}.."
                               f"{env.standard_waist_height_m:.3f} m, got {h}")
        start = state.body_pose
        fs = fs if fs is not None else self.free_space(gm, start[:2])
        checker = PoseChecker(fs, self.body, self.class_cost, self.time_per_m, cfg.unknown_penalty, self.core, self.transitions)
        extra = {"goal": {"x_m": goal.x_m, "y_m": goal.y_m, "yaw_rad": goal.yaw_rad},
                 "start_state": state.to_json(), "planner": "navigate"}
        stop, poses, partial, info = self._route(fs, checker, state, goal, previous_path)
        if stop is not None and stop.kind in FINAL_STOP_KINDS and fs.inside(goal.x_m, goal.y_m):
            # a final stop must hold with each occupied voxel observed final_min_observations times
            # (a stereo mismatch seen once far away does not end the run): else plan on that
            # reading, the steps still only where the body fits what was observed, and look (a goal
            # outside the map stays outside on every reading)
            fs2 = confirmed_space(gm, fs, cfg.movable)
            if fs2 is not None:
                ck2 = PoseChecker(fs2, self.body, self.class_cost, self.time_per_m, cfg.unknown_penalty, self.core,
                                  self.transitions)
                stop2, poses2, partial2, info2 = self._route(fs2, ck2, state, goal, None)
                if stop2 is None or stop2.kind is StopKind.GOAL_REACHED:
                    extra["unconfirmed_stop"] = {"kind": stop.kind.value, "reason": stop.reason}
                    fs, checker, stop, poses, partial, info = fs2, ck2, stop2, poses2, partial2, info2
        if info is not None:
            extra["search"] = info
        if stop is not None:
            return self._done(state, [], stop, extra, [])
        if goal.yaw_rad is not None and partial is None:
            poses[-1, 2] = goal.yaw_rad
        extra["path"] = [[round(float(v), 4) for v in p] for p in poses]
        dense, checked = densify(poses)
        fk = np.zeros((len(dense), len(self.body.classes)), bool)
        fo = np.zeros_like(fk)
        for i in np.nonzero(checked)[0]:
            fk[i], fo[i] = checker.fits(*dense[i])
        fk, fo = spread_fits(fk, checked), spread_fits(fo, checked)
        target = np.array([checker.best(*p)[0] if c else -1 for p, c in zip(dense, checked)])
        for i in range(len(target)):  # unchecked poses: the next checked one's class
            if not checked[i]:
                nxt = i + int(np.argmax(checked[i:]))
                target[i] = target[nxt]
        fk[0] = fk[0] | fo[0]  # the body stands where it stands
        feet = {"left": state.left, "right": state.right}
        ul = min(max(int(state.u_level), 0), len(self.body.u_levels) - 1)
        pl = place_steps(dense, fk, fo, self.body, env, self.limits, self.rules, feet, state.next_swing, h, ul,
                         cfg.max_steps, checker, target)
        steps = [self._step(k, ps, fs, checker) for k, ps in enumerate(pl.steps)]
        extra["u_levels"] = [int(ps.u_level) for ps in pl.steps]
        extra["placement_attempt"] = pl.attempt
        last_h = pl.steps[-1].waist_height_m if pl.steps else h
        last_ul = pl.steps[-1].u_level if pl.steps else ul
        swing = ("right" if pl.steps[-1].swing == "left" else "left") if pl.steps else state.next_swing
        st = NavState(pl.final_feet["left"], pl.final_feet["right"], swing, last_h, last_ul)
        targets = []
        if pl.stop_kind is not None:
            close, st = self.closing_step(st, steps[-1] if steps else None)
            extra["closing_step"] = close is not None
            if close is not None:
                steps.append(close)
                extra["u_levels"].append(st.u_level)
        if pl.stop_kind is None:
            bx, by, _ = st.body_pose
            stop = Stop(round(bx, 4), "goal reached", StopKind.GOAL_REACHED, round(by, 4)) if partial is None \
                else Stop(round(bx, 4), partial.reason, StopKind.MAX_STEPS, round(by, 4))
        else:
            i = min(pl.stop_index + 1, len(dense) - 1)
            # the stalled posture change's arc first (needed here), then the path's bodies ahead
            arc = [] if pl.change is None else change_targets(self.transitions, fs, dense[pl.stop_index], pl.change)
            targets = merge_targets(arc + path_targets(self.core, fs, checker, dense, pl.stop_index))
            extra["change_targets"] = int(sum(len(a) for a in arc))
            stop = Stop(round(float(dense[i, 0]), 4), pl.stop_reason, pl.stop_kind, round(float(dense[i, 1]), 4))
        return self._done(st, steps, stop, extra, targets)

    # ------------------------------------------------------------------------------------
    def _route(self, fs: FreeSpace, checker: PoseChecker, state: NavState, goal: Goal,
               previous_path) -> tuple[Stop | None, np.ndarray | None, object, dict | None]:
        """(stop or None, path poses, the spent search's result if its path ends short of the goal,
        the search's figures for ``extra["search"]``) on one reading of the map."""
        cfg, start = self.cfg, state.body_pose
        if not fs.inside(goal.x_m, goal.y_m):
            x0, x1, y0, y1 = fs.extent_m()
            return Stop(goal.x_m, f"goal ({goal.x_m:.2f}, {goal.y_m:.2f}) m is outside the map (x {x0:.2f}..{x1:.2f}, "
                        f"y {y0:.2f}..{y1:.2f} m)", StopKind.UNREACHABLE_GOAL, goal.y_m), None, None, None
        if not self._goal_possible(checker, goal):
            return Stop(goal.x_m, f"goal ({goal.x_m:.2f}, {goal.y_m:.2f}) m: no posture of the robot fits there "
                        f"(inside or against an obstacle)", StopKind.UNREACHABLE_GOAL, goal.y_m), None, None, None
        gdist = math.hypot(goal.x_m - start[0], goal.y_m - start[1])
        if gdist <= cfg.goal_tol_m and (goal.yaw_rad is None or abs(wrap(goal.yaw_rad - start[2])) <= cfg.goal_yaw_tol_rad):
            return Stop(start[0], "goal reached", StopKind.GOAL_REACHED, start[1]), None, None, None
        poses = reuse_path(checker, start, previous_path, (goal.x_m, goal.y_m), cfg.goal_tol_m)
        if poses is not None:
            return None, poses, None, {"expansions": 0, "reused": True}
        res = search(fs, checker, start, (goal.x_m, goal.y_m, goal.yaw_rad), self.params, self.state_class(state))
        info = {"expansions": res.expansions, "reused": False, "cost_s": None if not res.found else round(res.cost_s, 3)}
        if not res.found:  # a spent budget proves nothing: a budget stop, not a final one
            return Stop(start[0], res.reason, StopKind.MAX_STEPS if res.budget_spent else StopKind.NO_PATH,
                        start[1]), None, None, info
        info["partial"] = res.partial
        return None, res.poses.copy(), res if res.partial else None, info

    def state_class(self, state: NavState) -> int:
        """The body class of the state's posture (its waist rounded up to a ladder level), -1 when
        the state gives no waist height."""
        if state.waist_height_m is None:
            return -1
        return self.ladder.class_at(state.waist_height_m, min(max(state.u_level, 0), self.ladder.nu - 1))

    def _goal_possible(self, checker: PoseChecker, goal: Goal) -> bool:
        yaws = [goal.yaw_rad] if goal.yaw_rad is not None else \
            [k * 2 * math.pi / self.cfg.heading_bins for k in range(self.cfg.heading_bins)]
        return any(checker.best(goal.x_m, goal.y_m, y)[0] >= 0 for y in yaws)

    def body_clearance(self, fs: FreeSpace, cls: int, pose) -> tuple[float, float]:
        """(least free height above the posed body incl. margins and sway on the map's space not
        observed occupied, least free height over its footprint on the known map) [m]."""
        i, j = fs.index(pose[0], pose[1])
        di, dj, h, t, lev = self.body.cells(fs.not_occupied, cls, i, j, self.body.heading_bin(pose[2]))
        floor_h = fs.known[0, i + di, j + dj]
        return float(np.min(h - t)), float(np.min(floor_h))

    def _step(self, k: int, ps, fs: FreeSpace, checker: PoseChecker) -> Step:
        env, cfg = self.env, self.cfg
        c = self.body.classes[ps.body_class]
        wp = env.posture_at(float(self.body.u_levels[ps.u_level]))
        clear, free_h = self.body_clearance(fs, ps.body_class, ps.body_pose)
        view_h = env.standard_height_m + self.body.cfg.height_margin_m
        qn = neck_pitch_rad(view_h, env.camera_height_at(ps.waist_height_m), env.vfov_rad)[0] if cfg.view_control else 0.0
        fin = lambda v: None if not math.isfinite(v) else round(v, 4)  # noqa: E731
        return Step(index=k, swing_foot=ps.swing, foot=Pose2D(round(ps.foot.x_m, 6), round(ps.foot.y_m, 6),
                                                              round(ps.foot.yaw_rad, 6)),
                    single_support_s=cfg.single_support_s, double_support_s=cfg.double_support_s,
                    waist_height_m=round(ps.waist_height_m, 6), torso_yaw_rad=round(wp.torso_yaw_rad, 6),
                    torso_pitch_rad=round(env.standard_torso_pitch_rad, 6), arms=wp.arms,
                    neck_pitch_rad=round(qn, 6), step_length_m=ps.step_length_m, free_height_m=fin(free_h), free_width_m=None,
                    robot_height_m=round(c.height_m, 4), robot_width_m=round(c.width_m, 4),
                    posture_class=int(ps.body_class), body_clearance_m=fin(clear))

    def closing_step(self, st: NavState, last: Step | None) -> tuple[Step | None, NavState]:
        """The step that brings the rear foot beside the front one, in the posture of ``last``
        (None if the feet are already together). The one place a closing step is built."""
        if st.feet_together():
            return None, st
        c, s = math.cos(st.left.yaw_rad), math.sin(st.left.yaw_rad)
        ahead_left = c * (st.left.x_m - st.right.x_m) + s * (st.left.y_m - st.right.y_m) > 0
        front, rear = ("left", "right") if ahead_left else ("right", "left")
        fp = st.left if front == "left" else st.right
        half = self.env.feet_spread_m / 2 * (1.0 if front == "left" else -1.0)
        body = (fp.x_m + math.sin(fp.yaw_rad) * half, fp.y_m - math.cos(fp.yaw_rad) * half, fp.yaw_rad)
        land = foot_at(body, rear, self.env.feet_spread_m)
        new = NavState(land if rear == "left" else st.left, land if rear == "right" else st.right,
                       front, st.waist_height_m, st.u_level)
        h = self.env.standard_waist_height_m if st.waist_height_m is None else st.waist_height_m
        base = last if last is not None else Step(0, rear, land, self.cfg.single_support_s,
                                                  self.cfg.double_support_s, h)
        step = Step(**{**asdict(base), "foot": Pose2D(round(land.x_m, 6), round(land.y_m, 6), round(land.yaw_rad, 6)),
                       "swing_foot": rear, "index": 0 if last is None else last.index + 1, "step_length_m": 0.0})
        return step, new

    def _done(self, st: NavState, steps: list[Step], stop: Stop, extra: dict, targets: list) -> Plan:
        extra = dict(extra)
        extra["nav_state"] = st.to_json()
        extra["view_targets_m"] = targets
        bx, by, byaw = mid_pose(*(Pose2D(**extra["start_state"][k]) for k in ("left", "right")))
        return Plan(robot=self.env.robot, start=Pose2D(round(bx, 6), round(by, 6), round(byaw, 6)),
                    initial_waist_height_m=round(self.env.standard_waist_height_m if extra["start_state"]["waist_height_m"]
                                                 is None else extra["start_state"]["waist_height_m"], 6),
                    steps=tuple(steps), stop=stop, extra=extra)
