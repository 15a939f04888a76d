"""Path search over body poses (x, y, heading) on the free-height maps, with the posed body.

A hybrid A* (continuous poses, closed set on a lattice of ``key_res_m`` and the body model's
heading bins) with the walker's motion primitives: a stride forward, a shorter one, a stride
turning by one heading bin, a turn in place, and side steps either way. Each successor pose (and
the middle of a stride) is checked against the map with every posture class of the body ladder
at once (:meth:`BodyModel.fits`); its cost is the walking time of the move in the cheapest class
that fits, times that class's posture cost (ducking, twisting and folding cost time and
stability), times ``1 + unknown_penalty`` where only the optimistic reading (unobserved = free)
lets the body through. So a detour is taken when it is cheaper than ducking, and ducking when
there is no way around. The heuristic is the geodesic distance to the goal on the optimistic
map (scikit-image's minimum-cost-path), at the standard posture's speed (admissible: every
posture cost is >= 1).
"""

from __future__ import annotations

import dataclasses
import heapq
import math
from dataclasses import dataclass

import numpy as np

from ..errors import VoxwalkError
from .body import BodyModel
from .transitions import changes_upper_body
from .freespace import FreeSpace
from .ladder import PostureLadder

CHANGE_FULL, CHANGE_CORE, CHANGE_NOT_OCCUPIED = 0, 1, 2  # PoseChecker.transition_fits' checks, strictest first


@dataclass(frozen=True)
class SearchParams:
    stride_m: float
    short_stride_m: float
    side_step_m: float
    key_res_m: float
    goal_tol_m: float
    goal_yaw_tol_rad: float
    unknown_penalty: float
    side_cost_factor: float
    turn_cost_s: float
    max_expansions: int
    heuristic_weight: float
    heading_bins: int
    change_cost_s: float = 0.0  # per ladder level (waist or width) changed between consecutive poses


@dataclass
class SearchResult:
    """``poses`` (N, 3) x, y, yaw from the start to the goal (empty when none); ``classes`` (N,)
    the cheapest fitting class at each pose (-1 at the start); ``unknown`` (N,) whether the pose
    fits only through unobserved space; ``cost_s``; ``expansions``; ``reason`` when empty or
    partial. ``budget_spent``: the search stopped at ``max_expansions`` (no proof that there is no
    path); ``partial``: ... and ``poses`` lead to the expanded pose nearest the goal by the
    heuristic instead."""

    poses: np.ndarray
    classes: np.ndarray
    unknown: np.ndarray
    cost_s: float
    expansions: int
    reason: str = ""
    budget_spent: bool = False
    partial: bool = False

    @property
    def found(self) -> bool:
        return len(self.poses) > 0


def sweep_samples(dist_m: float, turn_rad: float) -> int:
    """Intervals a move is cut into for checking its sweep (the same cut :func:`densify` makes)."""
    return max(1, int(math.ceil(max(dist_m / SWEEP_SAMPLE_M, abs(turn_rad) / SWEEP_SAMPLE_RAD) - 1e-9)))


def pose_bins(yaw: float, n: int) -> tuple[int, ...]:
    """The body-image heading bins (of ``n``) a pose at ``yaw`` is checked with (see
    :meth:`PoseChecker.bins`): its own within ``BIN_CENTRE_TOL_RAD`` of the bin's centre, else
    the two on either side."""
    w = 2 * math.pi / n
    f = yaw / w
    k = int(round(f))
    if abs(f - k) * w <= BIN_CENTRE_TOL_RAD:
        return (k % n,)
    lo = int(math.floor(f))
    return (lo % n, (lo + 1) % n)


def wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


class PoseChecker:
    """Cheapest fitting posture class of a body pose, memoised on the search lattice. A pose fits
    the *known* map when the ``core`` body (the body itself, margins of a voxel) is in observed free
    space and the full ``body`` (margins and the walker's sway) in space not observed occupied; it
    fits the optimistic map when the full body fits it."""

    def __init__(self, fs: FreeSpace, body: BodyModel, class_cost: np.ndarray, time_per_m: np.ndarray,
                 unknown_penalty: float = 0.0, core: BodyModel | None = None, transitions: tuple | None = None):
        self.fs, self.body = fs, body
        self.core = core if core is not None else body
        self.transitions = transitions  # (core, full) voxwalk.planning.transitions.TransitionImages, or None
        self.unknown_penalty = unknown_penalty
        self.class_cost, self.time_per_m = class_cost, time_per_m
        self.order = np.argsort(class_cost * time_per_m, kind="stable")  # cheapest first
        self.rank = np.argsort(self.order)  # position of each class in order
        self.memo: dict[tuple, tuple[int, bool]] = {}

    def _first_fit_all(self, first_fit, hbs: tuple[int, ...]) -> int:
        """The first class of ``order`` that ``first_fit(hb, order)`` accepts for every bin of
        ``hbs`` (each call skips to the first class its bin accepts: a few compiled calls)."""
        pos, n = 0, len(self.order)
        while pos < n:
            agreed = True
            for hb in hbs:
                k = first_fit(hb, self.order[pos:])
                if k < 0:
                    return -1
                p = int(self.rank[k])
                if p != pos:
                    pos, agreed = p, False
            if agreed:
                return int(self.order[pos])
        return -1

    def bins(self, yaw: float) -> tuple[int, ...]:
        """The body-image heading bins a pose is checked with: its bin when the yaw is within
        ``BIN_CENTRE_TOL_RAD`` of the bin's centre, else the two bins on either side of it: the body
        rotated in between lies inside their union, but for a radial bulge of r (1 - cos(bin / 2))
        (1.3 mm at 0.6 m for 48 bins), wherever it is wider along the turn than a bin moves it
        (r sin(bin / 2): 3.9 cm at 0.6 m)."""
        return pose_bins(yaw, self.body.cfg.heading_bins)

    def fits(self, x: float, y: float, yaw: float) -> tuple[np.ndarray, np.ndarray]:
        """(known, optimistic) (K,) bool fits at a pose."""
        i, j = self.fs.index(x, y)
        k = len(self.body.classes)
        if not self.fs.in_padded(i, j):
            return np.zeros(k, bool), np.zeros(k, bool)
        ok_k, ok_o = np.ones(k, bool), np.ones(k, bool)
        for hb in self.bins(yaw):
            o = self.body.fits_compiled(self.fs.optimistic, i, j, hb)
            m = o if self.fs.margins is None else self.body.fits_compiled(self.fs.margins, i, j, hb)
            ok_o &= o
            ok_k &= self.core.fits_compiled(self.fs.known, i, j, hb) & m
        return ok_k, ok_o

    def transition_fits(self, x: float, y: float, yaw: float, a: int, b: int, s_lo: float = 0.0,
                        s_hi: float = 1.0, check: int = 0) -> bool:
        """Whether the body of the posture change from class ``a`` to ``b`` between shares ``s_lo``
        and ``s_hi`` of it (the postures the walker passes through then:
        :class:`voxwalk.planning.transitions.TransitionImages`) fits the map at a pose. ``check``
        :data:`CHANGE_FULL`: as :meth:`best` checks a class (the core body in observed free space,
        the full body in space not observed occupied); :data:`CHANGE_CORE`: the core body on both;
        :data:`CHANGE_NOT_OCCUPIED`: the core body in space not observed occupied (the arc between
        two postures that each fit observed free space). True without transition images or for a
        change that :func:`~voxwalk.planning.transitions.changes_upper_body` does not count."""
        if self.transitions is None or a == b or not changes_upper_body(self.body.classes[a], self.body.classes[b]):
            return True
        i, j = self.fs.index(x, y)
        if not self.fs.in_padded(i, j):
            return False
        core = self.transitions[0].model(a, b)
        full = core if check != CHANGE_FULL else self.transitions[1].model(a, b)
        known = self.fs.not_occupied if check == CHANGE_NOT_OCCUPIED else self.fs.known
        for k in self.transitions[0].intervals(s_lo, s_hi):
            one = np.array([k], np.int64)
            if not all(core.first_fit_with(known, full, self.fs.not_occupied, i, j, hb, one) == k
                       for hb in self.bins(yaw)):
                return False
        return True

    def best(self, x: float, y: float, yaw: float) -> tuple[int, bool]:
        """(class, unknown): the cheapest class fitting on the known map, else on the optimistic
        one (unknown = True); (-1, False) when none fits."""
        i, j = self.fs.index(x, y)
        hbs = self.bins(yaw)
        key = (i, j, hbs)
        if key in self.memo:
            return self.memo[key]
        if not self.fs.in_padded(i, j):
            out = (-1, False)
        elif len(hbs) == 1:
            # executable: the body itself on observed free space, its margins and sway on space not
            # observed occupied
            hb = hbs[0]
            k = self.core.first_fit_with(self.fs.known, self.body, self.fs.not_occupied, i, j, hb, self.order)
            out = (k, False) if k >= 0 else (self.body.first_fit(self.fs.optimistic, i, j, hb, self.order), True)
            if out[0] < 0:
                out = (-1, False)
        else:  # between two bins: the cheapest class whose images at both fit
            known = lambda hb, order: self.core.first_fit_with(  # noqa: E731
                self.fs.known, self.body, self.fs.not_occupied, i, j, hb, order)
            opt = lambda hb, order: self.body.first_fit(self.fs.optimistic, i, j, hb, order)  # noqa: E731
            k = self._first_fit_all(known, hbs)
            out = (k, False) if k >= 0 else (self._first_fit_all(opt, hbs), True)
            if out[0] < 0:
                out = (-1, False)
        self.memo[key] = out
        return out


def heuristic_field(fs: FreeSpace, checker: PoseChecker, goal_xy: tuple[float, float]) -> np.ndarray:
    """(nx, ny) lower bound of the time [s] from each column to the goal: the geodesic
    (scikit-image's minimum-cost path) over per-column costs [s/m] of the cheapest posture class
    whose body could stand there at some heading on the optimistic map. A necessary condition
    is used: the free height over a disk of the feet region's radius around the column is at least
    the class's top at the body centre (so under a beam only the ducked classes count)."""
    import cv2
    from skimage.graph import MCP_Geometric

    body = checker.body
    r = max(int(round(HEURISTIC_DISK_M / fs.res_m)), 1)
    ker = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
    centre = np.array([img[body.half_x, body.half_y] for img in body.images], np.float64)
    per_m = checker.class_cost * checker.time_per_m
    order = np.argsort(centre, kind="stable")
    tops_sorted = centre[order]
    cummin = np.minimum.accumulate(per_m[order])

    def lower_bound(which: str) -> np.ndarray:
        a = np.ascontiguousarray(np.minimum(fs.unpadded(which), 1e3), np.float32)
        hmin = cv2.erode(a, ker, borderType=cv2.BORDER_CONSTANT, borderValue=0.0)
        k = np.searchsorted(tops_sorted, hmin.astype(np.float64), side="right") - 1
        return np.where(k >= 0, cummin[np.maximum(k, 0)], np.inf)

    c_known, c_opt = lower_bound("known"), lower_bound("optimistic")
    # a class that cannot stand on the known map there pays the unknown penalty (checker.penalty)
    costs = np.minimum(c_known, c_opt * (1.0 + checker.unknown_penalty))
    gi, gj = fs.index(*goal_xy)
    gi, gj = gi - fs.pad, gj - fs.pad
    costs[gi, gj] = max(float(np.min(per_m)), 1e-6)
    mcp = MCP_Geometric(costs, fully_connected=True)
    cum, _ = mcp.find_costs([(gi, gj)])
    return cum * fs.res_m


PARTIAL_MIN_GAIN_S = 0.5  # a spent search's path to its best pose is used when it gains this much heuristic time
SWEEP_SAMPLE_M = 0.05  # a move's body is checked at least this often along it (the margins cover between)
BIN_CENTRE_TOL_RAD = 0.01  # a pose this close to a body-image bin's heading is checked with that bin alone
SWEEP_SAMPLE_RAD = 0.13  # ... and at least every 7.5 deg while it turns (one body-image bin)
HEURISTIC_DISK_M = 0.10  # radius around a body centre that every posture's feet region covers
# lateral shifts tried on a forward stride whose body does not fit (aligning the body with a gap
# narrower than the side-step lattice resolves: a body that fits only 2 cm off the lattice)
NUDGES_M = (0.02, -0.02, 0.04, -0.04, 0.06, -0.06)


def _primitives(p: SearchParams, dtheta: float) -> list[tuple[str, float, float, float]]:
    """(name, forward, left, turn) moves in the heading frame."""
    s, ss, side = p.stride_m, p.short_stride_m, p.side_step_m
    out = [("forward", s, 0.0, 0.0), ("forward", ss, 0.0, 0.0)]
    for sgn in (1.0, -1.0):
        a = sgn * dtheta
        out.append(("arc", s * math.cos(a / 2), s * math.sin(a / 2), a))
        out.append(("turn", 0.0, 0.0, a))
        out.append(("side", 0.0, sgn * side, 0.0))
    return out


def move_fits(checker: PoseChecker, a, b, fw: float, lf: float, turn: float) -> tuple[int, bool]:
    """(class, unknown) of a move from pose ``a`` to pose ``b`` (``fw``/``lf``/``turn`` in ``a``'s
    heading frame): the costliest of the cheapest classes fitting at ``b`` and along the sweep
    between (:func:`sweep_samples`), unknown when any of them fits only the optimistic map;
    (-1, False) when some pose of it fits no class."""
    x, y, yaw = a
    cls, unk = checker.best(*b)
    if cls < 0:
        return -1, False
    c, s = math.cos(yaw), math.sin(yaw)
    n_mid = sweep_samples(math.hypot(fw, lf), turn)
    for t in np.arange(1, n_mid) / max(n_mid, 1):
        mc, munk = checker.best(x + t * (c * fw - s * lf), y + t * (s * fw + c * lf), wrap(yaw + t * turn))
        if mc < 0:
            return -1, False
        if checker.class_cost[mc] * checker.time_per_m[mc] > checker.class_cost[cls] * checker.time_per_m[cls]:
            cls = mc
        unk = unk or munk
    return cls, unk


def change_possible(checker: PoseChecker, dense: np.ndarray, fits: np.ndarray, i: int, a: int, b: int) -> bool:
    """Whether a posture change from class ``a`` to ``b`` can be made at pose ``i`` of a dense path
    with ``fits`` (N, K) (in place when ``b`` fits there, else during the stride to ``i + 1``): its
    arc, the core body, does not meet observed occupied space (unobserved space may yet be seen
    free: only what was seen rules a change out)."""
    n, chk = len(dense), CHANGE_NOT_OCCUPIED
    if fits[i, b] or i + 1 >= n:
        return checker.transition_fits(*dense[i], a, b, 0.0, 1.0, chk)
    if fits[i + 1, a]:
        return checker.transition_fits(*dense[i + 1], a, b, 0.0, 1.0, chk)
    return checker.transition_fits(*dense[i], a, b, 0.0, 0.5, chk) and \
        checker.transition_fits(*dense[i + 1], a, b, 0.5, 1.0, chk)


def search(fs: FreeSpace, checker: PoseChecker, start: tuple[float, float, float],
           goal: tuple[float, float, float | None], p: SearchParams, start_class: int = -1) -> SearchResult:
    """A* from ``start`` to within ``goal_tol_m`` (and ``goal_yaw_tol_rad`` when the goal has a yaw).
    A move whose class differs from the pose it leaves (``start_class`` at the start, -1: none)
    costs ``change_cost_s`` per ladder level more (a detour can be cheaper than ducking in and out)."""
    dth = 2 * math.pi / p.heading_bins
    levels = PostureLadder(checker.body).levels
    hfield = heuristic_field(fs, checker, goal[:2])

    def h_of(x, y):
        i, j = fs.index(x, y)
        i, j = i - fs.pad, j - fs.pad
        if not (0 <= i < hfield.shape[0] and 0 <= j < hfield.shape[1]):
            return math.inf
        return float(hfield[i, j])

    def at_goal(x, y, yaw):
        return math.hypot(x - goal[0], y - goal[1]) <= p.goal_tol_m and (
            goal[2] is None or abs(wrap(yaw - goal[2])) <= p.goal_yaw_tol_rad)

    sx, sy, syaw = start
    h0 = h_of(sx, sy)
    if not math.isfinite(h0):
        return SearchResult(np.zeros((0, 3)), np.zeros(0, int), np.zeros(0, bool), math.inf, 0,
                            "no path: the goal is cut off from the start even through unobserved space")
    prims = _primitives(p, dth)
    key = lambda x, y, yaw: (round(x / p.key_res_m), round(y / p.key_res_m), round(yaw / dth) % p.heading_bins)  # noqa: E731
    k0 = key(sx, sy, syaw)
    g, parent, nodes = {k0: 0.0}, {k0: None}, {k0: (sx, sy, syaw, -1, False)}
    heap, closed, count, expansions = [(h0, 0, k0)], set(), 0, 0
    best_k, best_h = k0, h0  # the expanded pose nearest the goal by the heuristic
    while heap:
        f, _, k = heapq.heappop(heap)
        if k in closed:
            continue
        closed.add(k)
        x, y, yaw, pcls, _ = nodes[k]
        pcls = int(start_class) if k == k0 else pcls
        if at_goal(x, y, yaw):
            return _trace(k, parent, nodes, g[k], expansions)
        hk = h_of(x, y)
        if hk < best_h:
            best_k, best_h = k, hk
        expansions += 1
        if expansions > p.max_expansions:
            break
        succ = list(prims)
        d_goal = math.hypot(goal[0] - x, goal[1] - y)
        if d_goal <= p.stride_m:  # try to land exactly on the goal
            c, s = math.cos(yaw), math.sin(yaw)
            dx, dy = goal[0] - x, goal[1] - y
            succ.append(("snap", c * dx + s * dy, -s * dx + c * dy, 0.0))
        c, s = math.cos(yaw), math.sin(yaw)
        while succ:
            name, fw, lf, turn = succ.pop(0)
            nx_, ny_ = x + c * fw - s * lf, y + s * fw + c * lf
            nyaw = wrap(yaw + turn)
            kk = key(nx_, ny_, nyaw)
            if kk in closed:
                continue
            cls, unk = move_fits(checker, (x, y, yaw), (nx_, ny_, nyaw), fw, lf, turn)
            dist = math.hypot(fw, lf)
            if cls < 0:
                if name == "forward":  # a tight gap: the same stride shifted sideways by a little
                    succ.extend(("nudge", fw, lf + d, 0.0) for d in NUDGES_M)
                continue
            cost = checker.class_cost[cls] * (
                dist * checker.time_per_m[cls] * (p.side_cost_factor if abs(lf) > abs(fw) else 1.0)
                + (p.turn_cost_s * abs(turn) / dth))
            if unk:
                cost *= 1.0 + p.unknown_penalty
            if pcls >= 0 and cls != pcls:
                cost += p.change_cost_s * float(np.abs(levels[cls] - levels[pcls]).sum())
            ng = g[k] + cost
            if ng < g.get(kk, math.inf) - 1e-12:
                hh = h_of(nx_, ny_)
                if not math.isfinite(hh):
                    continue
                g[kk] = ng
                parent[kk] = k
                nodes[kk] = (nx_, ny_, nyaw, cls, unk)
                count += 1
                heapq.heappush(heap, (ng + p.heuristic_weight * hh, count, kk))
    spent = expansions > p.max_expansions
    if spent and best_k != k0 and best_h < h0 - PARTIAL_MIN_GAIN_S:
        r = _trace(best_k, parent, nodes, g[best_k], expansions)
        x, y, _, _, _ = nodes[best_k]
        return dataclasses.replace(r, budget_spent=True, partial=True,
                                   reason=f"search budget of {p.max_expansions} expansions spent: the path so far "
                                          f"ends at ({x:.2f}, {y:.2f}) m")
    why = (f"no path found within {p.max_expansions} expansions" if spent
           else "no path: every way to the goal is blocked for every posture of the robot")
    return SearchResult(np.zeros((0, 3)), np.zeros(0, int), np.zeros(0, bool), math.inf, expansions, why, spent)


def _trace(k, parent, nodes, cost, expansions) -> SearchResult:
    seq = []
    while k is not None:
        seq.append(nodes[k])
        k = parent[k]
    seq.reverse()
    if not seq:
        raise VoxwalkError("search: empty path")
    poses = np.array([[n[0], n[1], n[2]] for n in seq])
    return SearchResult(poses, np.array([n[3] for n in seq]), np.array([n[4] for n in seq]), cost, expansions)
