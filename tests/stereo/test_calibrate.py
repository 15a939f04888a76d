"""Calibration on chessboards rendered by `voxwalk capture` with a known rig, and LUT rectification."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from voxwalk.cli import cli
from voxwalk.errors import VoxwalkError
from voxwalk.formats.dataset import Dataset
from voxwalk.stereo.calibrate import Rectifier, calibrate_pairs, find_corners, read_calibration


@pytest.fixture(scope="module")
def boards(tmp_path_factory):
    out = tmp_path_factory.mktemp("cal") / "chessboard"
    r = CliRunner().invoke(cli, ["capture", "--scene", "chessboard", "--trajectory", "random", "--frames", "12",
                                 "--out", str(out), "--quiet"])
    assert r.exit_code == 0, r.output
    return out


def test_baseline_within_one_percent(boards, tmp_path):
    ds = Dataset(boards)
    true_b = float(np.linalg.norm((np.linalg.inv(ds.rig_from_cam("left")) @ ds.rig_from_cam("right"))[:3, 3]))
    r = CliRunner().invoke(cli, ["calibrate", str(boards), "--out", str(tmp_path / "cal.json"), "--pattern", "9", "6",
                                 "--square", "0.06", "--quiet"])
    assert r.exit_code == 0, r.output
    assert "RMS" in r.output and "baseline" in r.output
    cal = read_calibration(tmp_path / "cal.json")
    assert abs(cal["baseline_m"] - true_b) / true_b < 0.01
    assert cal["rms_px"] < 1.0 and cal["views_found"] >= 5
    K_true = ds.K("left")
    assert abs(cal["left"]["K"][0][0] - K_true[0, 0]) / K_true[0, 0] < 0.02
    # rectified through the lookup tables, the corners of a pair lie on the same rows
    rect = Rectifier(cal)
    dys = []
    for i in range(len(ds)):
        left, right = rect.rectify(ds.image(i, "left"), ds.image(i, "right"))
        cl, cr = find_corners(left, (9, 6)), find_corners(right, (9, 6))
        if cl is not None and cr is not None:
            dys.append(np.abs(cl.reshape(-1, 2)[:, 1] - cr.reshape(-1, 2)[:, 1]).max())
    assert len(dys) >= 5 and max(dys) < 1.0
    # `voxwalk stereo --calibration` rectifies then matches, and says so in stereo.json
    r = CliRunner().invoke(cli, ["stereo", str(boards), "--out", str(tmp_path / "st"), "--calibration",
                                 str(tmp_path / "cal.json"), "--quiet"])
    assert r.exit_code == 0, r.output
    meta = json.loads((tmp_path / "st" / "stereo.json").read_text())
    assert meta["rectified_with"].endswith("cal.json") and abs(meta["baseline_m"] - cal["baseline_m"]) < 1e-9


def test_too_few_detections(boards, tmp_path):
    with pytest.raises(VoxwalkError, match=r"found in both images of only \d+ of 12 pairs; at least 40"):
        calibrate_pairs(boards, (9, 6), 0.06, tmp_path / "c.json", min_views=40)
    assert not (tmp_path / "c.json").exists()
    with pytest.raises(VoxwalkError, match="found in both images of only 0 of 12"):
        calibrate_pairs(boards, (7, 4), 0.06)  # wrong pattern: never found
    with pytest.raises(VoxwalkError, match="expected left/ and right/"):
        calibrate_pairs(tmp_path, (9, 6), 0.06)
