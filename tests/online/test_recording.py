"""The online loop's Rerun recording (voxwalk.online.recording) on made-up views: what each view
logs (stereo disparity included), the footsteps' posture labels, and no file after an error.
The recordings of real runs are checked in tests/online/test_navigation.py and test_run.py."""

import numpy as np
import pytest

from tests.conftest import rrd_entities, rrd_values
from voxwalk.formats.plan import Plan, Pose2D, Step
from voxwalk.mapping.grid import GridMap, GridSpec, Label
from voxwalk.online.recording import RunRecording, planned_time_s, view_time_s
from voxwalk.robot.config import load_robot


def _steps(n: int) -> list[Step]:
    return [Step(i, "left" if i % 2 == 0 else "right", Pose2D(0.2 * (i + 1), 0.085 if i % 2 == 0 else -0.085),
                 0.8, 0.2, 0.75 - 0.01 * i, torso_yaw_rad=0.1 * i, arms="folded" if i == 2 else "standard")
            for i in range(n)]


def test_views_steps_and_labels_are_recorded(tmp_path):
    robot = load_robot("talos")
    cam = robot.rig.camera
    rng = np.random.default_rng(0)
    spec = GridSpec((0.0, -1.0, 0.0), 0.05, (40, 40, 20))
    gm = GridMap.empty(spec)
    gm.labels[10:12, 5:8, 0:3] = Label.OCCUPIED  # 18 single-view occupied voxels
    shape = (cam.height_px, cam.width_px)
    images = {c: rng.integers(0, 255, shape, dtype=np.uint8) for c in ("left", "right", "top")}
    poses = {c: np.eye(4) for c in images}
    disp = np.where(rng.random(shape) < 0.5, 12.5, np.inf).astype(np.float32)
    rec = RunRecording(tmp_path / "r.rrd", robot)
    steps = _steps(4)
    for view in range(3):
        rec.view(view, planned_time_s(steps[:view]), images, poses, np.full(shape, 2.0, np.float32), disp, gm,
                 Plan("talos", Pose2D(0, 0), 1.0, tuple(steps[view:])))
    assert not (tmp_path / "r.rrd").exists()  # under a temporary name until closed
    rec.close(steps, None)
    ent = rrd_entities(tmp_path / "r.rrd", timeline="view")
    assert ent["/world/camera/left/disparity"][0] == 3 and "/world/camera/right/disparity" not in ent
    assert ent["/world/camera/top/image"][0] == 3
    assert ent["/world/map/occupied"][1]["Boxes3D:centers"] == [18] * 3
    assert ent["/world/plan/footsteps"][1]["Boxes3D:centers"] == [4, 3, 2]
    assert ent["/world/steps"][1]["Boxes3D:centers"] == [4]
    labels = rrd_values(tmp_path / "r.rrd", "/world/plan/footsteps", "Boxes3D:labels", "view")[0][1]
    assert labels[2] == "#2 left: waist 0.730 m, yaw +0.20 rad, arms folded"
    # without a walk, views are stamped at the planned time of the steps executed before them
    t = [v[0].total_seconds() for v in rrd_values(tmp_path / "r.rrd", "/world/camera/left/image", "Image:buffer",
                                                   "time_s")]
    assert t == pytest.approx([0.0, 1.0, 2.0])
    assert view_time_s(None, steps) == pytest.approx(4.0)


def test_an_aborted_recording_leaves_no_file(tmp_path):
    rec = RunRecording(tmp_path / "r.rrd", load_robot("talos"))
    rec.close([], None, ok=False)
    assert not (tmp_path / "r.rrd").exists() and list(tmp_path.iterdir()) == []
