"""voxwalk capture: geometric exactness of the rendered rig, dataset contract, bad input."""

import json

import cv2
import numpy as np
import pytest

from tests.conftest import run_cli
from voxwalk.formats.dataset import Dataset
from voxwalk.geometry import backproject, transform_points

PLANE_X_M = 3.0
SCENE = f"""
name: plane
floor: {{enabled: false}}
texture: {{seed: 5, texel_m: 0.01, blur_texels: 0.8}}
boxes:
  - {{name: wall, center_m: [{PLANE_X_M + 0.05}, 0.0, 1.5], size_m: [0.1, 4.0, 3.0]}}
trajectory: {{kind: straight, start_xy_m: [0.0, 0.0], end_xy_m: [0.5, 0.0], frames: 2, pitch_down_deg: 0.0}}
"""


RENDERERS = ("raycast", "tiny")  # every renderer must pass the exactness tests


@pytest.fixture(scope="module", params=RENDERERS)
def plane_dataset(request, tmp_path_factory):
    root = tmp_path_factory.mktemp(f"cap-{request.param}")
    scene = root / "plane.yaml"
    scene.write_text(SCENE)
    out = root / "ds"
    run_cli("capture", "--scene", str(scene), "--out", str(out), "--quiet", "--renderer", request.param, check=True)
    return Dataset(out)


def _shift(ref: np.ndarray, img: np.ndarray, u: int, v: int, du: float, dv: float, half: int = 20,
           search: int = 6) -> tuple[float, float]:
    """Sub-pixel (du, dv) displacement of the patch at (u, v) of ``ref`` in ``img`` around a guess."""
    tpl = ref[v - half:v + half + 1, u - half:u + half + 1].astype(np.float32)
    u0, v0 = int(round(u + du)), int(round(v + dv))
    win = img[v0 - half - search:v0 + half + search + 1, u0 - half - search:u0 + half + search + 1].astype(np.float32)
    r = cv2.matchTemplate(win, tpl, cv2.TM_SQDIFF)
    y, x = np.unravel_index(np.argmin(r), r.shape)

    def para(a, b, c):
        den = a - 2 * b + c
        return 0.0 if den == 0 else 0.5 * (a - c) / den

    sx = para(r[y, x - 1], r[y, x], r[y, x + 1]) if 0 < x < r.shape[1] - 1 else 0.0
    sy = para(r[y - 1, x], r[y, x], r[y + 1, x]) if 0 < y < r.shape[0] - 1 else 0.0
    return u0 - search + x + sx - u, v0 - search + y + sy - v


def test_disparity_equals_fB_over_Z(plane_dataset):
    ds = plane_dataset
    K = ds.K("left")
    f = K[0, 0]
    B = ds.rig["baseline_m"]
    Bv = ds.rig["top_offset_m"]
    for i in range(len(ds)):
        L, R, T = ds.image(i, "left"), ds.image(i, "right"), ds.image(i, "top")
        Z = ds.depth(i)
        errs_h, errs_v = [], []
        for v in range(120, 360, 60):
            for u in range(150, 470, 80):
                z = float(Z[v, u])
                assert np.isfinite(z)
                d_true = f * B / z
                du, dv = _shift(L, R, u, v, -d_true, 0.0)
                errs_h.append(abs(-du - d_true) + abs(dv))
                dv_true = f * Bv / z  # the top camera sees points lower in its image
                du2, dv2 = _shift(L, T, u, v, 0.0, dv_true)
                errs_v.append(abs(dv2 - dv_true) + abs(du2))
        assert max(errs_h) < 0.5, errs_h
        assert max(errs_v) < 0.5, errs_v


def test_depth_backprojects_onto_plane(plane_dataset):
    ds = plane_dataset
    for i in range(len(ds)):
        z = ds.depth(i)
        pts = backproject(ds.K("left"), z).reshape(-1, 3)
        pts = pts[np.isfinite(pts[:, 2])]
        assert len(pts) > 0.9 * z.size  # the wall fills the view
        world = transform_points(ds.world_from_cam(i, "left"), pts)
        assert np.max(np.abs(world[:, 0] - PLANE_X_M)) < 1e-3


def test_dataset_contract(plane_dataset):
    ds = plane_dataset
    meta = json.loads((ds.root / "dataset.json").read_text())
    assert meta["format"] == "voxwalk-dataset" and meta["num_frames"] == 2
    assert ds.image(0, "left").shape == (472, 616) and ds.image(0, "left").dtype == np.uint8
    assert ds.depth(0).dtype == np.float32
    T0, T1 = ds.world_from_cam(0), ds.world_from_cam(1)
    assert np.isclose(T1[0, 3] - T0[0, 3], 0.5)  # the straight path moved 0.5 m along x
    assert np.allclose(ds.rig_from_cam("right")[:3, 3], [0, -0.144, 0])
    assert ds.scene().boxes[0].name == "wall"
    assert (ds.root / "config.yaml").is_file() and (ds.root / "summary.json").is_file()
    summary = json.loads((ds.root / "summary.json").read_text())
    assert summary["renderer"] in RENDERERS and f"renderer: {summary['renderer']}" in (ds.root / "config.yaml").read_text()


FLOOR_SCENE = """
name: floor_only
floor: {center_m: [4.0, 0.0], size_m: [12.0, 8.0], texel_m: 0.02}
texture: {seed: 3}
"""


@pytest.mark.parametrize("renderer", [
    "raycast",
    pytest.param("tiny", marks=pytest.mark.xfail(strict=True, reason=(
        "TinyRenderer samples each pixel half a pixel off its centre (u - 0.5, v + 0.5 in the "
        "K of the dataset): on this floor its depth is 5 mm off at the median, 3 cm at most"))),
])
def test_depth_is_exact_at_every_pixel_centre(tmp_path, renderer):
    """The z-depth of pixel (u, v) is that of the floor point on the ray through the pixel's centre
    in the dataset's K: a tilted floor makes depth change along every image row and column."""
    from voxwalk.geometry import camera_pose
    from voxwalk.robot.config import load_robot
    from voxwalk.scene import load_scene
    from voxwalk.sim.camera import RenderSettings, render_view
    from voxwalk.sim.world import build_world

    path = tmp_path / "floor.yaml"
    path.write_text(FLOOR_SCENE)
    cam = load_robot("talos").rig.camera
    T = camera_pose(np.array([0.0, 0.0, 1.6]), 0.4, 0.35)  # yawed and pitched down
    w = build_world(load_scene(str(path)))
    try:
        _, z = render_view(w.client_id, cam, T, RenderSettings(renderer=renderer))
    finally:
        w.close()
    K = cam.K
    u, v = np.meshgrid(np.arange(cam.width_px), np.arange(cam.height_px))
    d = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones(u.shape)], -1) @ T[:3, :3].T
    z_true = -T[2, 3] / d[..., 2]  # ray o + z d meets the floor's top z = 0 (d has camera z = 1)
    m = np.isfinite(z) & (d[..., 2] < 0)
    assert m.mean() > 0.8  # the floor fills most of the view
    err = np.abs(z[m] - z_true[m])
    assert np.percentile(err, 99) < 1e-3, np.percentile(err, [50, 99])


def test_refuses_existing_dataset_without_overwrite(plane_dataset):
    proc = run_cli("capture", "--scene", "gates", "--out", str(plane_dataset.root), "--quiet")
    assert proc.returncode == 2
    assert "already holds another dataset; pass --overwrite" in proc.stderr
    assert Dataset(plane_dataset.root).scene().name == "plane"  # untouched


@pytest.mark.parametrize("args, message", [
    (["--scene", "nowhere"], "unknown scene 'nowhere'"),
    (["--scene", "gates", "--robot", "asimo"], "unknown robot 'asimo'"),
    (["--scene", "gates", "--frames", "0"], "frames: expected at least 1 frame"),
])
def test_bad_input_one_line_error(tmp_path, args, message):
    out = tmp_path / "o"
    proc = run_cli("capture", *args, "--out", str(out), "--quiet")
    assert proc.returncode == 2
    err = [l for l in proc.stderr.splitlines() if l.startswith("error:")]
    assert len(err) == 1 and message in err[0], proc.stderr
    assert not out.exists()


def test_malformed_scene_file(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("gates:\n  - {name: g, distance_m: four}\n")
    proc = run_cli("capture", "--scene", str(bad), "--out", str(tmp_path / "o"), "--quiet")
    assert proc.returncode == 2 and "bad.yaml: gates[0].distance_m: expected a number, got 'four'" in proc.stderr
