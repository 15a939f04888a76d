"""``voxwalk stereo ROOT --ray``: the frames and scenes matched on a (local) Ray cluster give the
plain run's files byte for byte, and a re-run keeps and redoes the same frames either way."""

import json

import cv2
import numpy as np
import pytest
import ray
from click.testing import CliRunner

import voxwalk
from .synth import warp_pair
from .test_pipeline import F_PX, _disp, make_dataset
from voxwalk.cli import cli
from voxwalk.formats import middlebury as mb
from voxwalk.formats.pfm import write_pfm
from voxwalk.stereo.matcher import StereoMatcher

OPTS = ["--window-half", "3", "--min-disparity", "4", "--num-disparities", "14", "--quiet"]


@pytest.fixture(scope="module")
def local_ray():
    """One local Ray for the module (its start-up is the slow part)."""
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def _scenes(root, seed=7, H=40, W=90):
    rng = np.random.default_rng(seed)
    for name in ("alpha", "beta"):
        d = root / name
        d.mkdir(parents=True)
        left, right, disp = warp_pair(rng, H, W, _disp)
        cv2.imwrite(str(d / "im0.png"), left)
        cv2.imwrite(str(d / "im1.png"), right)
        K = np.array([[F_PX, 0, W / 2], [0, F_PX, H / 2], [0, 0, 1]])
        mb.write_calib(d / "calib.txt", mb.MiddleburyCalib(K, K, 0.0, 144.0, W, H, 16))
        write_pfm(d / "disp0GT.pfm", disp)
    return root


def _stereo(*args):
    r = CliRunner().invoke(cli, ["stereo", *map(str, args)])
    assert r.exit_code == 0, r.output
    return r


def _tree(out):
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}


def _records(out):
    """summary.json's frames without the wall-clock times (the only thing two runs may differ in)."""
    frames = json.loads((out / "summary.json").read_text())["frames"]
    return [{k: v for k, v in f.items() if k != "time_s"} for f in frames]


def _assert_same(a, b):
    ta, tb = _tree(a), _tree(b)
    assert sorted(ta) == sorted(tb)
    timed = [k for k in ta if k == "summary.json" or k.endswith("time.txt")
             or (k.startswith("low_res_two_view/") and k.endswith(".txt"))]  # wall-clock times
    differ = [k for k in ta if ta[k] != tb[k] and k not in timed]
    assert differ == []
    assert _records(a) == _records(b)


def test_workers_run_this_voxwalk(local_ray):
    @ray.remote
    def where():
        import voxwalk as v

        return v.__file__

    assert ray.get(where.remote()) == voxwalk.__file__


def test_dataset_frames_on_ray_as_plain_and_resume(tmp_path, local_ray, monkeypatch):
    ds = make_dataset(tmp_path / "ds", np.random.default_rng(3), frames=3)
    plain, dist = tmp_path / "plain", tmp_path / "ray"
    _stereo(ds, "--out", plain, "--gt", *OPTS)

    def not_here(*a, **k):
        raise AssertionError("--ray matched a frame in the driver")

    monkeypatch.setattr(StereoMatcher, "match", not_here)  # the workers import their own
    r = _stereo(ds, "--out", dist, "--gt", "--ray", *OPTS)
    _assert_same(plain, dist)
    assert "3 frame(s)" in r.output and "bad-2.0" in r.output
    # resume, the same rules: a complete frame is kept, a missing or truncated one redone
    kept = (dist / "disparity" / "000000.pfm").stat().st_mtime_ns
    (dist / "disparity" / "000001.pfm").unlink()
    p2 = dist / "mask" / "000002.png"
    p2.write_bytes(p2.read_bytes()[:-12])  # no IEND: not complete
    _stereo(ds, "--out", dist, "--gt", "--ray", *OPTS)
    assert (dist / "disparity" / "000000.pfm").stat().st_mtime_ns == kept
    _assert_same(plain, dist)
    # a plain re-run keeps everything the Ray run wrote, and the other way round
    before = {p: p.stat().st_mtime_ns for p in dist.rglob("*.pfm")}
    _stereo(ds, "--out", dist, "--gt", *OPTS)  # nothing to match: the patched match is not called
    _stereo(ds, "--out", plain, "--gt", "--ray", *OPTS)
    assert {p: p.stat().st_mtime_ns for p in dist.rglob("*.pfm")} == before
    _assert_same(plain, dist)


def test_scene_folder_on_ray_as_plain(tmp_path, local_ray):
    root = _scenes(tmp_path / "scenes")
    plain, dist = tmp_path / "plain", tmp_path / "ray"
    _stereo(root, "--out", plain, "--gt", "--quiet")
    r = _stereo(root, "--out", dist, "--gt", "--ray", "--quiet")
    _assert_same(plain, dist)
    assert "alpha" in r.output and "beta" in r.output  # the per-scene table
    (dist / "beta" / "disp0.pfm").unlink()
    _stereo(root, "--out", dist, "--gt", "--ray", "--quiet")
    _assert_same(plain, dist)


def test_kitti_frames_on_ray_as_plain(tmp_path, local_ray):
    from .test_benchmarks import _kitti

    root = _kitti(tmp_path / "kitti", np.random.default_rng(5))
    opts = ["--window-half", "3", "--min-disparity", "0", "--num-disparities", "16", "--gt", "--quiet"]
    plain, dist = tmp_path / "plain", tmp_path / "ray"
    _stereo(root, "--out", plain, *opts)
    _stereo(root, "--out", dist, "--ray", *opts)
    _assert_same(plain, dist)
    assert (dist / "disp_0" / "000001_10.png").is_file()
