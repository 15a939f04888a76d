"""run_stereo / CLI end to end on small synthetic inputs: outputs, resume, Middlebury IO, bad input."""

import json

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from .synth import warp_pair, warp_triple
from voxwalk.cli import cli
from voxwalk.errors import VoxwalkError
from voxwalk.formats import middlebury as mb
from voxwalk.formats.dataset import DatasetWriter
from voxwalk.formats.pfm import read_pfm, write_pfm
from voxwalk.stereo.config import StereoConfig
from voxwalk.stereo.pipeline import match, run_stereo

F_PX, B_M = 100.0, 0.144


def _disp(xs, ys):
    return np.where(xs < 60, 8.0, 12.0) + 0 * ys  # two fronto-parallel planes


def make_dataset(root, rng, frames=2, H=48, W=96):
    K = [[F_PX, 0, W / 2], [0, F_PX, H / 2], [0, 0, 1]]

    def cam(x, y):
        T = np.eye(4)
        T[:3, 3] = [x, y, 0]
        return {"K": K, "width_px": W, "height_px": H, "rig_from_cam": T.tolist(), "distortion": [0] * 5}

    rig = {"cameras": {"left": cam(0, 0), "right": cam(B_M, 0), "top": cam(0, -0.07)}}
    with DatasetWriter(root, rig) as wr:
        for _ in range(frames):
            left, right, top, d = warp_triple(rng, H, W, _disp, ratio=0.07 / B_M)
            depth = (F_PX * B_M / d).astype(np.float32)
            wr.add_frame({"left": left, "right": right, "top": top}, depth, np.eye(4),
                         {"left": np.eye(4), "right": np.eye(4), "top": np.eye(4)})
        wr.commit()
    return root


CFG = StereoConfig(window_half_px=3, min_disparity_px=4, num_disparities=14, spike_area_px=20)


def test_dataset_outputs_and_resume(tmp_path, rng):
    ds = make_dataset(tmp_path / "ds", rng)
    out = tmp_path / "out"
    s = run_stereo(ds, out, CFG, gt=True, progress=False)
    meta = json.loads((out / "stereo.json").read_text())
    assert meta["format"] == "voxwalk-stereo" and meta["version"] == 1 and meta["num_frames"] == 2
    for sub, ext in (("disparity", "pfm"), ("depth", "pfm"), ("mask", "png"), ("color", "png")):
        assert (out / sub / f"000001.{ext}").is_file()
    disp = read_pfm(out / "disparity" / "000000.pfm")
    depth = read_pfm(out / "depth" / "000000.pfm")
    ok = np.isfinite(disp)
    assert ok.mean() > 0.5
    np.testing.assert_allclose(depth[ok], F_PX * B_M / disp[ok], rtol=1e-5)
    assert np.all(np.isinf(depth[~ok]))
    mask = cv2.imread(str(out / "mask" / "000000.png"), cv2.IMREAD_GRAYSCALE)
    assert np.array_equal(mask > 0, ok)
    m = s["frames"][0]["metrics"]
    assert m["bad_0.5_pct"] < 12.0  # the errors are at the 8 -> 12 px step (window fattening)
    inner = ok[:, 20:50]
    assert inner.mean() > 0.7
    err = np.abs(disp[:, 20:50][inner] - 8.0)
    assert np.mean(err < 0.3) > 0.98 and err.max() < 1.0
    assert set(s["frames"][0]["removed"]) == {"border", "competitive", "limit", "min_sad", "sharpness", "texture", "spike"}
    assert (out / "config.yaml").is_file()
    # resume: nothing is redone
    mtime = (out / "disparity" / "000000.pfm").stat().st_mtime_ns
    s2 = run_stereo(ds, out, CFG, gt=True, progress=False)
    assert (out / "disparity" / "000000.pfm").stat().st_mtime_ns == mtime
    assert s2["frames"][0]["metrics"] == m
    (out / "disparity" / "000001.pfm").unlink()
    run_stereo(ds, out, CFG, progress=False)
    assert (out / "disparity" / "000001.pfm").is_file()
    run_stereo(ds, out, CFG, overwrite=True, progress=False)
    assert (out / "disparity" / "000000.pfm").stat().st_mtime_ns != mtime
    with pytest.raises(VoxwalkError, match="another stereo config"):
        run_stereo(ds, out, StereoConfig(window_half_px=4, min_disparity_px=4, num_disparities=14), progress=False)


def test_dataset_trinocular(tmp_path, rng):
    ds = make_dataset(tmp_path / "ds", rng, frames=1)
    s = run_stereo(ds, tmp_path / "out", StereoConfig(window_half_px=3, min_disparity_px=4, num_disparities=14,
                                                      spike_area_px=20, trinocular=True), gt=True, progress=False)
    meta = json.loads((tmp_path / "out" / "stereo.json").read_text())
    assert meta["trinocular"] and abs(meta["top_offset_m"] - 0.07) < 1e-9
    disp = read_pfm(tmp_path / "out" / "disparity" / "000000.pfm")
    inner = np.isfinite(disp[:, 20:50])
    assert inner.mean() > 0.7
    err = np.abs(disp[:, 20:50][inner] - 8.0)
    assert np.mean(err < 0.3) > 0.98 and err.max() < 1.0
    assert s["frames"][0]["metrics"]["bad_0.5_pct"] < 15.0


def _scene(root, rng, H=40, W=90):
    left, right, d = warp_pair(rng, H, W, _disp)
    root.mkdir(parents=True)
    cv2.imwrite(str(root / "im0.png"), left)
    cv2.imwrite(str(root / "im1.png"), right)
    K = np.array([[F_PX, 0, W / 2], [0, F_PX, H / 2], [0, 0, 1]])
    mb.write_calib(root / "calib.txt", mb.MiddleburyCalib(K, K, 0.0, 144.0, W, H, 16))
    gt = d.copy()
    gt[:, :20] = np.inf
    write_pfm(root / "disp0GT.pfm", gt)
    return root


def test_middlebury_scene_and_folder(tmp_path, rng):
    _scene(tmp_path / "scenes" / "a", rng)
    _scene(tmp_path / "scenes" / "b", rng)
    out = tmp_path / "out"
    s = run_stereo(tmp_path / "scenes", out, StereoConfig(window_half_px=3, spike_area_px=20), gt=True, progress=False)
    assert [f["name"] for f in s["frames"]] == ["a", "b"]
    assert s["frames"][0]["num_disparities"] == 16 and s["frames"][0]["min_disparity_px"] == 0
    d = read_pfm(out / "a" / "disp0.pfm")
    # OpenCV reads Middlebury PFM (bottom-up rows, inf kept): an independent check of the writer
    d_cv = cv2.imread(str(out / "a" / "disp0.pfm"), cv2.IMREAD_UNCHANGED)
    np.testing.assert_array_equal(np.isinf(d), np.isinf(d_cv))
    np.testing.assert_array_equal(d[np.isfinite(d)], d_cv[np.isfinite(d)])
    assert s["frames"][0]["metrics"]["bad_0.5_pct"] < 15.0
    assert float((out / "a" / "time.txt").read_text()) > 0


def test_bad_inputs(tmp_path, rng):
    sc = _scene(tmp_path / "s", rng)
    (sc / "calib.txt").write_text((sc / "calib.txt").read_text().replace("ndisp=16\n", ""))
    with pytest.raises(VoxwalkError, match="calib.txt: missing field 'ndisp'"):
        run_stereo(sc, tmp_path / "o", progress=False)
    sc2 = _scene(tmp_path / "s2", rng)
    cv2.imwrite(str(sc2 / "im1.png"), np.zeros((10, 10), np.uint8))
    with pytest.raises(VoxwalkError, match="im1.png: expected the size of im0.png"):
        run_stereo(sc2, tmp_path / "o2", progress=False)
    assert not (tmp_path / "o2" / "s2").exists()
    (sc2 / "im1.png").write_bytes(b"not a png")
    with pytest.raises(VoxwalkError, match="im1.png: missing or unreadable"):
        run_stereo(sc2, tmp_path / "o3", progress=False)
    left = np.zeros((30, 40), np.uint8)
    with pytest.raises(VoxwalkError, match="right image: expected the size"):
        match(left, np.zeros((30, 41), np.uint8), CFG)
    with pytest.raises(VoxwalkError, match="does not fit"):
        match(left, left, StereoConfig(window_half_px=3, min_disparity_px=38, num_disparities=8))


def test_cli_stereo_and_eval(tmp_path, rng):
    sc = _scene(tmp_path / "scene", rng)
    runner = CliRunner()
    r = runner.invoke(cli, ["stereo", str(sc), "--out", str(tmp_path / "o"), "--window-half", "3", "--gt", "--quiet"])
    assert r.exit_code == 0, r.output
    assert "bad-2.0" in r.output
    r = runner.invoke(cli, ["eval", "stereo", str(tmp_path / "o"), str(sc), "--json"])
    assert r.exit_code == 0, r.output
    res = json.loads(r.output)
    assert res["frames"][0]["bad_0.5_pct"] < 15.0
    r = runner.invoke(cli, ["stereo", str(tmp_path / "nothing"), "--out", str(tmp_path / "o4")])
    assert r.exit_code == 2 and "error:" in r.output and "nothing" in r.output
    for m in ("opencv-bm", "opencv-sgbm"):
        r = runner.invoke(cli, ["stereo", str(sc), "--out", str(tmp_path / m), "--matcher", m, "--window-half", "3",
                                "--quiet"])
        assert r.exit_code == 0, r.output
        assert (tmp_path / m / "scene" / "disp0.pfm").is_file()


def test_motorcycle_real_pair():
    """Real pair with ground truth: the paper matcher with its filters vs StereoBM at the same window."""
    from skimage import data

    from voxwalk.stereo.metrics import disparity_metrics

    l, r, gt = data.stereo_motorcycle()
    l, r = cv2.cvtColor(l, cv2.COLOR_RGB2GRAY), cv2.cvtColor(r, cv2.COLOR_RGB2GRAY)
    cfg = StereoConfig(window_half_px=7, min_disparity_px=0, num_disparities=80)
    paper = disparity_metrics(match(l, r, cfg).disparity_px, gt)
    bm = disparity_metrics(match(l, r, StereoConfig(matcher="opencv-bm", window_half_px=7, min_disparity_px=0,
                                                    num_disparities=80)).disparity_px, gt)
    assert paper["density_pct"] > 50.0
    assert paper["bad_2_pct"] < 10.0
    assert bm["density_pct"] > 50.0  # the baseline runs through the same interface


def test_config_files_load():
    from pathlib import Path

    from voxwalk.config import resolve

    root = Path(__file__).resolve().parents[2] / "configs" / "stereo"
    assert resolve(StereoConfig, root / "paper.yaml") == StereoConfig()
    assert resolve(StereoConfig, root / "middlebury.yaml").window_half_px == 7


def test_cloud_and_dataset_eval(tmp_path, rng):
    import open3d as o3d

    ds = make_dataset(tmp_path / "ds", rng, frames=1)
    out = tmp_path / "out"
    cfg = StereoConfig(window_half_px=3, min_disparity_px=4, num_disparities=14, spike_area_px=20, write_cloud=True)
    run_stereo(ds, out, cfg, progress=False)
    depth = read_pfm(out / "depth" / "000000.pfm")
    pc = o3d.io.read_point_cloud(str(out / "cloud" / "000000.ply"))
    pts = np.asarray(pc.points)
    assert len(pts) == int(np.isfinite(depth).sum())
    np.testing.assert_allclose(np.sort(pts[:, 2]), np.sort(depth[np.isfinite(depth)]), rtol=1e-5)
    r = CliRunner().invoke(cli, ["eval", "stereo", str(out), str(ds)])
    assert r.exit_code == 0, r.output
    assert "000000" in r.output and "bad_2_pct" in r.output
