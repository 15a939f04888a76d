"""`voxwalk map` / `voxwalk eval map` end to end on a tiny synthetic dataset (exact depth of boxes)."""

import json
import subprocess
import sys

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from tests.conftest import rrd_entities
from voxwalk.cli import cli
from voxwalk.config import to_dict
from voxwalk.formats.dataset import DatasetWriter
from voxwalk.formats.pfm import write_pfm
from voxwalk.geometry import intrinsics, look_at
from voxwalk.mapping.config import MapConfig
from voxwalk.mapping.export import read_ply
from voxwalk.mapping.grid import GridMap, Label
from voxwalk.mapping.pipeline import build_map
from voxwalk.mapping.synthetic import render_depth
from voxwalk.scene import Box, SceneConfig, scene_boxes

W, H = 96, 72
BOUNDS = ["--bounds-min", "1.0", "-0.8", "-0.1", "--bounds-max", "3.0", "0.8", "1.2", "--resolution", "0.04"]


def _scene():
    return SceneConfig(name="two_boxes", boxes=(Box("a", (2.0, 0.0, 0.3), (0.4, 0.6, 0.6), 0.0),
                                                Box("b", (2.3, 0.5, 0.5), (0.3, 0.3, 1.0), 0.4)))


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("ds") / "tiny"
    scene = _scene()
    K = intrinsics(W, H, np.radians(50.0))
    rig = {"reference": "left", "cameras": {c: {"K": K.tolist(), "width_px": W, "height_px": H,
                                                "distortion": [0] * 5, "rig_from_cam": np.eye(4).tolist()}
                                            for c in ("left", "right", "top")}}
    with DatasetWriter(root, rig, meta={"scene": scene.name}) as w:
        for k, (x, y) in enumerate([(-0.5, 0.0), (-0.3, 0.6), (-0.3, -0.6), (0.0, 0.3)]):
            T = look_at(np.array([x, y, 1.0]), np.array([2.0, 0.0, 0.4]))
            d = render_depth(K, W, H, T, scene_boxes(scene), floor_z_m=0.0)
            img = np.zeros((H, W), np.uint8)
            w.add_frame({"left": img, "right": img, "top": img}, d, np.eye(4), {"left": T, "right": T, "top": T})
        (w.path("scene.yaml")).write_text(yaml.safe_dump(to_dict(scene)))
        w.commit()
    return root


def _cfg(**kw):
    return MapConfig(bounds_min_m=(1.0, -0.8, -0.1), bounds_max_m=(3.0, 0.8, 1.2), resolution_m=0.04,
                     render=False, **kw)


def test_build_map_outputs_roundtrip(dataset, tmp_path):
    out = tmp_path / "map"
    s = build_map(dataset, out, _cfg(), progress=False)
    for f in ("map.npz", "map.ply", "map_points.ply", "map.bt", "summary.json", "config.yaml"):
        assert (out / f).is_file(), f
    gm = GridMap.load(out / "map.npz")
    assert list(gm.spec.shape) == s["grid"]["shape"] and s["timing"]["frames"] == 4
    assert s["classes"]["OCCUPIED"] == int(gm.occupied().sum()) > 0
    assert sum(s["classes"].values()) == gm.spec.num_voxels  # the display classes partition the grid
    assert json.loads((out / "summary.json").read_text())["labels"]["OBSERVED"] == int((gm.labels == Label.OBSERVED).sum())
    with np.load(out / "map.npz") as z:
        for key in ("labels", "cnt_occupied", "cnt_vacant", "origin_m", "resolution_m", "shape", "p_thd", "legend"):
            assert key in z.files
    ply = read_ply(out / "map_points.ply")
    assert len(ply) == s["classes"]["OCCUPIED"] == s["ply_points"] == s["ply_voxels"] == len(read_ply(out / "map.ply"))
    assert s["octomap"]["occupied"] == s["classes"]["OCCUPIED"] and s["octomap"]["free"] == s["classes"]["VACANT"]
    idx = gm.spec.index_of(np.stack([ply["x"], ply["y"], ply["z"]], 1))
    centres = np.asarray(gm.spec.origin_m) + gm.spec.resolution_m * idx
    np.testing.assert_allclose(np.stack([ply["x"], ply["y"], ply["z"]], 1), centres, atol=1e-5)  # metric centres
    assert np.all(gm.occupied()[tuple(idx.T)])
    assert np.all(ply["red"] > ply["green"])
    # re-loaded config reproduces the map
    s2 = build_map(dataset, tmp_path / "again", MapConfig(**{**yaml.safe_load((out / "config.yaml").read_text()),
                                                            "bounds_min_m": (1.0, -0.8, -0.1),
                                                            "bounds_max_m": (3.0, 0.8, 1.2), "ply_labels": ("OCCUPIED",)}),
                   progress=False)
    np.testing.assert_array_equal(GridMap.load(tmp_path / "again" / "map.npz").labels, gm.labels)
    assert s2["classes"] == s["classes"]


def test_eval_against_ground_truth(dataset, tmp_path):
    from voxwalk.evaluation.map_eval import evaluate_map

    build_map(dataset, tmp_path / "m", _cfg(), progress=False)
    gm = GridMap.load(tmp_path / "m" / "map.npz")
    res = evaluate_map(gm, _scene())
    assert res["precision_tol"] > 0.97  # exact depth: occupied voxels sit on the boxes
    assert res["recall_tol"] > 0.4       # the seen faces of the boxes (back faces are never seen)
    assert res["free_share"]["OCCUPIED"] < 0.01
    assert abs(sum(res["free_share"].values()) - 1.0) < 1e-9
    # a map shifted 5 voxels up scores much worse
    bad = GridMap(gm.spec, np.roll(gm.labels, 5, 2), np.roll(gm.cnt_occupied, 5, 2), np.roll(gm.cnt_vacant, 5, 2))
    assert evaluate_map(bad, _scene())["precision_tol"] < 0.6


def test_cli_map_and_eval(dataset, tmp_path):
    r = CliRunner().invoke(cli, ["map", str(dataset), "--out", str(tmp_path / "o"), "--no-render", "--quiet", *BOUNDS])
    assert r.exit_code == 0, r.output
    assert "voxels" in r.output and (tmp_path / "o" / "map.npz").is_file()
    assert "map.bt (OctoMap)" in r.output and "shifted by (+0.020, +0.020, +0.000) m" in r.output
    r = CliRunner().invoke(cli, ["eval", "map", str(tmp_path / "o" / "map.npz"), "--scene",
                                 str(dataset / "scene.yaml"), "--out", str(tmp_path / "e.json")])
    assert r.exit_code == 0, r.output
    assert json.loads((tmp_path / "e.json").read_text())["precision_tol"] > 0.97


def _run_bad(args, out):
    r = CliRunner().invoke(cli, ["map", *args, "--out", str(out), "--no-render", "--quiet"])
    assert r.exit_code == 2, r.output
    assert not (out / "map.npz").exists()
    return r.output


def test_cli_bad_inputs(dataset, tmp_path):
    import shutil

    # a frame without a pose
    ds2 = tmp_path / "nopose"
    shutil.copytree(dataset, ds2)
    frames = json.loads((ds2 / "frames.json").read_text())
    del frames[2]["world_from_cam"]["left"]
    (ds2 / "frames.json").write_text(json.dumps(frames))
    assert "frame 2 has no world_from_cam.left" in _run_bad([str(ds2), *BOUNDS], tmp_path / "o1")
    # stereo depth of the wrong size, and with NaNs
    st = tmp_path / "stereo"
    (st / "depth").mkdir(parents=True)
    for i in range(4):
        write_pfm(st / "depth" / f"{i:06d}.pfm", np.full((H, W), 2.0, np.float32))
    write_pfm(st / "depth" / "000001.pfm", np.full((H, W + 2), 2.0, np.float32))
    assert "expected a 96x72 depth image" in _run_bad([str(dataset), "--stereo", str(st), *BOUNDS], tmp_path / "o2")
    nan = np.full((H, W), 2.0, np.float32)
    nan[5, 5] = np.nan
    write_pfm(st / "depth" / "000001.pfm", nan)
    assert "NaN" in _run_bad([str(dataset), "--stereo", str(st), *BOUNDS], tmp_path / "o3")
    # bounds with min >= max, a grid over the memory cap, a missing stereo folder
    out = _run_bad([str(dataset), "--bounds-min", "3", "0", "0", "--bounds-max", "1", "1", "1"], tmp_path / "o4")
    assert "bounds_min_m < bounds_max_m" in out
    out = _run_bad([str(dataset), "--bounds-min", "0", "0", "0", "--bounds-max", "50", "50", "5",
                    "--resolution", "0.01"], tmp_path / "o5")
    assert "over max_memory_mb" in out
    assert "no depth/ folder" in _run_bad([str(dataset), "--stereo", str(tmp_path / "nothing"), *BOUNDS], tmp_path / "o6")


def test_render_and_open3d_reads_ply_in_metres(dataset, tmp_path):
    """Open3D in a child process with a timeout (its renderer may hang on some machines)."""
    from voxwalk.mapping.render import render_map_subprocess

    build_map(dataset, tmp_path / "m", _cfg(), progress=False)
    code = ("import json, sys, numpy as np, open3d as o3d; pc = o3d.io.read_point_cloud(sys.argv[1]); "
            "print(json.dumps({'n': len(pc.points), 'min': np.asarray(pc.points).min(0).tolist(), "
            "'max': np.asarray(pc.points).max(0).tolist()}))")
    p = subprocess.run([sys.executable, "-c", code, str(tmp_path / "m" / "map_points.ply")], capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    info = json.loads(p.stdout.strip().splitlines()[-1])
    ply = read_ply(tmp_path / "m" / "map_points.ply")
    assert info["n"] == len(ply) > 0
    np.testing.assert_allclose(info["min"], [ply["x"].min(), ply["y"].min(), ply["z"].min()], atol=1e-5)
    assert 1.0 <= info["min"][0] and info["max"][0] <= 3.0  # metres, not grid indices
    res = render_map_subprocess(tmp_path / "m" / "map.npz", tmp_path / "r", timeout_s=240)
    if not res["ok"] and "vulkan" in res["error"].lower():
        pytest.skip(f"no offscreen renderer here: {res['error']}")
    assert res["ok"], res
    import cv2

    for f in res["files"]:
        img = cv2.imread(f)
        assert img is not None and img.shape == (720, 960, 3)
        assert img.std() > 5  # not a blank image
    r = CliRunner().invoke(cli, ["map", "--render", str(tmp_path / "m" / "map.npz"), "--out", str(tmp_path / "r2")])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "r2" / "render_occupied_iso.png").is_file()


def test_frame_selection_and_accumulator_reuse(dataset):
    from voxwalk.mapping.pipeline import accumulate_dataset

    gm2, t2 = accumulate_dataset(dataset, _cfg(frame_step=2), progress=False)
    gm1, t1 = accumulate_dataset(dataset, _cfg(max_frames=1), progress=False)
    assert t2["frames"] == 2 and t1["frames"] == 1
    # two frames observe at least what the first alone does, and count it at least as often
    assert np.all(gm2.cnt_occupied + gm2.cnt_vacant >= gm1.cnt_occupied + gm1.cnt_vacant)
    assert np.count_nonzero(gm2.labels == Label.OBSERVED) > np.count_nonzero(gm1.labels == Label.OBSERVED)


def test_bounds_derived_from_the_camera_poses(dataset, tmp_path):
    """No bounds in the config: the grid spans the cameras (x -0.5..0, y -0.6..0.6, z 1.0 m) from 0.5 m
    behind to 10 m ahead (band_max_m when set), +-1 m aside, from the second cell above the floor
    to 0.4 m above the cameras, on OctoMap's cell centres."""
    from voxwalk.config import FieldError
    from voxwalk.errors import VoxwalkError
    from voxwalk.mapping.octomap_io import bt_offset_m

    s = build_map(dataset, tmp_path / "m", MapConfig(resolution_m=0.1, render=False), progress=False)
    g = s["grid"]
    assert g["bounds_from"] == "camera poses" and s["octomap"]["offset_m"] == [0.0, 0.0, 0.0]
    np.testing.assert_allclose(g["origin_m"], [-1.05, -1.65, 0.15], atol=1e-9)
    np.testing.assert_allclose(g["bounds_max_m"], [10.05, 1.65, 1.45], atol=1e-9)
    gm = GridMap.load(tmp_path / "m" / "map.npz")
    assert np.allclose(bt_offset_m(gm.spec), 0.0) and gm.occupied().sum() > 0
    # config.yaml holds the derived grid: re-running from it reproduces the map
    cfg2 = MapConfig(**{k: tuple(v) if isinstance(v, list) else v
                        for k, v in yaml.safe_load((tmp_path / "m" / "config.yaml").read_text()).items()})
    s2 = build_map(dataset, tmp_path / "again", cfg2, progress=False)
    assert s2["grid"]["bounds_from"] == "config" and s2["grid"]["shape"] == g["shape"]
    np.testing.assert_array_equal(GridMap.load(tmp_path / "again" / "map.npz").labels, gm.labels)
    s3 = build_map(dataset, tmp_path / "band", MapConfig(resolution_m=0.1, band_max_m=3.0, render=False),
                   progress=False)
    assert s3["grid"]["bounds_max_m"][0] == pytest.approx(3.05)
    with pytest.raises(FieldError, match="bounds_max_m: expected given together with bounds_min_m"):
        MapConfig(bounds_min_m=(0.0, 0.0, 0.0))
    with pytest.raises(VoxwalkError, match="null derives the grid from a dataset's camera poses"):
        MapConfig().grid_spec()
    with pytest.raises(VoxwalkError, match="the grid derived from the camera poses .* over max_memory_mb"):
        build_map(dataset, tmp_path / "big", MapConfig(resolution_m=0.01, max_memory_mb=1.0, render=False),
                  progress=False)


def test_rerun_recording_of_the_views_and_the_map(dataset, tmp_path):
    s = build_map(dataset, tmp_path / "m", _cfg(), progress=False, rerun_path=tmp_path / "m.rrd")
    assert s["rerun"] == str(tmp_path / "m.rrd")
    ent = rrd_entities(tmp_path / "m.rrd")
    for e in ("/world/camera/left/image", "/world/camera/left/depth", "/world/map/occupied"):
        assert ent[e][0] == 4, (e, ent[e])  # one row per view (4 frames) on the frame timeline
    assert ent["/world/camera/left"][1]["Transform3D:translation"] == [1] * 4
    assert ent["/world/camera/left"][1]["Pinhole:image_from_camera"] == [1] * 4
    boxes = ent["/world/map/occupied"][1]["Boxes3D:centers"]
    assert len(boxes) == 4 and boxes[-1] == s["classes"]["OCCUPIED"] > 0  # the last view's map is the final one
    assert ent["/world/map/bounds"][1]["Boxes3D:centers"] == [1]
    assert "/world/camera/left/disparity" not in ent  # exact depth: no disparity
    st = tmp_path / "stereo"  # a `voxwalk stereo` output: its disparity is recorded beside the depth
    for sub in ("depth", "disparity"):
        (st / sub).mkdir(parents=True)
        for i in range(4):
            write_pfm(st / sub / f"{i:06d}.pfm", np.full((H, W), 2.0, np.float32))
    build_map(dataset, tmp_path / "ms", _cfg(), depth="stereo", stereo_dir=st, progress=False,
              rerun_path=tmp_path / "ms.rrd")
    ent = rrd_entities(tmp_path / "ms.rrd")
    assert ent["/world/camera/left/disparity"][0] == 4 and ent["/world/camera/left/depth"][0] == 4
    # a failed map leaves no recording behind
    from voxwalk.errors import VoxwalkError

    with pytest.raises(VoxwalkError, match="over max_memory_mb"):
        build_map(dataset, tmp_path / "bad", _cfg(max_memory_mb=1e-6), progress=False, rerun_path=tmp_path / "b.rrd")
    assert not (tmp_path / "b.rrd").exists()
    r = CliRunner().invoke(cli, ["map", str(dataset), "--out", str(tmp_path / "o"), "--no-render", "--quiet",
                                 "--rerun", str(tmp_path / "x.txt"), *BOUNDS])
    assert r.exit_code == 2 and "expected a file name ending in .rrd" in r.output
