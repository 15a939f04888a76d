"""voxwalk run: the online loop on a small one-gate world, exact depth (fast) and bad input."""

import json

import pytest

from tests.conftest import rrd_entities, run_cli
from voxwalk.formats.dataset import Dataset
from voxwalk.formats.plan import load_plan
from voxwalk.mapping.grid import GridMap

# One board 3.5 m ahead whose opening (1.0 x 1.50 m) is lower than Talos's 1.69 m and narrower
# than its 1.08 m standard width; a solid wall at 5.5 m ends the walk.
SCENE = """
name: onegate
floor: {center_m: [3.0, 0.0], size_m: [10.0, 6.0], texel_m: 0.02}
gates:
  - {name: gate1, distance_m: 3.5, opening: {width_m: 1.0, height_m: 1.5}}
  - {name: wall, distance_m: 5.5, opening: null}
"""
CONFIG = """
depth: gt
steps_per_cycle: 3
map: {bounds_min_m: [0.5, -1.0, 0.04], bounds_max_m: [6.5, 1.0, 1.70], band_min_m: 1.5, band_max_m: 5.0}
plan:
  movable: {p_thd: 0.8, min_observations: 2, prior_free_until_m: 3.0, free_above_map: true, unobserved_is_free: true}
"""


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("run")
    (root / "scene.yaml").write_text(SCENE)
    (root / "run.yaml").write_text(CONFIG)
    out = root / "out"
    proc = run_cli("run", "--scene", str(root / "scene.yaml"), "--out", str(out), "--config", str(root / "run.yaml"),
                   check=True)
    (root / "stderr.txt").write_text(proc.stderr)  # the progress bar
    return out


def test_progress_bar_counts_metres_to_the_end_of_the_walk(run_dir):
    """The bar shows the metres walked of the way to the map's far edge (6.5 m from x = 0) and the
    view count, not views against max_cycles."""
    s = json.loads((run_dir / "summary.json").read_text())
    last = [ln for ln in (run_dir.parent / "stderr.txt").read_text().replace("\r", "\n").splitlines()
            if ln.startswith("online:")][-1]
    assert f"| {s['end_x_m']:.2f}/6.50 m" in last, last
    assert f"view {s['views']}, {s['steps']} steps" in last and "/200" not in last, last


def test_ducks_and_narrows_through_the_gate_and_stops_at_the_wall(run_dir):
    s = json.loads((run_dir / "summary.json").read_text())
    gate, wall = s["gates"]
    assert gate["passed"] and gate["ducked"] and gate["narrowed"]
    # against the TRUE opening, not the map: the body fits with room to spare
    assert gate["height_clearance_m"] > 0.0 and gate["width_clearance_m"] > 0.0
    assert not wall["passed"] and 0.0 <= wall["stopped_before_m"] < 1.0
    assert s["stop"] is not None and "stopped with the feet together" in s["stop"]["reason"]
    assert s["views"] >= 4  # the initial scan plus views while walking


def test_outputs_reload(run_dir):
    plan = load_plan(run_dir / "plan.json")
    assert len(plan.steps) > 5
    assert min(st.waist_height_m for st in plan.steps) < plan.initial_waist_height_m - 0.1
    feet_x = [st.foot.x_m for st in plan.steps]
    assert feet_x[-1] > 3.5  # beyond the gate
    gm = GridMap.load(run_dir / "map.npz")
    assert gm.counts()["OCCUPIED_P_THD"] > 1000  # the board and the wall are in the map
    ds = Dataset(run_dir / "capture")  # every view is kept as a dataset
    s = json.loads((run_dir / "summary.json").read_text())
    assert len(ds) == s["views"]
    assert (run_dir / "plan.png").stat().st_size > 10_000 and (run_dir / "config.yaml").is_file()


def test_refuses_non_empty_out_and_bad_config(run_dir, tmp_path):
    proc = run_cli("run", "--scene", "gates", "--out", str(run_dir), "--quiet")
    assert proc.returncode == 2 and "not empty; pass --overwrite" in proc.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text("steps_per_cycle: 0\n")
    proc = run_cli("run", "--scene", "gates", "--out", str(tmp_path / "o"), "--config", str(bad), "--quiet")
    assert proc.returncode == 2 and "steps_per_cycle: expected at least 1 step" in proc.stderr
    assert not (tmp_path / "o").exists()
    for rrd, why in (("r.txt", "expected a file name ending in .rrd"), ("o/r.rrd", "inside --out")):
        proc = run_cli("run", "--scene", "gates", "--out", str(tmp_path / "o"), "--rerun", str(tmp_path / rrd), "--quiet")
        assert proc.returncode == 2 and why in proc.stderr and not (tmp_path / "o").exists(), proc.stderr


def test_bundled_run_configs_equal_the_defaults(repo_root):
    from voxwalk.config import resolve
    from voxwalk.mapping.config import MapConfig
    from voxwalk.online.pipeline import RunConfig
    from voxwalk.planning.planner import PlanConfig

    d = RunConfig()
    assert resolve(RunConfig, repo_root / "configs/run/gates.yaml") == d
    assert resolve(MapConfig, repo_root / "configs/run/map.yaml", base=MapConfig(render=d.map.render)) == d.map
    assert resolve(PlanConfig, repo_root / "configs/run/plan.yaml") == d.plan


def test_closed_loop_walks_through_while_perceiving(tmp_path):
    """--closed-loop: the views come from the simulated robot's head while it walks in PyBullet."""
    (tmp_path / "scene.yaml").write_text(SCENE)
    (tmp_path / "run.yaml").write_text(CONFIG + "closed_loop: true\n")
    out = tmp_path / "out"
    run_cli("run", "--scene", str(tmp_path / "scene.yaml"), "--out", str(out), "--config", str(tmp_path / "run.yaml"),
            "--quiet", "--rerun", str(tmp_path / "run.rrd"), check=True)
    s = json.loads((out / "summary.json").read_text())
    ent = rrd_entities(tmp_path / "run.rrd", timeline="view")  # the recording: one row per view, then the walk
    assert ent["/world/camera/left/image"][0] == ent["/world/map/occupied"][0] == s["views"] == len(s["cycles"])
    assert ent["/world/map/occupied"][1]["Boxes3D:centers"][-1] == s["map_counts"]["OCCUPIED_P_THD"]
    assert rrd_entities(tmp_path / "run.rrd", timeline="time_s")["/world/robot/base_link_0"][0] > 0
    assert s["walk"]["closed_loop"] and not s["walk"]["fell"] and s["walk"]["collisions"] == []
    assert s["walk"]["zmp_inside_share"] >= 0.99
    assert s["gates"][0]["passed"] and not s["gates"][1]["passed"]
    r = json.loads((out / "walk" / "result.json").read_text())
    assert r["distance_m"] > 3.5  # through the gate, in the simulator
    ds = Dataset(out / "capture")
    # views after the scan come from the measured (swaying) robot, not from the planned posture:
    # the camera's lateral position wanders as the pelvis sways from foot to foot
    ys = [ds.world_from_cam(i)[1, 3] for i in range(len(ds))]
    assert max(ys) - min(ys) > 0.005
