"""``voxwalk run --rerun FILE.rrd``: the online loop as a Rerun recording (entity paths and
timelines: :mod:`voxwalk.rerun_log`). Per view: the three cameras (pose, intrinsics, image; the
left one's depth and stereo disparity), the occupied voxels after the update and the plan made
from them; at the end the executed steps and, when the run walked, the simulated robot's bodies
and the CoM/ZMP series from the walk's ``log.npz``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..formats.plan import Plan, Step
from ..robot.config import RobotConfig
from ..rerun_log import RerunLog, log_gridmap, log_walk_npz


def planned_time_s(steps: list[Step]) -> float:
    """Planned duration [s] of ``steps`` (single + double support of each)."""
    return float(sum(s.single_support_s + s.double_support_s for s in steps))


def view_time_s(walker, executed: list[Step]) -> float:
    """The ``time_s`` of a view: the closed-loop walk's simulated time, else the planned time of
    the steps executed before it."""
    session = getattr(walker, "session", None)
    return float(session.t_s) if session is not None else planned_time_s(executed)


class RunRecording:
    """One run's recording, written under a temporary name until :meth:`close` (dropped on error)."""

    def __init__(self, path: str | Path, robot: RobotConfig, application_id: str = "voxwalk run"):
        self.robot = robot
        self.log = RerunLog(path, application_id=application_id)
        self.views = 0
        self._bounds = False

    def view(self, view: int, time_s: float, images: dict, poses: dict, depth_m: np.ndarray,
             disparity_px: np.ndarray | None, gm, plan: Plan | None) -> None:
        """One view of the loop at simulated time ``time_s``; ``poses``: world_from_cam per camera
        as the map saw them; ``gm``: the map after this view's update."""
        log, cam = self.log, self.robot.rig.camera
        log.set_view(view, time_s)
        if not self._bounds:
            log.bounds("world/map/bounds", gm.spec.origin_m, gm.spec.bounds_max_m)
            self._bounds = True
        for name, img in images.items():
            left = name == "left"
            log.camera(name, poses[name], cam.K, (cam.width_px, cam.height_px), image=img,
                       depth_m=depth_m if left else None, disparity_px=disparity_px if left else None)
        log_gridmap(log, gm)
        if plan is not None:
            log.footsteps("world/plan/footsteps", plan.steps, self.robot.foot_length_m, self.robot.foot_width_m)
        self.views += 1

    def close(self, executed: list[Step], walk_log: Path | None, ok: bool = True) -> Path:
        """The executed steps, the walk (``walk_log``: a walk's log.npz, when it exists) and the file."""
        try:
            if ok:
                self.log.footsteps("world/steps", executed, self.robot.foot_length_m, self.robot.foot_width_m,
                                   static=True)
                if walk_log is not None and Path(walk_log).is_file():
                    log_walk_npz(self.log, walk_log, self.robot)
        except BaseException:
            self.log.close(ok=False)
            raise
        return self.log.close(ok=ok)


__all__ = ["RunRecording", "planned_time_s", "view_time_s"]
