"""``voxwalk run``: the online loop of the paper, stages in memory.

Each cycle: render the head rig from the robot's current posture (feet, waist height, waist
twist, arms, neck pitch of the last executed step; the neck yaw cancels the waist twist so the
cameras keep looking along the walking axis) → stereo (or the renderer's exact depth) →
accumulate into one 3D grid map (band and p_thd from the config) → plan from the current state
on the map as it is now → execute the first ``steps_per_cycle`` steps → repeat, until the plan
stops for a reason other than "not observed yet", or the goal is reached.

Everything the loop saw is written as a normal dataset (``OUT/capture/``), so every stage can be
re-run offline on it (``voxwalk stereo``/``map``/``plan``); the executed steps are a normal
``plan.json`` that ``voxwalk walk`` simulates (``--walk`` does it at the end).

The loop itself is :class:`voxwalk.online.paper_run.PaperRun`; with a goal, ``run_online`` hands
over to :func:`voxwalk.online.navigation.run_navigation`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from ..config import check, field
from ..errors import VoxwalkError
from ..mapping.config import MapConfig
from ..planning.movable import MovableConfig
from ..planning.planner import PlanConfig
from ..robot.config import RobotConfig
from ..scene import SceneConfig
from ..stereo.config import StereoConfig
from .nav_config import NavRunConfig

UNOBSERVED_MARK = "not observed enough"  # the planner's wording for "the map ends here"
WALK_WIDTH_MARGIN_M = 0.16  # clearance beside the body incl. the walking sway, both sides together [m]


def _default_map() -> MapConfig:
    # The paper's Sec. V walking map at Talos scale: 2 m wide, 2 cm voxels, from above the floor to
    # the boards' top, accumulated 2-4 m in front of the camera with p_thd = 80 %.
    # The top is the robot's standard height and the space above it counts as free (the paper's map is
    # as tall as HRP-2); the band reaches 5 m because Talos's camera, 9 cm below its head top, sees the
    # floor only from D = 3.6 m on (eq. 8-10).
    return MapConfig(bounds_min_m=(0.5, -1.0, 0.04), bounds_max_m=(11.0, 1.0, 1.70), resolution_m=0.02,
                     p_thd=0.8, band_min_m=2.0, band_max_m=5.0, render=False)


def _default_plan() -> PlanConfig:
    # The paper's walking planning space: voxels observed at least twice; occupied = p >= 80 %.
    # Voxels observed fewer times do not block (the shadow behind an overhead bar is never seen by
    # a forward-looking camera). ``hidden_blocks`` (off here) would keep voxels behind a measured
    # surface blocking - the inside of a long box whose side faces the cameras see only at grazing
    # angles - but it also blocks the never-seen shadow above an overhead bar. Nothing ahead of the
    # start is assumed free beyond 3.5 m.
    # The width margin (both sides together) covers the walk's lateral sway: Talos's pelvis swings
    # -5..+7.5 cm about the path in PyBullet (voxwalk walk log), so 0.16 m leaves 0.5 cm a side at the widest swing.
    return PlanConfig(width_margin_m=WALK_WIDTH_MARGIN_M, movable=MovableConfig(p_thd=0.8, min_observations=2, prior_free_until_m=3.5,
                                            free_above_map=True, unobserved_is_free=True))


@dataclass(frozen=True)
class RunConfig:
    depth: Literal["stereo", "gt"] = field("stereo", "range data: stereo matching, or the renderer's exact depth")
    stereo: StereoConfig = field(StereoConfig(), "stereo matcher (paper matcher by default)")
    map: MapConfig = field(_default_map(), "the accumulated walking map (bounds, band, p_thd)")
    plan: PlanConfig = field(_default_plan(), "step planner")
    steps_per_cycle: int = field(2, "steps executed between two views")
    max_cycles: int = field(200, "give up after this many views")
    scan_offsets_deg: tuple[float, ...] = field(
        (10.0, -8.0, 20.0), "when a view allows no step because space ahead is not observed yet, the next "
        "views pitch the neck by these offsets [deg] (positive = further down) in turn before giving up")
    initial_scan: bool = field(True, "before the first step, also look with every scan offset (the near field "
                                     "below the nominal view is otherwise never inside the accumulation band)")
    max_idle_views: int = field(4, "stop after this many views in a row that allow no step")
    gt_inf_as_free: bool = field(True, "with depth = gt, a pixel with no surface (inf) is a ray that hit "
                                       "nothing: its voxels are Vacant (stereo's inf stays 'no range')")
    walk: bool = field(False, "simulate the executed steps in PyBullet at the end (voxwalk walk)")
    closed_loop: bool = field(False, "walk in PyBullet while perceiving: every view is rendered from the simulated "
                                     "robot's measured head pose, and the planned steps are fed to the running "
                                     "pattern generator (implies walking; `walk` is then ignored)")
    goal_xy_m: tuple[float, float] | None = field(None, "navigate to this feet-centre position [m] (whole-body "
                                                        "navigation planner); null = the paper's run: walk ahead along "
                                                        "+x until a stop")
    goal_yaw_rad: float | None = field(None, "with goal_xy_m: the heading to arrive with [rad]; null = any")
    nav: NavRunConfig = field(NavRunConfig(), "navigation to a goal: map around start and goal, planner, gaze")

    def __post_init__(self):
        check(self.steps_per_cycle >= 1, "steps_per_cycle", "at least 1 step", self.steps_per_cycle)
        check(self.max_cycles >= 1, "max_cycles", "at least 1 cycle", self.max_cycles)
        if self.goal_xy_m is not None:
            check(len(self.goal_xy_m) == 2 and all(math.isfinite(v) for v in self.goal_xy_m), "goal_xy_m",
                  "two finite numbers (x, y) in metres", self.goal_xy_m)
        check(self.goal_yaw_rad is None or math.isfinite(self.goal_yaw_rad), "goal_yaw_rad",
              "null or a finite angle in radians", self.goal_yaw_rad)
        check(self.goal_yaw_rad is None or self.goal_xy_m is not None, "goal_yaw_rad", "a goal_xy_m with it",
              self.goal_yaw_rad)


def progress_bar_m(desc: str, total_m: float, enabled: bool):
    """The run's progress bar, in metres towards where it ends (``n`` set by the caller), with a
    postfix for the view, steps and gaze."""
    from tqdm import tqdm

    return tqdm(total=round(max(total_m, 0.0), 2), desc=desc, unit="m", disable=not enabled,
                bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} m [{elapsed}]{postfix}")


def run_online(scene: SceneConfig, robot: RobotConfig, cfg: RunConfig, out_dir: str | Path,
               overwrite: bool = False, progress: bool = True, rerun_path: str | Path | None = None) -> dict:
    """Run the online perception-planning loop on ``scene``; returns the summary. ``rerun_path``:
    also record the run as a Rerun ``.rrd`` (outside ``out_dir``; :mod:`voxwalk.online.recording`),
    written under a temporary name and dropped on any error."""
    from ..formats.plan import load_plan
    from .paper_run import PaperRun

    out_dir = Path(out_dir)
    if out_dir.exists() and any(out_dir.iterdir()) and not overwrite:
        raise VoxwalkError(f"{out_dir}: not empty; pass --overwrite to replace its run")
    if cfg.goal_xy_m is None and abs(scene.start_yaw_rad) > 1e-9:
        raise VoxwalkError(f"scene {scene.name}: start_yaw_rad = {scene.start_yaw_rad}: the planner walks along +x")
    recording = None
    if rerun_path is not None:
        from ..rerun_log import check_rerun_path
        from .recording import RunRecording

        check_rerun_path(rerun_path, out_dir, [])
        recording = RunRecording(rerun_path, robot)
    try:
        if cfg.goal_xy_m is not None:
            from .navigation import run_navigation

            summary = run_navigation(scene, robot, cfg, out_dir, overwrite=overwrite, progress=progress,
                                     recording=recording)
        else:
            run = PaperRun(scene, robot, cfg, out_dir, progress)
            run.recording = recording
            summary = run.run()
    except BaseException:
        if recording is not None:
            recording.close([], None, ok=False)  # no partial recording under the final name
        raise
    if recording is not None:
        recording.close(list(load_plan(out_dir / "plan.json").steps), out_dir / "walk" / "log.npz")
        summary["rerun"] = str(rerun_path)
    return summary
