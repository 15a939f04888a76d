"""KITTI D1 and ETH3D bad-1.0 / bad-2.0 on hand-made arrays, and `voxwalk stereo` on tiny generated
scenes in the KITTI 2015, KITTI 2012 and ETH3D layouts (outputs named after the input frames,
per-scene table, summary.json, resume)."""

import json

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from .synth import warp_pair
from voxwalk.cli import cli
from voxwalk.errors import VoxwalkError
from voxwalk.formats import eth3d, kitti
from voxwalk.formats import middlebury as mb
from voxwalk.formats.pfm import read_pfm, write_pfm
from voxwalk.stereo.config import StereoConfig
from voxwalk.stereo.metrics import eth3d_metrics, interpolate_background, kitti_metrics, pooled_kitti
from voxwalk.stereo.pipeline import run_stereo

INF = np.inf


def test_kitti_d1_thresholds_and_interpolation():
    gt = np.array([[10.0, 10.0, 100.0, 100.0, INF, 10.0]])
    pred = np.array([[12.9, 13.5, 104.0, 106.0, 50.0, INF]])
    # errors 2.9 (good), 3.5 > 3 and > 0.5 (bad), 4 > 3 but 4 % of 100 (good), 6 > 3 and 6 % (bad);
    # the last pixel has no prediction: the devkit fills it from its left neighbour (50 -> bad)
    m = kitti_metrics(pred, gt)
    assert m["kitti_all_px"] == 5 and m["kitti_d1_all_outliers"] == 3
    assert m["kitti_d1_all_pct"] == pytest.approx(60.0)
    assert m["kitti_d1_all_est_pct"] == pytest.approx(50.0)  # 2 of the 4 predicted
    assert m["kitti_density_pct"] == pytest.approx(80.0)
    noc = gt.copy()
    noc[0, 1] = INF
    m = kitti_metrics(pred, gt, noc)
    assert m["kitti_noc_px"] == 4 and m["kitti_d1_noc_pct"] == pytest.approx(50.0)
    pooled = pooled_kitti([m, kitti_metrics(gt, gt, noc)])  # a perfect frame beside it
    assert pooled["kitti_d1_all_pct"] == pytest.approx(30.0) and pooled["kitti_d1_noc_pct"] == pytest.approx(25.0)
    with pytest.raises(VoxwalkError, match="expected the ground truth's size"):
        kitti_metrics(pred[:, :3], gt)


def test_interpolate_background_like_the_devkit():
    d = np.array([[INF, 5, INF, INF, 3, INF], [INF] * 6, [1, INF, 2, INF, INF, INF], [INF] * 6])
    out = interpolate_background(d)
    np.testing.assert_array_equal(out[0], [5, 5, 3, 3, 3, 3])  # gap: the smaller neighbour; ends: extrapolated
    np.testing.assert_array_equal(out[2], [1, 1, 2, 2, 2, 2])
    assert np.all(np.isinf(out[1]))  # between two valid rows: left empty (an outlier)
    np.testing.assert_array_equal(out[3], out[2])  # below the last valid row: copied down


def test_eth3d_bad_and_coverage():
    pad = [INF] * 100  # a 105 px wide image
    gt = np.array([[10.0, 10.0, 10.0, 10.0, 10.0] + pad])
    pred = np.array([[10.5, 11.5, 12.5, INF, 500.0] + pad])
    nocc = np.ones(gt.shape, bool)
    nocc[0, 2] = False
    m = eth3d_metrics(pred, gt, nocc)
    # errors 0.5, 1.5, 2.5 over the predicted ground-truth pixels; 500 px > the image width counts as none
    assert m["eth3d_coverage_all_pct"] == pytest.approx(60.0)  # 3 of 5: inf and |d| > width count as none
    assert m["eth3d_bad_1.0_all_pct"] == pytest.approx(200 / 3)
    assert m["eth3d_bad_2.0_all_pct"] == pytest.approx(100 / 3)
    assert m["eth3d_coverage_noc_pct"] == pytest.approx(50.0)  # 2 of 4
    assert m["eth3d_bad_1.0_noc_pct"] == pytest.approx(50.0) and m["eth3d_bad_2.0_noc_pct"] == 0.0
    assert eth3d_metrics(np.full(gt.shape, INF), gt)["eth3d_bad_2.0_all_pct"] == 100.0  # nothing predicted: worst


H, W = 40, 96
F_PX, B_M = 100.0, 0.5


def _disp(xs, ys):
    return np.where(xs < 60, 8.0, 12.0) + 0 * ys


def _kitti(root, rng, year=2015, frames=("000000_10", "000001_10")):
    t = root / "training"
    ldir, rdir, occ, noc = (("image_2", "image_3", "disp_occ_0", "disp_noc_0") if year == 2015
                            else ("colored_0", "colored_1", "disp_occ", "disp_noc"))
    for d in (ldir, rdir, occ, noc, "calib_cam_to_cam" if year == 2015 else "calib"):
        (t / d).mkdir(parents=True)
    P_l = [F_PX, 0, W / 2, 0, 0, F_PX, H / 2, 0, 0, 0, 1, 0]
    P_r = [F_PX, 0, W / 2, -F_PX * B_M, 0, F_PX, H / 2, 0, 0, 0, 1, 0]
    for n in frames:
        left, right, d = warp_pair(rng, H, W, _disp)
        if year == 2012:
            left, right = (cv2.cvtColor(im, cv2.COLOR_GRAY2BGR) for im in (left, right))
        cv2.imwrite(str(t / ldir / f"{n}.png"), left)
        cv2.imwrite(str(t / rdir / f"{n}.png"), right)
        g = kitti.disparity_png(d)
        g[:, :10] = 0  # no ground truth at the left border
        cv2.imwrite(str(t / occ / f"{n}.png"), g)
        g_noc = g.copy()
        g_noc[:, 55:65] = 0  # "occluded" around the depth step
        cv2.imwrite(str(t / noc / f"{n}.png"), g_noc)
        i = n.split("_")[0]
        if year == 2015:
            (t / "calib_cam_to_cam" / f"{i}.txt").write_text(
                f"P_rect_02: {' '.join(map(str, P_l))}\nP_rect_03: {' '.join(map(str, P_r))}\n")
        else:
            (t / "calib" / f"{i}.txt").write_text(
                "".join(f"P{k}: {' '.join(map(str, P_l if k % 2 == 0 else P_r))}\n" for k in range(4)))
    return root


CFG = StereoConfig(window_half_px=3, min_disparity_px=0, num_disparities=16, spike_area_px=20)


@pytest.mark.parametrize("year", [2015, 2012])
def test_kitti_folder_outputs_metrics_and_resume(tmp_path, rng, year):
    root = _kitti(tmp_path / f"kitti{year}", rng, year)
    out = tmp_path / "out"
    s = run_stereo(root, out, CFG, gt=True, progress=False)
    assert [f["name"] for f in s["frames"]] == ["000000_10", "000001_10"]
    for n in ("000000_10", "000001_10"):
        for f in (f"disparity/{n}.pfm", f"disp_0/{n}.png", f"depth/{n}.pfm", f"mask/{n}.png", f"color/{n}.png"):
            assert (out / f).is_file(), f
    d = read_pfm(out / "disparity" / "000000_10.pfm")
    png = kitti.read_disparity_png(out / "disp_0" / "000000_10.png")  # the benchmark's submission format
    ok = np.isfinite(d)
    np.testing.assert_array_equal(np.isfinite(png), ok)
    np.testing.assert_allclose(png[ok], d[ok], atol=1 / 512 + 1e-6)
    np.testing.assert_allclose(read_pfm(out / "depth" / "000000_10.pfm")[ok], F_PX * B_M / d[ok], rtol=1e-5)
    m = s["frames"][0]["metrics"]
    # the two planes are matched except around the 8 -> 12 px step (window fattening; the devkit's
    # interpolation fills the unmatched strip there with the farther plane): measured 15.7 % D1-all,
    # 9.1 % over the predicted pixels, 11.2 % non-occluded; the Middlebury metrics beside KITTI's
    assert m["kitti_d1_all_pct"] < 20.0 and m["kitti_d1_noc_pct"] < m["kitti_d1_all_pct"]
    assert m["kitti_d1_all_est_pct"] < 12.0 and m["kitti_d1_all_est_pct"] <= m["kitti_d1_all_pct"]
    assert m["kitti_density_pct"] > 80.0 and m["bad_2_pct"] < 12.0 and m["kitti_all_px"] == 40 * 86
    assert s["frames"][0]["focal_px"] == F_PX and s["frames"][0]["baseline_m"] == pytest.approx(B_M)
    agg = s["aggregate"]
    assert set(agg["kitti_pooled"]) == {"kitti_d1_all_pct", "kitti_d1_noc_pct"}
    assert json.loads((out / "summary.json").read_text())["aggregate"]["kitti_pooled"] == agg["kitti_pooled"]
    meta = json.loads((out / "stereo.json").read_text())
    assert meta["left"] == ("image_2" if year == 2015 else "colored_0")
    mtime = (out / "disparity" / "000000_10.pfm").stat().st_mtime_ns
    s2 = run_stereo(root, out, CFG, gt=True, progress=False)  # resume: nothing redone
    assert (out / "disparity" / "000000_10.pfm").stat().st_mtime_ns == mtime
    assert s2["frames"][0]["metrics"] == m


def test_kitti_without_ground_truth_or_calibration(tmp_path, rng):
    root = _kitti(tmp_path / "k", rng, frames=("000000_10",))
    for d in ("disp_occ_0", "calib_cam_to_cam"):
        for f in (root / "training" / d).iterdir():
            f.unlink()
    s = run_stereo(root, tmp_path / "o", CFG, progress=False)
    assert s["frames"][0]["focal_px"] is None and not (tmp_path / "o" / "depth").exists()
    with pytest.raises(VoxwalkError, match="--gt given but there is no disp_occ_0/000000_10.png"):
        run_stereo(root, tmp_path / "o2", CFG, gt=True, progress=False)
    assert not (tmp_path / "o2" / "disparity").exists()
    with pytest.raises(VoxwalkError, match="KITTI has no top camera"):
        run_stereo(root, tmp_path / "o3", StereoConfig(trinocular=True), progress=False)


def _eth3d(root, rng, mask=True):
    left, right, d = warp_pair(rng, H, W, _disp)
    root.mkdir(parents=True)
    cv2.imwrite(str(root / "im0.png"), left)  # single-channel, as ETH3D's
    cv2.imwrite(str(root / "im1.png"), right)
    K = np.array([[F_PX, 0, W / 2], [0, F_PX, H / 2], [0, 0, 1]])
    mb.write_calib(root / "calib.txt", mb.MiddleburyCalib(K, K, 0.0, 500.0, W, H, 16))
    gt = d.copy()
    gt[:, :10] = np.inf
    write_pfm(root / "disp0GT.pfm", gt)
    if mask:
        m = np.full((H, W), 255, np.uint8)
        m[:, 55:65] = 128
        cv2.imwrite(str(root / eth3d.MASK), m)
    return root


def test_eth3d_folder_beside_middlebury(tmp_path, rng):
    _eth3d(tmp_path / "scenes" / "delivery_area_1l", rng)
    mid = _eth3d(tmp_path / "scenes" / "Motorcycle", rng, mask=False)
    for f in ("im0.png", "im1.png"):  # Middlebury's images are colour
        cv2.imwrite(str(mid / f), cv2.cvtColor(cv2.imread(str(mid / f), cv2.IMREAD_GRAYSCALE), cv2.COLOR_GRAY2BGR))
    out = tmp_path / "out"
    s = run_stereo(tmp_path / "scenes", out, StereoConfig(window_half_px=3, spike_area_px=20), gt=True, progress=False)
    rec = {f["name"]: f for f in s["frames"]}
    assert rec["delivery_area_1l"]["benchmark"] == "eth3d" and rec["Motorcycle"]["benchmark"] == "middlebury"
    e = rec["delivery_area_1l"]["metrics"]
    assert e["eth3d_bad_2.0_all_pct"] < 10.0 and e["eth3d_bad_1.0_noc_pct"] <= e["eth3d_bad_1.0_all_pct"] + 5
    assert e["eth3d_coverage_all_pct"] > 60.0
    # ETH3D's bad-2.0 is over predicted GT pixels, as Middlebury's bad_2 here: the same number
    assert e["eth3d_bad_2.0_all_pct"] == pytest.approx(e["bad_2_pct"])
    assert not any(k.startswith("eth3d") for k in rec["Motorcycle"]["metrics"])
    assert "eth3d_bad_2.0_all_pct" in s["aggregate"]["metrics_mean"]  # mean over the ETH3D scene only
    assert s["aggregate"]["metrics_mean"]["eth3d_bad_2.0_all_pct"] == pytest.approx(e["eth3d_bad_2.0_all_pct"])
    np.testing.assert_array_equal(read_pfm(out / "low_res_two_view" / "delivery_area_1l.pfm"),
                                  read_pfm(out / "delivery_area_1l" / "disp0.pfm"))
    assert (out / "low_res_two_view" / "delivery_area_1l.txt").read_text().startswith("runtime ")
    assert not (out / "low_res_two_view" / "Motorcycle.pfm").exists()


def test_cli_prints_the_per_scene_table(tmp_path, rng):
    root = _kitti(tmp_path / "k", rng)
    r = CliRunner().invoke(cli, ["stereo", str(root), "--out", str(tmp_path / "o"), "--window-half", "3",
                                 "--min-disparity", "0", "--num-disparities", "16", "--gt", "--quiet"])
    assert r.exit_code == 0, r.output
    lines = r.output.splitlines()
    assert "KITTI D1-all" in lines[0] and "(pooled)" in lines[0]
    assert "D1-all%" in lines[1] and "D1-noc%" in lines[1] and "bad-2.0%" in lines[1]
    assert lines[2].startswith("000000_10") and lines[3].startswith("000001_10")
    assert lines[4].startswith("mean") and lines[5].startswith("pooled")
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert float(lines[2].split()[4]) == pytest.approx(s["frames"][0]["metrics"]["kitti_d1_all_pct"], abs=0.006)
    sc = _eth3d(tmp_path / "eth" / "playground_1l", rng)
    r = CliRunner().invoke(cli, ["stereo", str(sc), "--out", str(tmp_path / "oe"), "--window-half", "3", "--gt",
                                 "--quiet"])
    assert r.exit_code == 0, r.output
    assert "E bad-1.0%" in r.output and "E bad-2.0%" in r.output and "playground_1l" in r.output


def test_eval_stereo_on_kitti_and_eth3d(tmp_path, rng):
    root = _kitti(tmp_path / "k", rng)
    s = run_stereo(root, tmp_path / "o", CFG, gt=True, progress=False)
    r = CliRunner().invoke(cli, ["eval", "stereo", str(tmp_path / "o"), str(root), "--json"])
    assert r.exit_code == 0, r.output
    res = json.loads(r.output)
    for a, b in zip(res["frames"], s["frames"]):
        assert a["name"] == b["name"] and a["kitti_d1_all_pct"] == pytest.approx(b["metrics"]["kitti_d1_all_pct"])
    r = CliRunner().invoke(cli, ["eval", "stereo", str(tmp_path / "o"), str(root)])
    assert r.exit_code == 0 and "kitti_d1_all_pct" in r.output.splitlines()[0]
    sc = _eth3d(tmp_path / "e" / "terrace_1s", rng)
    s = run_stereo(sc, tmp_path / "oe", StereoConfig(window_half_px=3, spike_area_px=20), gt=True, progress=False)
    r = CliRunner().invoke(cli, ["eval", "stereo", str(tmp_path / "oe"), str(sc), "--json"])
    assert r.exit_code == 0, r.output
    got = json.loads(r.output)["frames"][0]
    assert got["eth3d_bad_1.0_noc_pct"] == pytest.approx(s["frames"][0]["metrics"]["eth3d_bad_1.0_noc_pct"])
