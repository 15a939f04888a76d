"""voxwalk run --goal: the navigation loop on small worlds made here (exact depth), its outputs,
its typed stops and its bad input."""

import json
import math

import pytest

import numpy as np

from tests.conftest import rrd_entities, rrd_values, run_cli
from voxwalk.formats.plan import StopKind, load_plan
from voxwalk.online.navigation import NavRunConfig, nav_map_config
from voxwalk.online.pipeline import RunConfig
from voxwalk.rerun_log import ROBOT_LOG_HZ

# A box on the straight line to the goal: the robot must walk around it (turns, and no box along x).
SCENE = """
name: box_on_the_line
floor: {center_m: [2.0, 0.0], size_m: [8.0, 6.0], texel_m: 0.02}
boxes:
  - {name: box, center_m: [1.9, 0.1, 0.4], size_m: [0.5, 0.6, 0.8]}
  - {name: end_wall, center_m: [5.2, 0.0, 1.0], size_m: [0.1, 5.0, 2.0]}
"""


@pytest.fixture(scope="module")
def nav_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("nav")
    (root / "scene.yaml").write_text(SCENE)
    out = root / "out"
    proc = run_cli("run", "--scene", str(root / "scene.yaml"), "--goal", "3.6", "0.0", "--depth", "gt",
                   "--out", str(out), "--quiet", check=True)
    return out, proc


def test_goal_reached_around_an_obstacle(nav_run):
    out, proc = nav_run
    s = json.loads((out / "summary.json").read_text())
    assert s["mode"] == "navigate" and s["stop"]["kind"] == "goal_reached" and s["reached"]
    assert s["goal_distance_m"] <= 0.10 + 1e-6
    plan = load_plan(out / "plan.json")
    assert plan.stop.kind == StopKind.GOAL_REACHED
    # the feet centre never passed through the box (x 1.65..2.15, y -0.2..0.4) grown by half a body
    path = plan.extra["path"]
    for x, y, _ in path:
        assert not (1.65 - 0.25 < x < 2.15 + 0.25 and -0.2 - 0.3 < y < 0.4 + 0.3), (x, y)
    assert max(abs(p[1]) for p in path) > 0.4  # it went around
    assert all(st.body_clearance_m is None or st.body_clearance_m >= -1e-6 for st in plan.steps)
    for name in ("topview.png", "plan.png", "map.npz", "config.yaml", "capture/dataset.json"):
        assert (out / name).is_file(), name
    assert any(c["gaze"].startswith("unobserved space") for c in s["cycles"]), "the head looked where it had to"
    assert "goal_reached" in proc.stdout


def test_goal_options_refused_cleanly(tmp_path):
    for args, word in ((["--goal", "nan", "0"], "--goal"), (["--goal-yaw", "0.5"], "--goal-yaw"),
                       (["--goal-from-scene"], "navigation"),
                       # far goals size a map over the memory cap: refused naming the goal, also
                       # where the extent in voxels overflows a float
                       (["--goal", "1e9", "0"], "goal (1e+09, 0) m"), (["--goal", "1e308", "-1e308"], "nearer goal")):
        proc = run_cli("run", "--scene", "gates", "--out", str(tmp_path / "x"), *args)
        assert proc.returncode == 2, proc.stderr
        lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("error:") and word in lines[0], proc.stderr
        assert "Traceback" not in proc.stderr
        assert not (tmp_path / "x").exists()


def test_map_follows_start_and_goal():
    cfg = RunConfig(goal_xy_m=(-3.0, 6.0))
    mc = nav_map_config(cfg.map, NavRunConfig(map_margin_m=1.5), (1.0, 0.0), (-3.0, 6.0))
    assert mc.bounds_min_m[0] == pytest.approx(-4.5) and mc.bounds_max_m[0] == pytest.approx(2.5)
    assert mc.bounds_min_m[1] == pytest.approx(-1.5) and mc.bounds_max_m[1] == pytest.approx(7.5)
    assert math.isclose(mc.resolution_m, cfg.map.resolution_m)


def test_odometry_drift_is_applied_and_reported(tmp_path):
    (tmp_path / "scene.yaml").write_text(SCENE)
    (tmp_path / "drift.yaml").write_text("nav: {drift_xy_per_m: 0.05, drift_yaw_per_m: 0.02, drift_seed: 3}\n")
    out = tmp_path / "out"
    run_cli("run", "--scene", str(tmp_path / "scene.yaml"), "--goal", "1.2", "-0.6", "--depth", "gt",
            "--config", str(tmp_path / "drift.yaml"), "--out", str(out), "--quiet", check=True)
    s = json.loads((out / "summary.json").read_text())
    d = s["odometry_drift"]
    assert d is not None and d["final_error_m"] > 0 and d["seed"] == 3
    assert set(d["map_vs_scene"]) >= {"precision", "recall"}
    # the believed end (summary) and the walked steps (plan.json, world frame) differ by the drift
    plan = load_plan(out / "plan.json")
    last = plan.steps[-1].foot
    believed = s["goal_distance_m"]
    assert abs(math.hypot(last.x_m - 1.2, last.y_m + 0.6) - believed) < 0.5
    assert d["true_goal_distance_m"] != pytest.approx(believed, abs=1e-4)


def test_example_script_builds_a_scene_in_code_and_navigates(tmp_path, repo_root):
    import importlib.util

    spec = importlib.util.spec_from_file_location("navigate_in_code", repo_root / "examples" / "navigate_in_code.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    s = mod.main(["--out", str(tmp_path / "ex"), "--quick", "--goal", "2.0", "-1.0"])
    assert s["stop"]["kind"] == "goal_reached" and s["reached"]
    assert (tmp_path / "ex" / "topview.png").is_file()


def test_closed_loop_goal_run_replans_from_the_measured_feet(tmp_path):
    """A short closed-loop goal run (Talos walking in PyBullet, exact depth): the goal is reached
    without a fall or a contact, and the planner's state was corrected from the simulated feet
    at every view after the walk began (small corrections: the feet drift by millimetres)."""
    scene = tmp_path / "scene.yaml"
    scene.write_text("""
name: short_walk
floor: {center_m: [1.0, 0.0], size_m: [6.0, 4.0], texel_m: 0.02}
boxes:
  - {name: end_wall, center_m: [3.0, 0.0, 1.0], size_m: [0.1, 3.0, 2.0]}
""")
    (tmp_path / "measured.yaml").write_text("nav: {measured_state: true}\n")
    out = tmp_path / "out"
    run_cli("run", "--scene", str(scene), "--goal", "1.0", "0.0", "--depth", "gt", "--closed-loop",
            "--config", str(tmp_path / "measured.yaml"), "--out", str(out), "--quiet",
            "--rerun", str(tmp_path / "run.rrd"), check=True)
    s = json.loads((out / "summary.json").read_text())
    assert s["stop"]["kind"] == "goal_reached" and s["reached"], s["stop"]
    assert s["walk"]["fell"] is False and not s["walk"]["collisions"]
    ms = s["measured_state"]
    assert ms["corrections"] >= 1
    assert 0.0 <= ms["largest_m"] < 0.03 and math.hypot(*ms["total_m"]) < 0.05
    _check_run_recording(tmp_path / "run.rrd", out, s)


def _check_run_recording(rrd, out, s):
    """``voxwalk run --rerun``: read back with rerun's reader, one row per view of each camera's
    image, the map and the plan on the ``view`` timeline, the executed steps, the walked robot."""
    views = s["views"]
    ent = rrd_entities(rrd, timeline="view")
    for cam in ("left", "right", "top"):
        assert ent[f"/world/camera/{cam}/image"][0] == views
        assert ent[f"/world/camera/{cam}"][1]["Pinhole:image_from_camera"] == [1] * views
    assert ent["/world/camera/left/depth"][0] == views and "/world/camera/left/disparity" not in ent  # exact depth
    boxes = ent["/world/map/occupied"][1]["Boxes3D:centers"]
    assert len(boxes) == views and boxes[-1] == s["map"]["counts"]["OCCUPIED_P_THD"] > 0  # the last view's map is the final one
    assert ent["/world/plan/footsteps"][0] == views
    assert ent["/world/steps"][1]["Boxes3D:centers"] == [len(load_plan(out / "plan.json").steps)]
    walk = np.load(out / "walk" / "log.npz")
    assert ent["/world/robot/base_link_0"][0] == 0  # the walk is on time_s, not on view
    t = rrd_entities(rrd, timeline="time_s")
    assert t["/world/robot/base_link_0"][0] == t["/walk/zmp_m/meas/y"][0] > 0.9 * float(walk["t_s"][-1]) * ROBOT_LOG_HZ
    # a view is stamped at the walk's simulated time when it was taken: in time order, inside the walk
    stamps = [v[0].total_seconds() for v in rrd_values(rrd, "/world/camera/left/image", "Image:buffer", "time_s")]
    assert len(stamps) == views and stamps == sorted(stamps) and stamps[-1] <= float(walk["t_s"][-1])


def test_gaze_leaves_out_targets_whose_surface_is_nearer_than_stereo_measures():
    """A voxel nearer than the sensor's nearest depth is still observed through rays to farther
    surfaces: a target 0.6 m in front of the camera is seeable with stereo's 1 m nearest depth on
    open ground, but not with a wall 0.8 m away behind it (the ray's surface is not measured: the
    loop used to walk up to `nav/dead_end`'s wall to look at the space beside it)."""
    from voxwalk.mapping.grid import GridMap, GridSpec, Label
    from voxwalk.online.gaze import GAZE_BAND_FACTOR, Gaze
    from voxwalk.robot.config import load_robot
    from voxwalk.robot.envelope import PostureModel, robot_envelope
    from voxwalk.stereo.config import StereoConfig
    from voxwalk.stereo.matcher import StereoMatcher

    robot = load_robot("talos")
    cfg = NavRunConfig()
    env, pm = robot_envelope(robot), PostureModel(robot)
    # a camera at (0, 0, 1) looking along +x (optical z = world x, image y = world -z)
    T = np.eye(4)
    T[:3, :3] = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    T[2, 3] = 1.0
    pts = np.array([[0.6, 0.0, 1.0, 1.0]])
    near = StereoMatcher(StereoConfig(min_depth_m=1.0), 1047.4, 0.144).nearest_depth_m
    assert 0.99 < near <= 1.0, "f B over the largest disparity searched for a 1 m nearest depth"
    gm = GridMap.empty(GridSpec.from_bounds((-0.5, -1.0, 0.0), (3.0, 1.0, 2.0), 0.02), p_thd=0.8)
    exact, stereo = Gaze(cfg, env, pm, robot), Gaze(cfg, env, pm, robot, min_range_m=near)
    assert exact.min_range_m == cfg.band_min_m and stereo.min_range_m == near
    assert GAZE_BAND_FACTOR * cfg.band_min_m < 0.6
    for g in (exact, stereo):
        g.grid = gm
        assert g.best_view(lambda p, y: T, pts) is not None, "open ground: seeable"
    xs = gm.spec.axis_centers(0)
    wall = np.abs(xs - 0.8) < 0.011
    gm.labels[wall], gm.cnt_occupied[wall] = Label.OBSERVED, 3
    assert stereo.best_view(lambda p, y: T, pts) is None, "its ray meets a wall at 0.8 m: not measured"
    assert exact.best_view(lambda p, y: T, pts) is not None, "exact depth measures the wall"
    assert stereo.best_view(lambda p, y: T, pts * [0.5, 1, 1, 1]) is None
    far = np.array([[1.5, 0.0, 1.0, 1.0]])
    gm.labels[wall], gm.cnt_occupied[wall] = Label.UNKNOWN, 0
    gm.labels[np.abs(xs - 2.0) < 0.011], gm.cnt_occupied[np.abs(xs - 2.0) < 0.011] = Label.OBSERVED, 3
    assert stereo.best_view(lambda p, y: T, far) is not None and stereo.best_view(lambda p, y: T, pts) is not None


def test_navigation_stereo_searches_to_its_own_nearest_depth():
    """With ``nav.stereo_min_depth_m`` (e.g. 0.6 m: corridor walls 0.5-1 m from the cameras are
    measured) a navigation run's matcher searches disparities down to it instead of the paper's 1 m
    (off by default); a config that fixes the disparities keeps them; bad values are refused naming
    the field."""
    from tests.stereo.synth import warp_pair
    from voxwalk.config import FieldError
    from voxwalk.errors import VoxwalkError
    from voxwalk.online.nav_config import nav_stereo_config
    from voxwalk.stereo.config import StereoConfig
    from voxwalk.stereo.matcher import StereoMatcher

    f_px, B = 1047.4, 0.144
    assert NavRunConfig().stereo_min_depth_m is None, "off by default (nav/overhead_slab stalled with it)"
    assert nav_stereo_config(StereoConfig(), NavRunConfig()) == StereoConfig()
    nav = NavRunConfig(stereo_min_depth_m=0.6)
    cfg = nav_stereo_config(StereoConfig(), nav)
    assert cfg.min_depth_m == 0.6 and StereoConfig().min_depth_m == 1.0, "the paper's config is unchanged"
    assert nav_stereo_config(StereoConfig(num_disparities=64), nav).num_disparities == 64
    assert nav_stereo_config(StereoConfig(), NavRunConfig(stereo_min_depth_m=None)).min_depth_m == 1.0
    with pytest.raises(VoxwalkError, match="stereo_min_depth_m"):
        nav_stereo_config(StereoConfig(min_depth_m=0.3, max_depth_m=0.5), nav)
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(FieldError, match="stereo_min_depth_m"):
            NavRunConfig(stereo_min_depth_m=bad)
    near, paper = StereoMatcher(cfg, f_px, B), StereoMatcher(StereoConfig(), f_px, B)
    assert 0.59 < near.nearest_depth_m <= 0.6 and 0.99 < paper.nearest_depth_m <= 1.0
    # a textured surface 0.75 m away (disparity 201 px), seeded: measured to 0.25 px by the
    # navigation matcher; the paper's range (largest disparity 151 px) cannot measure it
    d_true = f_px * B / 0.75
    left, right, d = warp_pair(np.random.default_rng(7), 96, 400, lambda x, y: np.full_like(x, d_true))
    inner = np.s_[20:-20, 240:-20]
    r_near, r_paper = near.match(left, right), paper.match(left, right)
    ok = np.isfinite(r_near.disparity_px[inner])
    assert ok.mean() > 0.9
    assert np.median(np.abs(r_near.disparity_px[inner][ok] - d[inner][ok])) < 0.25
    good_paper = np.abs(np.where(np.isfinite(r_paper.disparity_px), r_paper.disparity_px, -1e9) - d) < 1.0
    assert good_paper[inner].mean() < 0.01, "beyond the paper matcher's largest disparity"
