"""The walk's video and snapshots rendered in a second process, in parallel with the simulation.

Rendering a 320x240 video frame with TinyRenderer takes ~50 ms; at 10 frames per simulated
second that is half a second of every simulated second, on the simulation's own thread
(measured: 29 s of a 85 s closed-loop gates run). :class:`ParallelRecorder` keeps the
:class:`~voxwalk.walking.plots.Recorder`'s schedule in the simulating process and sends the
robot's configuration at each capture time to a worker process that holds its own
PyBullet copy of the scene and the robot, poses the robot there and renders the same frames with
the same :class:`Recorder` (same images: ``tests/walking/test_video.py``). The worker writes
``video.mp4`` and ``snapshots.png``; :meth:`ParallelRecorder.finish` waits for it.
"""

from __future__ import annotations

import os
import pickle
import queue
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from ..errors import VoxwalkError
from .plots import CaptureSchedule

WORKER_FINISH_TIMEOUT_S = 600.0  # frames still queued at the end, and the video encoding


def _serve(stdin, result) -> None:
    """The worker: read pickled ``(robot_cfg, scene, cfg, out_dir)``, build the scene and the
    robot in a DIRECT client, render each pickled ``(t_s, q, frame, snap)`` job until ``None``,
    then write the pickled outputs dict."""
    import pybullet as pb

    from ..robot.model import load_model
    from ..sim.humanoid import Humanoid, add_plane
    from .plots import Recorder

    robot_cfg, scene, cfg, out_dir = pickle.load(stdin)
    cid = pb.connect(pb.DIRECT)
    floors = []
    if scene is not None:
        from ..sim.world import build_world

        floors = build_world(scene, cid).floor_ids
    if not floors:
        add_plane(cid, cfg.foot_friction)
    hum = Humanoid(cid, load_model(robot_cfg), cfg.humanoid_params())
    rec = Recorder(cid, hum.body, cfg, Path(out_dir))
    while (job := pickle.load(stdin)) is not None:
        t_s, q, frame, snap = job
        hum.reset(q)
        rec.capture(t_s, q[:3], frame, snap)
    pickle.dump(rec.finish(), result)
    result.flush()
    pb.disconnect(cid)


class ParallelRecorder:
    """The :class:`~voxwalk.walking.plots.Recorder`'s interface (``maybe_capture``, ``finish``)
    with the rendering in a worker process (``python -m voxwalk.walking.video``; not
    multiprocessing, whose ``spawn`` re-runs a user's script without a ``__main__`` guard), fed
    through its stdin by a thread so that the simulation never waits for it."""

    def __init__(self, robot_cfg, scene, cfg, out_dir: Path):
        self.schedule = CaptureSchedule(cfg)
        self._err = tempfile.TemporaryFile()
        # the worker imports this voxwalk, wherever the caller found it (sys.path is not inherited)
        root = str(Path(__file__).resolve().parents[2])
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH")) if p)}
        self.proc = subprocess.Popen([sys.executable, "-m", "voxwalk.walking.video"], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=self._err, env=env)
        self._jobs: queue.Queue = queue.Queue()
        self._jobs.put((robot_cfg, scene, cfg, str(out_dir)))
        self._feeder = threading.Thread(target=self._feed, name="voxwalk-walk-video", daemon=True)
        self._feeder.start()
        self.wait_s = 0.0  # time finish() waited for the worker

    def _feed(self) -> None:
        try:
            while True:
                job = self._jobs.get()
                pickle.dump(job, self.proc.stdin)
                self.proc.stdin.flush()
                if job is None:
                    return
        except (BrokenPipeError, OSError):  # the worker died: finish() reports its error
            return

    def maybe_capture(self, t_s: float, q, force: bool = False) -> None:
        frame, snap = self.schedule.due(t_s, force)
        if frame or snap:
            self._jobs.put((float(t_s), np.array(q, np.float64), frame, snap))

    def _error(self, what: str) -> VoxwalkError:
        self.close()
        self._err.seek(0)
        lines = [ln for ln in self._err.read().decode(errors="replace").splitlines() if ln.strip()]
        return VoxwalkError(f"walk video: the rendering process {what}: {lines[-1] if lines else 'no message'}")

    def finish(self) -> dict:
        """Wait for the remaining frames and the written video; the outputs dict."""
        t0 = time.perf_counter()
        self._jobs.put(None)
        self._feeder.join(timeout=WORKER_FINISH_TIMEOUT_S)
        try:
            out, _ = self.proc.communicate(timeout=WORKER_FINISH_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            raise self._error(f"gave no answer in {WORKER_FINISH_TIMEOUT_S:.0f} s") from None
        self.wait_s = time.perf_counter() - t0
        if self.proc.returncode != 0 or not out:
            raise self._error(f"failed (exit status {self.proc.returncode})")
        return pickle.loads(out)

    def close(self) -> None:
        """Stop the worker (after an error, or when the walk is abandoned)."""
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=10)


def _main() -> None:
    result = os.fdopen(os.dup(1), "wb")  # the result channel; anything printed goes to stderr
    os.dup2(2, 1)
    _serve(sys.stdin.buffer, result)


__all__ = ["ParallelRecorder"]


if __name__ == "__main__":
    _main()
