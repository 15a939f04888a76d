"""The walk's video and snapshots rendered in a second process, in parallel with the simulation.

Rendering a 320x240 video frame with TinyRenderer takes ~50 ms; at 10 frames per simulated
second that is half a second of every simulated second, on the simulation's own thread
(measured: 29 s of a 85 s closed-loop gates run). :class:`ParallelRecorder` keeps the
:class:`~voxwalk.walking.plots.Recorder`'s schedule in the simulating process and sends the
robot's configuration at each capture time to a worker process (``spawn``) that holds its own
PyBullet copy of the scene and the robot, poses the robot there and renders the same frames with
the same :class:`Recorder` (same images: ``tests/walking/test_video.py``). The worker writes
``video.mp4`` and ``snapshots.png``; :meth:`ParallelRecorder.finish` waits for it.
"""

from __future__ import annotations

import multiprocessing as mp
import queue
import time
from pathlib import Path

import numpy as np

from ..errors import VoxwalkError
from .plots import CaptureSchedule

WORKER_START_TIMEOUT_S = 120.0   # the worker imports voxwalk and builds the scene and the robot
WORKER_FINISH_TIMEOUT_S = 600.0  # frames still queued at the end, and the video encoding


def _worker(robot_cfg, scene, cfg, out_dir: str, jobs, results) -> None:
    """The worker process: build the scene and the robot in a DIRECT client, then render each
    ``(t_s, q, frame, snap)`` job until ``None``; put the outputs dict (or an error line)."""
    try:
        import pybullet as pb

        from ..robot.model import load_model
        from ..sim.humanoid import Humanoid, HumanoidSimParams, add_plane
        from .plots import Recorder

        cid = pb.connect(pb.DIRECT)
        floors = []
        if scene is not None:
            from ..sim.world import build_world

            floors = build_world(scene, cid).floor_ids
        if not floors:
            add_plane(cid, cfg.foot_friction)
        hum = Humanoid(cid, load_model(robot_cfg), HumanoidSimParams(
            cfg.position_gain, cfg.velocity_gain, cfg.force_scale, cfg.foot_friction, cfg.sim_urdf,
            cfg.spinning_friction, cfg.contact_stiffness, cfg.contact_damping))
        rec = Recorder(cid, hum.body, cfg, Path(out_dir))
        results.put(("ready", None))
        while (job := jobs.get()) is not None:
            t_s, q, frame, snap = job
            hum.reset(q)
            rec.capture(t_s, q[:3], frame, snap)
        results.put(("done", rec.finish()))
        pb.disconnect(cid)
    except BaseException as e:  # reported to the simulating process, which raises it
        results.put(("error", f"{type(e).__name__}: {e}"))


class ParallelRecorder:
    """The :class:`~voxwalk.walking.plots.Recorder`'s interface (``maybe_capture``, ``finish``)
    with the rendering in a worker process (module docstring)."""

    def __init__(self, robot_cfg, scene, cfg, out_dir: Path):
        ctx = mp.get_context("spawn")  # no fork of a process with Taichi / PyBullet threads
        self.jobs, self.results = ctx.Queue(), ctx.Queue()
        self.schedule = CaptureSchedule(cfg)
        self.proc = ctx.Process(target=_worker, args=(robot_cfg, scene, cfg, str(out_dir), self.jobs, self.results),
                                daemon=True, name="voxwalk-walk-video")
        self.proc.start()
        self.ready = False
        self.wait_s = 0.0  # time finish() waited for the worker

    def maybe_capture(self, t_s: float, q, force: bool = False) -> None:
        frame, snap = self.schedule.due(t_s, force)
        if frame or snap:
            self.jobs.put((float(t_s), np.array(q, np.float64), frame, snap))

    def _get(self, timeout_s: float):
        try:
            kind, value = self.results.get(timeout=timeout_s)
        except queue.Empty:
            self.close()
            raise VoxwalkError(f"walk video: the rendering process gave no answer in {timeout_s:.0f} s") from None
        if kind == "error":
            self.close()
            raise VoxwalkError(f"walk video: the rendering process failed: {value}")
        return kind, value

    def finish(self) -> dict:
        """Wait for the remaining frames and the written video; the outputs dict."""
        t0 = time.perf_counter()
        self.jobs.put(None)
        kind, value = self._get(WORKER_START_TIMEOUT_S + WORKER_FINISH_TIMEOUT_S)
        if kind == "ready":
            kind, value = self._get(WORKER_FINISH_TIMEOUT_S)
        self.proc.join(timeout=30)
        self.wait_s = time.perf_counter() - t0
        return value

    def close(self) -> None:
        """Stop the worker (after an error, or when the walk is abandoned)."""
        if self.proc.is_alive():
            self.proc.terminate()
            self.proc.join(timeout=10)


__all__ = ["ParallelRecorder"]
