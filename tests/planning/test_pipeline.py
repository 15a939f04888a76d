"""`voxwalk plan` end to end on synthetic maps: outputs, plan.json round trip, bad input."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from voxwalk.cli import cli
from voxwalk.formats.plan import load_plan
from voxwalk.mapping.grid import GridSpec
from voxwalk.planning.synthetic import scene_map
from voxwalk.scene import load_scene


@pytest.fixture(scope="module")
def gates_map(tmp_path_factory):
    d = tmp_path_factory.mktemp("maps")
    spec = GridSpec.from_bounds((0.0, -1.0, 0.0), (11.0, 1.0, 2.1), 0.02)
    p = d / "map.npz"
    scene_map(load_scene("gates"), spec).save(p)
    return p


def run(args):
    r = CliRunner().invoke(cli, args, catch_exceptions=False)
    return r.exit_code, r.output


def test_cli_writes_plan_and_figure(gates_map, tmp_path):
    out = tmp_path / "plan"
    code, text = run(["plan", str(gates_map), "--robot", "talos", "--out", str(out), "--scene", "gates"])
    assert code == 0, text
    for f in ("plan.json", "plan.png", "config.yaml", "summary.json"):
        assert (out / f).is_file()
    plan = load_plan(out / "plan.json")  # the walker's reader accepts it
    assert plan.robot == "talos" and len(plan.steps) > 20 and plan.stop is not None
    s = json.loads((out / "summary.json").read_text())
    g = {r["name"]: r for r in s["gates"]}
    assert g["gate1"]["passed"] and g["gate1"]["ducked"]
    assert g["gate2"]["passed"] and g["gate2"]["narrowed"] and not g["gate2"]["ducked"]
    assert not g["gate3"]["passed"] and g["gate3"]["stopped_before_m"] > 0
    assert g["gate1"]["height_clearance_m"] >= 0.05 - 1e-6 and g["gate2"]["width_clearance_m"] >= 0.10 - 1e-6
    assert s["min_height_clearance_m"] >= 0.05 - 1e-6 and s["min_width_clearance_m"] >= 0.10 - 1e-6
    import cv2

    img = cv2.imread(str(out / "plan.png"))
    assert img is not None and img.shape[0] > 300 and img.std() > 10
    assert "gate1: passed" in text and "stop:" in text


def test_config_file_and_flags(gates_map, tmp_path):
    cfgf = tmp_path / "c.yaml"
    cfgf.write_text("lookahead_m: 2.5\nheight_margin_m: 0.08\n")
    out = tmp_path / "p"
    code, text = run(["plan", str(gates_map), "--out", str(out), "--config", str(cfgf), "--goal-x", "2.0"])
    assert code == 0, text
    import yaml

    c = yaml.safe_load((out / "config.yaml").read_text())
    assert c["lookahead_m"] == 2.5 and c["height_margin_m"] == 0.08 and c["goal_x_m"] == 2.0
    plan = load_plan(out / "plan.json")
    assert plan.stop is None and plan.steps[-1].foot.x_m == pytest.approx(2.0, abs=0.25)


def test_bad_inputs(gates_map, tmp_path):
    out = tmp_path / "bad"
    # not a map
    f = tmp_path / "x.npz"
    np.savez(f, a=np.zeros(3))
    code, text = run(["plan", str(f), "--out", str(out)])
    assert code == 2 and "format" in text and text.count("\n") == 1
    # another version
    z = dict(np.load(gates_map))
    z["version"] = np.array(99)
    f2 = tmp_path / "v.npz"
    np.savez(f2, **z)
    code, text = run(["plan", str(f2), "--out", str(out)])
    assert code == 2 and "version" in text
    # a robot without the joint roles
    robot = tmp_path / "norole.yaml"
    robot.write_text("name: norole\njoints:\n  waist_yaw: no_such_joint\n")
    code, text = run(["plan", str(gates_map), "--robot", str(robot), "--out", str(out)])
    assert code == 2 and "no_such_joint" in text
    # start outside the map
    code, text = run(["plan", str(gates_map), "--out", str(out), "--start", "-4", "0"])
    assert code == 2 and "outside the map" in text
    code, text = run(["plan", str(gates_map), "--out", str(out), "--start", "1", "3"])
    assert code == 2 and "outside the map" in text
    # a bad config value
    cfgf = tmp_path / "c.yaml"
    cfgf.write_text("lookahead_m: -1\n")
    code, text = run(["plan", str(gates_map), "--out", str(out), "--config", str(cfgf)])
    assert code == 2 and "lookahead_m" in text
    assert not out.exists()  # nothing half-written


def test_cli_numeric_envelope_hrp2(tmp_path):
    spec = GridSpec.from_bounds((0.0, -1.0, 0.0), (11.0, 1.0, 2.1), 0.02)
    m = tmp_path / "map.npz"
    scene_map(load_scene("gates_hrp2"), spec).save(m)
    out = tmp_path / "hrp2"
    code, text = run(["plan", str(m), "--robot", "hrp2_envelope", "--out", str(out), "--scene", "gates_hrp2"])
    assert code == 0, text
    s = json.loads((out / "summary.json").read_text())
    assert s["envelope"]["standard_width_m"] == 0.75 and s["envelope"]["standard_height_m"] == 1.5
    g = {r["name"]: r for r in s["gates"]}
    assert g["gate1"]["ducked"] and g["gate2"]["narrowed"] and not g["gate3"]["passed"]
    code, text = run(["plan", str(m), "--robot", "no_such_robot", "--out", str(out / "x")])
    assert code == 2 and "unknown robot" in text and not (out / "x").exists()
