"""The navigation run's configuration and its small pure helpers: the walking map's bounds, the
a-priori free regions (start sector, the columns the body has occupied), the state after executed
steps (used by :mod:`voxwalk.online.navigation`)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..config import check, field
from ..errors import VoxwalkError
from ..formats.plan import Plan, Stop, StopKind
from ..mapping.config import STATE_BYTES_PER_VOXEL, MapConfig, check_memory, is_pixel_radius
from ..planning.navigate import NavConfig, NavState
from ..planning.search import wrap
from ..stereo.config import StereoConfig


@dataclass(frozen=True)
class NavRunConfig:
    planner: NavConfig = field(NavConfig(), "the navigation planner")
    map_margin_m: float = field(2.0, "the walking map covers the start and the goal and this much around them [m]")
    vacancy_fill_px: int = field(0, "the walking map's MapConfig.vacancy_fill_px: a voxel whose pixel has no range is "
                                    "cleared by the ranges within this many pixels when it is in front of all of "
                                    "them; 0 = the paper's rule. With stereo, 2 made nav/narrow_slot pass (the "
                                    "competitive filter's 1 px lines on a slanted floor had left voxels unknown in "
                                    "every view: it stalled 2.7 m before its slot) but nav/turn_around stop "
                                    "kinematics instead of reaching its goal, so it is off")
    map_top_m: float = field(2.0, "height of the walking map's top [m] (above it counts as free)")
    band_min_m: float = field(0.3, "accumulate voxels from this far in front of the camera [m] (the gates "
                                   "defaults use 2 m; navigation needs the near field: what is nearer than the "
                                   "stereo range is still crossed by rays to farther surfaces)")
    band_max_m: float = field(5.0, "... up to this far [m]")
    stereo_min_depth_m: float | None = field(
        None, "with stereo depth, the nearest depth the matcher searches in a navigation run [m] (its largest "
              "disparity; replaces stereo.min_depth_m there unless stereo.num_disparities is set; null = "
              "stereo.min_depth_m, the paper's 1 m). Talos's cameras stand 0.5-1 m from a corridor's walls: "
              "at 1 m nav/gates_walled matched 1.4 % of a view's pixels beside the wall and stalled at x = 1.0 m, "
              "at 0.6 m it got to 3.13 m; but at 0.6 m nav/overhead_slab stalled at x = 1.0 m (it passes at 1 m), "
              "so it is off by default")
    stereo_optimistic_min_observations: int = field(1, "with stereo depth, the planner's optimistic reading (path "
                                                       "search, no-path and goal-in-obstacle stops) counts a voxel "
                                                       "as occupied after this many observations (e.g. 3: a stereo "
                                                       "outlier seen once far away does not end the run; measured, "
                                                       "3 turned nav/clutter, dead_end and goal_in_obstacle into "
                                                       "'unobservable' stops; exact depth keeps the planner's own)")
    stereo_final_min_observations: int = field(2, "with stereo depth, a final stop (no path, goal in an obstacle) "
                                                  "must also hold with a voxel counted as occupied after this many "
                                                  "observations (on nav/gates_walled a mismatch seen once from 5 m "
                                                  "put 202 voxels at the goal); exact depth keeps the planner's own")
    initial_gaze_deg: tuple[tuple[float, float], ...] = field(
        ((20.0, 0.0), (20.0, 35.0), (20.0, -35.0), (20.0, 90.0), (20.0, -90.0), (40.0, 0.0), (40.0, 50.0),
         (40.0, -50.0)),
        "(neck pitch down, neck yaw left) [deg] of the views before the first step, clipped to the neck's limits "
        "(90 = as far as it turns: the walls beside the robot)")
    gaze_distance_m: float | None = field(None, "with nothing to look at, aim at the path this far ahead [m]; "
                                                "null = D of eq. (8)-(10)")
    start_sector_radius_m: float = field(1.5, "at the start, columns this close in front of the robot are free a "
                                              "priori where nothing was observed (the near floor is under the "
                                              "cameras' view; the paper gives 3.5 m ahead) [m]")
    start_sector_half_angle_deg: float = field(60.0, "... within this angle of the start heading (the initial scan "
                                                     "sees the upper part of anything there) [deg]")
    observe_distance_m: float = field(0.8, "while the plan waits for unobserved space, steps end at least this far "
                                           "from it (from nearer it is below the view; with stereo at least "
                                           "the matcher's nearest depth) [m]")
    traversed_radius_m: float = field(0.20, "columns within this of a body pose the robot has stood on are free "
                                            "(its own body swept them) [m]")
    max_views: int = field(300, "give up after this many views")
    stall_views: int = field(30, "stop when the body stayed within stall_radius_m over this many views in a row "
                                 "(steps back and forth that never get anywhere; each view's few centimetres "
                                 "reset the max_idle_views count)")
    stall_radius_m: float = field(0.15, "... of the mean of those views' positions [m]")
    research_every_views: int = field(4, "a full path search every this many views; in between the previous "
                                         "path is kept while all of it still fits the map (footsteps and posture "
                                         "are replanned at every view)")
    drift_xy_per_m: float = field(0.0, "odometry drift (the paper's future work): std of the position error the "
                                       "map and planner's pose estimate gain per metre walked [m/m]; 0 = exact poses")
    drift_yaw_per_m: float = field(0.0, "... std of the heading error gained per metre walked [rad/m]")
    drift_seed: int = field(0, "seed of the drift")
    measured_state: bool = field(False, "with --closed-loop, before each plan shift the planner's state by where the "
                                        "simulated feet in support stand against their reference (the feet slip "
                                        "and drift: about 2 cm over a 6 m walk); not with odometry drift. Off by "
                                        "default: the walker checks a step against its own reference feet, so a "
                                        "step planned to its reach from the corrected feet can be refused")
    log_views: bool = field(False, "print one JSON line per view (position, gaze, plan stop, timing)")

    def __post_init__(self):
        check(is_pixel_radius(self.vacancy_fill_px), "vacancy_fill_px", "an integer in 0..16 (pixels)",
              self.vacancy_fill_px)
        check(2 <= self.stall_views <= 100_000, "stall_views", "an integer in 2..100000", self.stall_views)
        for k in ("map_margin_m", "map_top_m", "band_max_m", "traversed_radius_m", "stall_radius_m"):
            v = getattr(self, k)
            check(math.isfinite(v) and v > 0, k, "a positive finite length in metres", v)
        check(self.stereo_min_depth_m is None or (math.isfinite(self.stereo_min_depth_m) and
                                                  self.stereo_min_depth_m > 0), "stereo_min_depth_m",
              "null or a positive finite depth in metres", self.stereo_min_depth_m)
        check(isinstance(self.stereo_optimistic_min_observations, int) and self.stereo_optimistic_min_observations >= 1,
              "stereo_optimistic_min_observations", "an integer >= 1", self.stereo_optimistic_min_observations)
        check(isinstance(self.stereo_final_min_observations, int) and self.stereo_final_min_observations >= 1,
              "stereo_final_min_observations", "an integer >= 1", self.stereo_final_min_observations)
        check(math.isfinite(self.band_min_m) and 0 <= self.band_min_m < self.band_max_m, "band_min_m",
              "0 <= band_min_m < band_max_m", self.band_min_m)
        check(self.gaze_distance_m is None or (math.isfinite(self.gaze_distance_m) and self.gaze_distance_m > 0),
              "gaze_distance_m", "null or a positive distance in metres", self.gaze_distance_m)
        check(1 <= self.max_views <= 100_000, "max_views", "an integer in 1..100000", self.max_views)
        for k in ("drift_xy_per_m", "drift_yaw_per_m"):
            v = getattr(self, k)
            check(math.isfinite(v) and 0 <= v <= 1, k, "a drift in [0, 1] per metre", v)
        check(1 <= self.research_every_views <= 1000, "research_every_views", "an integer in 1..1000",
              self.research_every_views)
        for g in self.initial_gaze_deg:
            check(len(g) == 2 and all(math.isfinite(v) for v in g), "initial_gaze_deg",
                  "a list of (pitch, yaw) pairs of finite degrees", self.initial_gaze_deg)


def nav_stereo_config(stereo: StereoConfig, nav: NavRunConfig) -> StereoConfig:
    """The navigation run's stereo config: ``nav.stereo_min_depth_m`` as the nearest depth searched
    (unless the config fixes the number of disparities itself)."""
    if nav.stereo_min_depth_m is None or stereo.num_disparities is not None:
        return stereo
    if not nav.stereo_min_depth_m < stereo.max_depth_m:
        raise VoxwalkError(f"nav.stereo_min_depth_m: expected a depth below stereo.max_depth_m "
                           f"({stereo.max_depth_m:g} m), got {nav.stereo_min_depth_m:g}")
    return dataclasses.replace(stereo, min_depth_m=nav.stereo_min_depth_m)


def nav_map_config(base: MapConfig, nav: NavRunConfig, start_xy, goal_xy) -> MapConfig:
    """The walking map around the start and the goal (the base config's resolution and p_thd)."""
    m = nav.map_margin_m
    lo = (min(start_xy[0], goal_xy[0]) - m, min(start_xy[1], goal_xy[1]) - m, base.bounds_min_m[2])
    hi = (max(start_xy[0], goal_xy[0]) + m, max(start_xy[1], goal_xy[1]) + m, nav.map_top_m)
    cfg = dataclasses.replace(base, bounds_min_m=lo, bounds_max_m=hi, band_min_m=nav.band_min_m,
                              band_max_m=nav.band_max_m, vacancy_fill_px=nav.vacancy_fill_px)
    # name the goal (it sized the map) before the grid is built: a far goal is refused in one line
    cells = [(b - a) / cfg.resolution_m + 1 for a, b in zip(lo, hi)]
    need_mib = math.prod(cells) * STATE_BYTES_PER_VOXEL / 2**20
    if not need_mib <= cfg.max_memory_mb:
        dist = math.hypot(goal_xy[0] - start_xy[0], goal_xy[1] - start_xy[1])
        raise VoxwalkError(f"goal ({goal_xy[0]:g}, {goal_xy[1]:g}) m: the walking map around start and goal would "
                           f"need {need_mib:.3g} MiB at {cfg.resolution_m:g} m, over max_memory_mb = "
                           f"{cfg.max_memory_mb:g} MiB; choose a nearer goal (this one is {dist:.3g} m from the "
                           f"start), a coarser map resolution_m or a larger max_memory_mb")
    check_memory(cfg.grid_spec(), cfg.max_memory_mb)
    return cfg


def planner_config(nav: NavRunConfig, stereo: bool) -> NavConfig:
    """The run's planner config: ``nav.planner``, with stereo depth its optimistic reading counting a
    voxel occupied after ``nav.stereo_optimistic_min_observations`` observations and its final stops
    confirmed with ``nav.stereo_final_min_observations`` observations."""
    if not stereo:
        return nav.planner
    mv = dataclasses.replace(nav.planner.movable, optimistic_min_observations=nav.stereo_optimistic_min_observations,
                             final_min_observations=nav.stereo_final_min_observations)
    return dataclasses.replace(nav.planner, movable=mv)


def start_sector(spec, start, radius_m: float, half_angle_rad: float) -> np.ndarray:
    """(nx, ny) bool: map columns within ``radius_m`` of the start and ``half_angle_rad`` of its
    heading: free a priori where nothing was observed (the near field under the cameras' view)."""
    xs, ys = spec.axis_centers(0), spec.axis_centers(1)
    dx, dy = xs[:, None] - start[0], ys[None, :] - start[1]
    az = np.abs(wrap(np.arctan2(dy, dx) - start[2]))
    return (np.hypot(dx, dy) <= radius_m) & (az <= half_angle_rad)


def nav_state_after(plan: Plan, n: int) -> NavState:
    """The state once the first ``n`` steps of a :meth:`Navigator.plan` are executed."""
    if not 0 <= n <= len(plan.steps):
        raise VoxwalkError(f"nav_state_after: n: expected 0..{len(plan.steps)}, got {n}")
    st = NavState.from_json(plan.extra["start_state"])
    ul = plan.extra.get("u_levels", [])
    feet = {"left": st.left, "right": st.right}
    h, u, swing = st.waist_height_m, st.u_level, st.next_swing
    for k, s in enumerate(plan.steps[:n]):
        feet[s.swing_foot] = s.foot
        h = s.waist_height_m
        u = ul[k] if k < len(ul) else u
        swing = "right" if s.swing_foot == "left" else "left"
    return NavState(feet["left"], feet["right"], swing, h, u)


def mean_target(plan: Plan) -> list[float] | None:
    """The weighted mean (x, y, z) of the plan's view targets (for the per-view log)."""
    t = plan.extra.get("view_targets_m") or []
    if not t:
        return None
    a = np.asarray(t, float)
    return [round(float(v), 3) for v in np.average(a[:, :3], axis=0, weights=a[:, 3])]


def moved(a, b) -> bool:
    """Whether the body pose or the posture changed between two (pose, waist, width level)."""
    (pa, ha, ua), (pb, hb, ub) = a, b
    return (math.hypot(pb[0] - pa[0], pb[1] - pa[1]) > 0.01 or abs(wrap(pb[2] - pa[2])) > 0.01
            or abs((hb or 0) - (ha or 0)) > 1e-4 or ua != ub)


def traversed_mask(spec, poses: list[tuple[float, float, float]], r: float, body, classes: list[int]) -> np.ndarray:
    """(nx, ny) float32 [m]: how high the robot's own body has filled each column (0 = never):
    the cells of ``body`` (the core :class:`~voxwalk.planning.body.BodyModel`) in posture class
    ``classes[k]`` at pose ``k`` up to their tops (at both heading bins around a pose between two),
    and within ``r`` of each pose the body's top there (an obstacle there would have been in
    contact; above the body, e.g. a beam the robot ducked under, nothing is learnt)."""
    from ..planning.search import pose_bins

    xs, ys = spec.axis_centers(0), spec.axis_centers(1)
    m = np.zeros((len(xs), len(ys)), np.float32)
    res = spec.resolution_m
    for k, (x, y, yaw) in enumerate(poses):
        # the images of every heading bin the planner checks this pose with (between two bins:
        # both, whose union it requires free): the robot's own pose must fit where it stands
        t = np.zeros(0, np.float32)
        for hb in pose_bins(yaw, body.cfg.heading_bins):
            di, dj, tops, _ = body.table(hb)
            t = tops[classes[k]]
            has = t > 0
            if not has.any():
                continue
            ci = int(math.floor((x - xs[0]) / res + 0.5)) + di[has]
            cj = int(math.floor((y - ys[0]) / res + 0.5)) + dj[has]
            ok = (ci >= 0) & (ci < len(xs)) & (cj >= 0) & (cj < len(ys))
            np.maximum.at(m, (ci[ok], cj[ok]), t[has][ok])
        if not (t > 0).any():
            continue
        i0, i1 = np.searchsorted(xs, [x - r, x + r])
        j0, j1 = np.searchsorted(ys, [y - r, y + r])
        if i1 > i0 and j1 > j0:
            disk = (xs[i0:i1, None] - x) ** 2 + (ys[None, j0:j1] - y) ** 2 <= r * r
            m[i0:i1, j0:j1] = np.where(disk, np.maximum(m[i0:i1, j0:j1], float(t.max())), m[i0:i1, j0:j1])
    return m


def idle_views(idle: int, moved_now: bool, walking_to_look: bool, scanning: bool) -> int:
    """The count of views in a row without progress after one more view: reset when the body or
    the posture changed, while the robot walks to a viewpoint (its first steps often only turn it
    round, and ending the run then cut the walk off: nav/offset_opening with stereo), and during the
    initial scan."""
    return 0 if moved_now or walking_to_look or scanning else idle + 1


def stalled(recent_xy_m, views: int, radius_m: float) -> bool:
    """Whether the last ``views`` body positions of ``recent_xy_m`` ((x, y) per view, oldest first)
    all lie within ``radius_m`` of their mean (False while fewer views were made)."""
    if len(recent_xy_m) < views:
        return False
    P = np.asarray(recent_xy_m[-views:], dtype=np.float64)
    return bool(np.max(np.hypot(*(P - P.mean(axis=0)).T)) <= radius_m)


def no_progress_stop(plan: Plan, x: float, y: float, what: str, unconfirmed=()) -> Stop:
    """The run's stop when it makes no progress (``what`` says how): the last plan's kind and
    reason (``unobservable`` when it was waiting for space not observed enough), or the last final
    stop of ``unconfirmed`` (the plans' ``extra["unconfirmed_stop"]`` over the views without
    progress, None where there was none): looking again did not settle the voxels it rests on."""
    unconfirmed = next((u for u in reversed(list(unconfirmed)) if u), None)
    if unconfirmed is not None:
        return Stop(round(x, 4), f"{what}: {unconfirmed['reason']} (on voxels observed fewer times than a final stop "
                    f"asks; looking again did not settle them)", StopKind(unconfirmed["kind"]), round(y, 4))
    kind = plan.stop.kind if plan.stop else StopKind.BLOCKED
    reason = plan.stop.reason if plan.stop else "no step planned"
    if kind == StopKind.UNOBSERVED:
        kind = StopKind.UNOBSERVABLE
    elif kind == StopKind.GOAL_REACHED:  # a plan to the goal whose steps did not move the robot
        kind, reason = StopKind.KINEMATICS, "the plans reach the goal but their first steps (posture changes in " \
                                            "place) did not move the robot"
    return Stop(round(x, 4), f"{what}: {reason}", kind, round(y, 4))
