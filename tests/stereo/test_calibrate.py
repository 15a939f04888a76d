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


def _touch(*paths):
    import cv2

    for p in paths:
        p.parent.mkdir(parents=True, exist_ok=True)
        cv2.imwrite(str(p), np.zeros((4, 4), np.uint8))


def test_find_pairs_by_name_and_by_frame_number(tmp_path):
    from voxwalk.stereo.calibrate import find_pairs, frame_number

    assert frame_number("left01.jpg") == 1 and frame_number("cam_2_frame0013.png") == 13 and frame_number("a.png") is None
    a = tmp_path / "a"  # left/ + right/ with identical names
    _touch(a / "left" / "000000.png", a / "left" / "000001.png", a / "right" / "000000.png", a / "right" / "000001.png",
           a / "right" / "000007.png")
    f = find_pairs(a)
    assert f["pairing"] == "identical names" and [(l.name, r.name) for l, r in f["pairs"]] == [
        ("000000.png", "000000.png"), ("000001.png", "000001.png")]
    assert f["unpaired"] == ["000007.png"]
    b = tmp_path / "b"  # left/ + right/ named after their side
    _touch(b / "left" / "left1.png", b / "left" / "left2.png", b / "right" / "right01.png", b / "right" / "right02.png")
    f = find_pairs(b)
    assert f["pairing"] == "frame number"
    assert [(l.name, r.name) for l, r in f["pairs"]] == [("left1.png", "right01.png"), ("left2.png", "right02.png")]
    c = tmp_path / "c"  # OpenCV's samples: one folder, left01.jpg ... right14.jpg
    _touch(*(c / f"{side}{i:02d}.jpg" for side in ("left", "right") for i in (1, 2, 3, 12)), c / "left05.jpg",
           c / "stereo_calib.png")
    f = find_pairs(c)
    assert f["pairing"] == "frame number" and f["unpaired"] == ["left05.jpg"]
    assert [(l.name, r.name) for l, r in f["pairs"]] == [(f"left{i:02d}.jpg", f"right{i:02d}.jpg") for i in (1, 2, 3, 12)]
    d = tmp_path / "d"
    _touch(d / "left01.png", d / "left1.png", d / "right01.png")
    with pytest.raises(VoxwalkError, match="two left images with frame number 1"):
        find_pairs(d)
    e = tmp_path / "e"
    _touch(e / "left01.png", e / "right02.png")
    with pytest.raises(VoxwalkError, match="no left/right image pairs with the same file names or the same frame number"):
        find_pairs(e)
    _touch(tmp_path / "f" / "board.png")
    with pytest.raises(VoxwalkError, match="left01.jpg, right01.jpg"):
        find_pairs(tmp_path / "f")


def test_cli_calibrates_opencv_sample_layout_and_prints_pairs(boards, tmp_path):
    """The rendered boards renamed as OpenCV's samples (left01.png ... right12.png in one folder)."""
    import shutil

    flat = tmp_path / "opencv"
    flat.mkdir()
    for i, p in enumerate(sorted((boards / "left").glob("*.png"))):
        shutil.copy(p, flat / f"left{i + 1:02d}.png")
        shutil.copy(boards / "right" / p.name, flat / f"right{i + 1:02d}.png")
    r = CliRunner().invoke(cli, ["calibrate", str(flat), "--out", str(tmp_path / "cal.json"), "--quiet"])
    assert r.exit_code == 0, r.output
    assert "pairs by frame number:" in r.output
    assert "left01.png + right01.png: " in r.output and "left12.png + right12.png: " in r.output
    cal = read_calibration(tmp_path / "cal.json")
    assert cal["pairing"] == "frame number" and len(cal["pairs"]) == 12
    used = [p for p in cal["pairs"] if p["status"] == "used"]
    assert len(used) == cal["views_found"] >= 5 and r.output.count(": used") == len(used)
    ref = calibrate_pairs(boards, (9, 6), 0.06)  # the same views in the dataset layout give the same result
    assert cal["baseline_m"] == pytest.approx(ref["baseline_m"], rel=1e-9) and ref["pairing"] == "identical names"
