"""The walk's video/snapshots rendered in a second process give the same images as on the
simulation's thread, and a failing worker is reported, not hung on."""

import dataclasses

import cv2
import numpy as np
import pytest

from voxwalk.errors import VoxwalkError
from voxwalk.robot.config import load_robot
from voxwalk.robot.model import load_model
from voxwalk.walking.config import load_walk_config
from voxwalk.walking.plots import Recorder
from voxwalk.walking.video import ParallelRecorder


def _poses(model) -> list[np.ndarray]:
    q0 = model.standard_q()
    q1 = q0.copy()
    q1[0] += 0.4
    q1[3:7] = [0, 0, np.sin(0.3), np.cos(0.3)]  # turned 0.6 rad
    q1[model.idx_q("arm_left_4_joint")] = -1.2
    return [q0, q1]


def test_parallel_recorder_renders_the_same_snapshots(tmp_path):
    import pybullet as pb

    from voxwalk.sim.humanoid import Humanoid, add_plane, connect

    robot = load_robot("talos")
    model = load_model(robot)
    cfg = dataclasses.replace(load_walk_config("talos"), video=False, snapshot_every_s=1.0)
    qs = _poses(model)
    par = ParallelRecorder(robot, None, cfg, tmp_path / "par")
    for k, q in enumerate(qs):
        par.maybe_capture(float(k), q)
    out = par.finish()
    assert out["snapshot_times_s"] == [0.0, 1.0] and par.proc.poll() == 0
    cid = connect()
    try:
        add_plane(cid, cfg.foot_friction)
        hum = Humanoid(cid, model)
        rec = Recorder(cid, hum.body, cfg, tmp_path / "own")
        for k, q in enumerate(qs):
            hum.reset(q)
            rec.maybe_capture(float(k), q)
        rec.finish()
    finally:
        pb.disconnect(cid)
    a = cv2.imread(str(tmp_path / "par" / "snapshots.png"))
    b = cv2.imread(str(tmp_path / "own" / "snapshots.png"))
    assert a.shape == b.shape == (320, 480, 3)
    assert np.abs(a.astype(int) - b.astype(int)).max() <= 1  # the same images
    assert a[:, :240].std() > 5 and np.abs(a[:, :240].astype(int) - a[:, 240:].astype(int)).max() > 50  # they differ


def test_a_failing_worker_is_reported(tmp_path):
    robot = dataclasses.replace(load_robot("talos"), urdf="/nonexistent/robot.urdf")
    par = ParallelRecorder(robot, None, load_walk_config("talos"), tmp_path / "v")
    par.maybe_capture(0.0, np.zeros(3))
    with pytest.raises(VoxwalkError, match=r"walk video: the rendering process failed \(exit status 1\): .*no such file /nonexistent/robot.urdf"):
        par.finish()
    assert par.proc.poll() is not None


def test_works_from_a_script_without_a_main_guard(tmp_path):
    """Users' scripts run the walk at top level (no ``if __name__ == "__main__"``): the worker must
    not re-run them (multiprocessing's spawn did: the worker died and the walk waited for it)."""
    import subprocess
    import sys

    script = tmp_path / "user_script.py"
    script.write_text(f"""
import numpy as np
from voxwalk.robot.config import load_robot
from voxwalk.robot.model import load_model
from voxwalk.walking.config import load_walk_config
from voxwalk.walking.video import ParallelRecorder
import dataclasses
robot = load_robot("talos")
cfg = dataclasses.replace(load_walk_config("talos"), video=False, snapshot_every_s=1.0)
par = ParallelRecorder(robot, None, cfg, {str(tmp_path / "out")!r})
par.maybe_capture(0.0, load_model(robot).standard_q())
print("RESULT", par.finish())
""")
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.count("RESULT") == 1 and "snapshots.png" in proc.stdout
    assert (tmp_path / "out" / "snapshots.png").is_file()
