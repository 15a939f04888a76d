"""The PyBullet walk under the online loop (``voxwalk run --closed-loop``): the committed steps
are fed to one running :class:`~voxwalk.walking.pipeline.WalkSession`."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ..formats.plan import Plan, Pose2D, Step
from ..robot.config import RobotConfig
from ..scene import SceneConfig


SUPPORT_FORCE_N = 300.0  # a foot carries the robot's weight (Talos: ~900 N) above this normal force


class ClosedLoopWalker:
    """The PyBullet walk running under the online loop: steps are appended to one
    :class:`~voxwalk.walking.pipeline.WalkSession` as they are committed, and the simulation runs
    until the pattern generator is one preview horizon short of the committed steps' end, so the
    preview never sees a stop that the next plan will extend."""

    def __init__(self, robot: RobotConfig, scene: SceneConfig, world, out_dir: Path, progress: bool):
        from ..walking.config import load_walk_config

        self.robot, self.scene, self.world, self.out_dir, self.progress = robot, scene, world, out_dir, progress
        self.cfg = dataclasses.replace(load_walk_config(robot.name, None, {}, None), gaze_on_path=True)
        self.lag_ticks = int(round(self.cfg.preview_s / self.cfg.dt_s))
        self.session = None

    def q_meas(self) -> np.ndarray | None:
        return None if self.session is None else np.array(self.session.q_meas)

    def commit(self, steps: list[Step], start: Pose2D, waist0_m: float, final: bool) -> None:
        from ..walking.pipeline import WalkSession

        if steps:
            if self.session is None:
                first = Plan(robot=self.robot.name, start=start, initial_waist_height_m=waist0_m, steps=tuple(steps))
                self.session = WalkSession(first, self.robot, self.cfg, self.out_dir, self.scene,
                                           progress=self.progress, client_id=self.world.client_id, world=self.world)
            else:
                self.session.add_steps(steps)
        if self.session is None:
            return
        end = self.session.gen.pattern.timeline.steps_end
        lag = 0 if final else self.lag_ticks
        while (final or self.session.k < end - lag) and self.session.step():
            pass

    def feet_offset(self, min_force_n: float = SUPPORT_FORCE_N) -> tuple[float, float] | None:
        """(dx, dy) [m]: where the feet carrying weight stand now in the simulation minus where the
        walk's reference put them (the feet slip and drift: about 2 cm over a 6 m walk), averaged
        over those feet; None before the walk or with no foot in support."""
        from ..walking.pipeline import sole_poses

        if self.session is None or not self.session.log["foot_force_n"]:
            return None
        log = self.session.log
        soles = sole_poses(self.session.model, self.session.q_meas)
        force = log["foot_force_n"][-1]
        d = [(soles[n][0] - ref[0], soles[n][1] - ref[1])
             for n, ref in enumerate((log["left_foot_ref"][-1], log["right_foot_ref"][-1])) if force[n] > min_force_n]
        if not d:
            return None
        return float(np.mean([a for a, _ in d])), float(np.mean([b for _, b in d]))

    @property
    def fell(self) -> bool:
        return self.session is not None and self.session.fell

    def finish(self) -> dict | None:
        return None if self.session is None else self.session.finish()
