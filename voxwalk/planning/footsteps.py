"""Footsteps and posture along a searched path (the paper's rules, generalised from a straight
line to a path of body poses).

The path is resampled where the search checked it (every 5 cm and half heading bin). At every dense pose the body
ladder's fits on the *known* map give, per waist level, the widest width level that fits. Then
footsteps are placed greedily: each swing foot lands on its side of the furthest dense pose that
the legs reach from the stance foot (forward reach from the waist height, side step, turn per
step: :class:`StepLimits`), with a posture chosen by the paper's rules:

* waist height as high as the space allows, lowered *early at the minimum rate*: the largest
  ``(h - h_allow_i) / n_i`` over the dense poses ``i`` of the look-ahead, ``n_i`` the steps left
  before the body gets there, capped at ``max_waist_change_m`` per step; with nothing limiting
  ahead it rises back by at most the same cap;
* step length from the height (the joint ranges' reach at the lower of the two waist heights);
* width by the narrowing path (waist twist, then folded arms), one ladder level per step, started
  as soon as a pose of the look-ahead needs a narrower level, relaxed only when the whole
  look-ahead allows the wider one.

The step's sweep (the dense poses its body passes) must fit on the known map at the step's
conservative class (the higher of the two waist heights, the wider of the two widths). A step in
place may change the posture (within the new waist's reach). Placement stops where the next pose
fits only through unobserved space (``unobserved``), not at all (``blocked``) or the legs cannot
follow (``kinematics``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from ..formats.plan import Pose2D, StopKind
from .body import BodyModel
from .dense_path import LANDING_STEP_M, progress_along
from .ladder import PostureLadder
from .search import CHANGE_CORE, CHANGE_FULL, CHANGE_NOT_OCCUPIED, PoseChecker, change_possible, wrap


@dataclass(frozen=True)
class StepLimits:
    """What one step of the walker may do, in the stance foot's frame."""

    max_forward_m: float      # swing foot ahead of the stance foot (at the standard waist; scaled by reach)
    max_backward_m: float
    max_side_m: float         # extra lateral spread beyond the nominal feet spread
    min_spread_m: float       # feet never closer than this (centre to centre, laterally)
    max_turn_rad: float       # swing foot yaw relative to the stance foot
    max_distance_m: float = math.inf  # landing to support foot, the walker's cap (max_step_length_m)


@dataclass(frozen=True)
class PostureRules:
    max_waist_change_m: float
    lookahead_m: float
    nominal_step_length_m: float
    step_reach_fraction: float
    min_step_length_m: float
    width_lead: float = 2.0  # a width change starts when the steps left <= width_lead x the levels to go + 1
    changes_through_unobserved: bool = False  # last attempt: a change's arc in space not observed occupied
    feasible_widths: bool = False  # narrow to the widest level that leads on (PostureLadder.feasible_widths)


STALL_MARK = "no step placed from"  # in a stop reason: the placement stalled on a posture change
# place_steps' attempts when the posture could not change in time, in order: (width_lead, how the
# postures in between a change are checked: PoseChecker.transition_fits' CHANGE_*)
PLACEMENT_ATTEMPTS = ((2.0, CHANGE_FULL), (8.0, CHANGE_FULL), (2.0, CHANGE_CORE), (8.0, CHANGE_CORE),
                      (2.0, CHANGE_NOT_OCCUPIED))


@dataclass
class PlacedStep:
    swing: str
    foot: Pose2D
    waist_height_m: float
    u_level: int
    body_class: int
    body_pose: tuple[float, float, float]
    step_length_m: float = 0.0      # the landing ahead of the support foot, in its frame
    in_place: bool = False          # a posture change in place (_Placer.in_place), not a landing


@dataclass
class Placement:
    steps: list[PlacedStep]
    stop_kind: StopKind | None
    stop_reason: str
    stop_index: int                 # dense index where placement stopped
    final_feet: dict = field(default_factory=dict)
    attempt: int = 0                # the index in PLACEMENT_ATTEMPTS of the attempt that gave it
    change: tuple[int, int] | None = None  # stalled on a posture change: (from class, to class)


def foot_at(pose, side: str, spread_m: float) -> Pose2D:
    x, y, yaw = pose
    o = spread_m / 2 if side == "left" else -spread_m / 2
    return Pose2D(float(x - math.sin(yaw) * o), float(y + math.cos(yaw) * o), float(wrap(yaw)))


FOOT_ON_PATH_M = 0.03  # a foot this near (+ its yaw error x half the spread) a dense pose's foot place stands on it


def foot_index(dense: np.ndarray, foot: Pose2D, side: str, spread_m: float) -> int:
    """The dense pose whose ``side`` foot place ``foot`` stands on (the nearest, the first of equals, within
    ``FOOT_ON_PATH_M``; else 0): that foot's landings lie beyond it (a front foot half a stride ahead of
    the body does not "land" a few millimetres behind where it stands)."""
    o = spread_m / 2 if side == "left" else -spread_m / 2
    c, s = np.cos(dense[:, 2]), np.sin(dense[:, 2])
    d = np.hypot(foot.x_m - (dense[:, 0] - s * o), foot.y_m - (dense[:, 1] + c * o)) + \
        abs(o) * np.abs(wrap(dense[:, 2] - foot.yaw_rad))
    k = int(np.argmin(d))
    return k if d[k] <= FOOT_ON_PATH_M else 0


def mid_pose(a: Pose2D, b: Pose2D) -> tuple[float, float, float]:
    return (0.5 * (a.x_m + b.x_m), 0.5 * (a.y_m + b.y_m), wrap(a.yaw_rad + 0.5 * wrap(b.yaw_rad - a.yaw_rad)))


def reachable(stance: Pose2D, land: Pose2D, swing: str, lim: StepLimits, fwd_max_m: float, spread_m: float,
              max_dist_m: float = math.inf) -> bool:
    """Whether the swing foot can land at ``land`` from ``stance`` (in the stance foot's frame, and
    at most ``max_dist_m`` from it: the walker's own check)."""
    c, s = math.cos(stance.yaw_rad), math.sin(stance.yaw_rad)
    dx, dy = land.x_m - stance.x_m, land.y_m - stance.y_m
    if math.hypot(dx, dy) > max_dist_m + 1e-9:
        return False
    fx, fy = c * dx + s * dy, -s * dx + c * dy
    lat = fy if swing == "left" else -fy
    if not (-lim.max_backward_m - 1e-9 <= fx <= fwd_max_m + 1e-9):
        return False
    if not (lim.min_spread_m - 1e-9 <= lat <= spread_m + lim.max_side_m + 1e-9):
        return False
    return abs(wrap(land.yaw_rad - stance.yaw_rad)) <= lim.max_turn_rad + 1e-9


class _Placer:
    """State of one greedy placement (see :func:`place_steps`)."""

    def __init__(self, dense, fits_known, fits_opt, body, env, lim, rules, checker, target_cls=None,
                 change_check: int = CHANGE_FULL):
        self.dense, self.fk, self.fo, self.body, self.env, self.target_cls = dense, fits_known, fits_opt, body, env, \
            target_cls
        self.change_check = change_check  # how the postures in between a change are checked (CHANGE_*)
        self.lim, self.rules, self.checker = lim, rules, checker
        self.lad, self.N = PostureLadder(body), len(dense)
        self.hl_tab, self.ul_tab = self.lad.allow_tables(fits_known)
        self.feas = None  # without rules.feasible_widths every level that fits leads on
        if rules.feasible_widths:
            self.feas = self.lad.feasible_widths(fits_known, lambda i, a, b: checker is None or change_possible(
                checker, dense, fits_known, i, a, b))
            self.ul_tab = self.lad.feasible_width_table(fits_known, self.feas)  # the widest that leads on
        self.hl_opt, _ = self.lad.allow_tables(fits_opt)
        self.spread = env.feet_spread_m
        self.s = progress_along(dense, self.spread / 2)

    def leads_on(self, i: int, h: float, ul: int, uc: int) -> bool:
        """Whether width ``uc`` (waist ``h``, from ``ul``) at dense pose ``i`` leads on (``self.feas``; kept or
        changed to), or no width does at that waist (nothing to choose from)."""
        if self.feas is None:
            return True
        wl = self.lad.level_at_or_above(h)
        return bool(self.feas[i, wl, uc]) or not self.feas[i, wl].any()

    def step_len(self, h: float) -> float:
        r = self.rules
        return max(r.min_step_length_m, min(r.nominal_step_length_m,
                                            r.step_reach_fraction * self.env.step_length_limit_m(h)))

    def lookahead(self, b: int) -> list[int]:
        out = []
        for i in range(b + 1, self.N):
            if self.s[i] - self.s[b] > self.rules.lookahead_m or self.hl_tab[i] < 0:
                break
            out.append(i)
        return out

    def preferred(self, b: int, h: float, ul: int) -> tuple[float, int]:
        """The paper's rules: (waist, width level) for the next step."""
        lad, env, r = self.lad, self.env, self.rules
        ahead = self.lookahead(b)
        L = self.step_len(h)
        if ahead:
            ha = lad.waist_desc[self.hl_tab[ahead]]
            n = np.maximum(np.ceil((self.s[ahead] - self.s[b]) / max(L, r.min_step_length_m) - 1e-9), 1.0)
            rate = float(np.max((h - ha) / n))
            h_next = h - min(rate, r.max_waist_change_m) if rate > 1e-9 else \
                min(h + r.max_waist_change_m, float(ha.min()))
        else:
            h_next = h + r.max_waist_change_m if self.hl_tab[b] == 0 else h
        h_next = float(np.clip(h_next, env.lowest_waist_height_m, env.standard_waist_height_m))
        wl_next = lad.level_at_or_above(h_next)
        need = np.array([self.ul_tab[i, lad.level_at_or_above(min(h_next, lad.waist_desc[self.hl_tab[i]]))]
                         for i in ahead], dtype=np.int64)
        ul_next = ul
        if len(need):
            # one width level per step, started when the steps left are no more than width_lead
            # times the levels still to go (early, not at the last moment), counted in standard
            # strides: a ducked body's short steps would start the change nearer the narrow place,
            # where the arms' arc in between has less room (nav/duck_twist_fold with stereo)
            n = np.maximum(np.ceil((self.s[ahead] - self.s[b]) / max(L, r.nominal_step_length_m) - 1e-9), 1.0)
            late = (need > ul) & (n <= r.width_lead * (need - ul) + 1)
            if late.any():
                ul_next = min(ul + 1, lad.nu - 1)
        if ul_next == ul and ul > 0 and (not len(need) or need.max() <= ul - 1) and self.ul_tab[b, wl_next] <= ul - 1:
            ul_next = ul - 1
        return h_next, ul_next

    def candidates(self, h: float, ul: int, h_pref: float, ul_pref: int) -> list[tuple[float, int]]:
        r, env = self.rules, self.env
        hs = [h_pref]
        for hc in (h - r.max_waist_change_m, h, h + r.max_waist_change_m):
            hc = float(np.clip(hc, env.lowest_waist_height_m, env.standard_waist_height_m))
            if all(abs(hc - x) > 1e-6 for x in hs):
                hs.append(hc)
        us = sorted(range(self.lad.nu), key=lambda u: (abs(u - ul_pref), u))
        return [(hc, uc) for hc in hs for uc in us]

    def classes(self, h: float, ul: int, hc: float, uc: int) -> tuple[int, int]:
        """(before, after) classes of a step changing (h, ul) -> (hc, uc), both at the higher waist."""
        wl = self.lad.level_at_or_above(max(h, hc))
        return int(self.lad.cls[wl, ul]), int(self.lad.cls[wl, uc])

    def fits_sweep(self, sweep, c0: int, c1: int, bp) -> bool:
        """Every pose of the sweep fits the posture before or after the step (the change happens
        during it), the poses where it ends fit the posture after, and so does the body between
        the feet where the step lands."""
        sweep = list(sweep)
        if not all(self.fk[i, c0] or self.fk[i, c1] for i in sweep) or not self.fk[sweep[-1], c1]:
            return False
        if self.checker is not None:
            # a change of arms or waist yaw: at each pose of the sweep the postures in between that
            # the walker passes through near it (the change's share there, +- one pose) fit
            if c0 != c1:
                m = max(len(sweep) - 1, 1)
                for n, i in enumerate(sweep):
                    lo, hi = (0.0, 1.0) if len(sweep) == 1 else ((n - 1) / m, (n + 1) / m)
                    if not self.checker.transition_fits(*self.dense[i], c0, c1, max(lo, 0.0), min(hi, 1.0),
                                                        self.change_check):
                        return False
            ok_k, _ = self.checker.fits(*bp)
            return bool(ok_k[c1])
        return True

    def dmax(self, h: float, hc: float) -> float:
        """The walker refuses a landing farther from the support foot than the envelope's longest
        step at the waist height (as a distance between the feet), capped: at the lower of the two."""
        return min(self.lim.max_distance_m, math.hypot(self.env.step_length_limit_m(min(h, hc)), self.spread))

    def in_place(self, feet, idx, swing, b, h, ul, hc, uc):
        """A posture change (hc, uc) in place: the swing foot lands where it stands, or beside the
        stance foot when the new waist no longer reaches it there (a lower waist reaches less);
        (j, foot, body pose, body index, class) or None."""
        stance = "right" if swing == "left" else "left"
        c0, c1 = self.classes(h, ul, hc, uc)
        L, dmax = self.step_len(min(h, hc)), self.dmax(h, hc)
        st, stay = feet[stance], feet[swing]
        for j, land in ((idx[swing], stay), (idx[stance], foot_at(self.dense[idx[stance]], swing, self.spread))):
            ok = math.hypot(land.x_m - st.x_m, land.y_m - st.y_m) <= dmax + 1e-9 if land is stay else \
                reachable(st, land, swing, self.lim, L, self.spread, dmax)  # standing: only the walker's distance
            if ok and self.leads_on(b, hc, ul, uc) and self.fits_sweep([b], c0, c1, mid_pose(st, land)):
                return j, land, mid_pose(st, land), b, c1
        return None

    def landing(self, feet, idx, swing, b, h, ul, hc, uc):
        """The furthest reachable landing (j, foot, body pose, body index) for posture (hc, uc)."""
        stance = "right" if swing == "left" else "left"
        L, dmax = self.step_len(min(h, hc)), self.dmax(h, hc)
        c0, c1 = self.classes(h, ul, hc, uc)
        cands = []
        for j in range(idx[swing] + 1, self.N):
            land = foot_at(self.dense[j], swing, self.spread)
            if reachable(feet[stance], land, swing, self.lim, L, self.spread, dmax):
                cands.append(j)
            elif self.s[j] - self.s[idx[stance]] > L + self.lim.max_side_m + 0.5:
                break
        change = abs(hc - h) > 1e-6 or uc != ul
        for j in reversed(cands):
            land = foot_at(self.dense[j], swing, self.spread)
            yaw = self.dense[j, 2]
            if change and math.cos(yaw) * (land.x_m - feet[swing].x_m) + math.sin(yaw) * (
                    land.y_m - feet[swing].y_m) < LANDING_STEP_M:
                continue  # the foot would not move on: a change in place (in_place), not a landing
            bp = mid_pose(feet[stance], land)
            b_new = max(b, (idx[stance] + j) // 2)
            if self.leads_on(b_new, hc, ul, uc) and self.fits_sweep(range(b, b_new + 1), c0, c1, bp):
                return j, land, bp, b_new, c1
        return None

    def target_ahead(self, b: int, h: float, ul: int) -> tuple[int, int] | None:
        """(current class, the search's class at the first pose ahead that the current posture does
        not fit, -1 where none fits), or None (no search classes, or the posture fits all the way)."""
        if self.target_cls is None:
            return None
        cur = self.lad.class_at(h, ul)
        for i in range(b + 1, self.N):
            if not self.fk[i, cur]:
                return cur, int(self.target_cls[i])
        return None

    def towards_target(self, b: int, h: float, ul: int) -> list[tuple[float, int]]:
        """In-place candidates: towards the search's class at the first pose ahead that the
        current posture does not fit (waist by at most the rate cap, width level directly)."""
        ahead = self.target_ahead(b, h, ul)
        if ahead is None or ahead[1] < 0:
            return []
        c = self.body.classes[ahead[1]]
        dh = float(np.clip(c.waist_height_m - h, -self.rules.max_waist_change_m, self.rules.max_waist_change_m))
        ut = int(np.searchsorted(self.body.u_levels, c.u - 1e-9))
        return [(h + dh, ut), (h + dh, ul), (h, ut)]

    def in_place_order(self, b: int, h: float, ul: int, cands: list) -> list:
        """In-place candidates reordered for the first pose ahead that the current posture does not
        fit: those that fit there, then waist changes towards the highest waist at which the current
        width fits there (the search's class may be out of reach: arms that cannot fold in the room
        left), then the rest in their order."""
        cls = self.lad.class_at
        i = next((i for i in range(b + 1, self.N) if not self.fk[i, cls(h, ul)]), None)
        if i is None:
            return cands
        top = next((self.lad.waist_desc[wl] for wl in range(self.lad.nw)
                    if self.lad.cls[wl, ul] >= 0 and self.fk[i, self.lad.cls[wl, ul]]), None)
        toward = lambda hc, uc: top is not None and uc == ul and abs(hc - top) < abs(h - top) - 1e-6  # noqa: E731
        return sorted(cands, key=lambda c: 0 if cls(*c) >= 0 and self.fk[i, cls(*c)] else 1 if toward(*c) else 2)

    def wanted_change(self, b: int, h: float, ul: int) -> tuple[int, int] | None:
        """(current class, the class it must change to), or None: the change a stalled placement
        could not make (:meth:`target_ahead`)."""
        ahead = self.target_ahead(b, h, ul)
        return ahead if ahead is not None and ahead[1] >= 0 and ahead[1] != ahead[0] else None

    def stop_at(self, b: int, h: float, ul: int) -> tuple[StopKind, str]:
        d = self.dense
        i_bad = min(b + 1, self.N - 1)
        for i in range(b + 1, self.N):
            if self.hl_tab[i] < 0:
                i_bad = i
                break
        where = f"({d[i_bad, 0]:.2f}, {d[i_bad, 1]:.2f}) m"
        # the body fits beyond a longest step from here, yet no step was found: the posture could not change in
        # time (the placement retries; the stop keeps the space ahead's kind: a later map may leave room)
        stalled = "" if self.s[i_bad] - self.s[b] <= self.lim.max_distance_m else \
            f"; no step placed from ({d[b, 0]:.2f}, {d[b, 1]:.2f}) m: the posture could not change in time there"
        if self.hl_tab[i_bad] < 0 and self.hl_opt[i_bad] >= 0:
            return StopKind.UNOBSERVED, f"the body at {where} would enter space not observed enough{stalled}"
        if self.hl_tab[i_bad] < 0:
            return StopKind.BLOCKED, f"no posture of the robot fits at {where}{stalled}"
        return StopKind.KINEMATICS, (f"cannot adapt the posture in time before {where} (waist {h:.3f} m, "
                                     f"width level {ul})")


MAX_IN_PLACE_STEPS = 12  # posture changes in place in a row before giving up

def place_steps(dense: np.ndarray, fits_known: np.ndarray, fits_opt: np.ndarray, body: BodyModel, env,
                lim: StepLimits, rules: PostureRules, feet: dict, swing: str, waist_m: float, u_level: int,
                max_steps: int, checker: PoseChecker | None = None,
                target_cls: np.ndarray | None = None) -> Placement:
    """Greedy footstep placement along ``dense`` (see the module docstring). ``feet``: the current
    'left'/'right' :class:`Pose2D`; ``swing``: the next swing foot; ``waist_m``/``u_level``: the
    current posture. The body starts at dense[0]. ``target_cls`` (M,): the search's cheapest
    fitting class per dense pose (-1 none), the goal of in-place posture changes. When the posture
    could not change in time (folding the arms needs room the last steps before an opening lack),
    the placement is redone (``PLACEMENT_ATTEMPTS``) with the width changes started earlier, then
    with the postures in between a change checked with the body's own margin only, and last (with
    ``rules.changes_through_unobserved``) in space not observed occupied: the classes themselves,
    at both ends of a change, keep their sway margins and observed free space."""
    for k, (lead, check) in enumerate(PLACEMENT_ATTEMPTS):
        if (check != CHANGE_FULL and checker is None) or (check == CHANGE_NOT_OCCUPIED and not
                                                          rules.changes_through_unobserved):
            break  # nothing else to try
        pl = _place_once(dense, fits_known, fits_opt, body, env, lim, dataclasses.replace(rules, width_lead=lead),
                         dict(feet), swing, waist_m, u_level, max_steps, checker, target_cls, check)
        pl.attempt = k
        if pl.stop_kind != StopKind.KINEMATICS and STALL_MARK not in pl.stop_reason:
            break
    return pl


def _place_once(dense, fits_known, fits_opt, body: BodyModel, env, lim: StepLimits, rules: PostureRules, feet: dict,
                swing: str, waist_m: float, u_level: int, max_steps: int, checker, target_cls,
                change_check: int) -> Placement:
    P = _Placer(dense, fits_known, fits_opt, body, env, lim, rules, checker, target_cls, change_check)
    N = P.N
    idx = {k: foot_index(dense, feet[k], k, P.spread) for k in ("left", "right")}
    b, h, ul = 0, float(waist_m), int(u_level)
    out: list[PlacedStep] = []
    in_place = 0  # steps in place in a row at the end of ``out``
    for _ in range(max_steps):
        if idx["left"] == N - 1 and idx["right"] == N - 1:
            return Placement(out, None, "", b, dict(feet))
        h_pref, ul_pref = P.preferred(b, h, ul)
        placed, post = None, None
        for hc, uc in P.candidates(h, ul, h_pref, ul_pref):
            placed = P.landing(feet, idx, swing, b, h, ul, hc, uc)
            if placed is not None:
                post = (hc, uc)
                break
        progress = placed is not None
        if placed is None and in_place < MAX_IN_PLACE_STEPS:
            # a step in place towards the posture the search found for the next pose that the
            # current posture does not fit
            for hc, uc in P.in_place_order(b, h, ul, P.towards_target(b, h, ul) +
                                           P.candidates(h, ul, h_pref, ul_pref)):
                if abs(hc - h) < 1e-6 and uc == ul:
                    continue
                placed = P.in_place(feet, idx, swing, b, h, ul, hc, uc)
                if placed is not None:
                    post = (hc, uc)
                    break
        if placed is None:
            kind, reason = P.stop_at(b, h, ul)
            # posture changes in place that did not lead to progress are dropped (the feet did not move)
            del out[len(out) - in_place:]
            if in_place:
                h, ul = (out[-1].waist_height_m, out[-1].u_level) if out else (float(waist_m), int(u_level))
            change = P.wanted_change(b, h, ul) if STALL_MARK in reason else None
            return Placement(out, kind, reason, b, dict(feet), change=change)
        in_place = 0 if progress else in_place + 1
        j, land, bp, b_new, cls = placed
        h, ul = round(post[0], 6), post[1]
        sup = feet["right" if swing == "left" else "left"]
        ahead = math.cos(sup.yaw_rad) * (land.x_m - sup.x_m) + math.sin(sup.yaw_rad) * (land.y_m - sup.y_m)
        out.append(PlacedStep(swing, land, h, ul, cls, bp, round(ahead, 6), not progress))
        feet[swing] = land
        idx[swing] = j
        b = b_new
        swing = "right" if swing == "left" else "left"
    return Placement(out, StopKind.MAX_STEPS, f"max_steps = {max_steps} reached", b, dict(feet))
