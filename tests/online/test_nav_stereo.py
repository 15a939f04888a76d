"""voxwalk run --goal with the paper's stereo matcher in closed loop on two scenes of the suite
(``configs/scenes/nav/``): the depth the robot maps from is the matcher's, not the renderer's.
The rest of the suite runs with stereo in ``benchmarks/navigate.py --depth stereo`` (3-30 min a
scene on this machine); ``tests/core/test_nav_scenes.py`` checks every scene on its exact geometry."""

import json
import math

import pytest

from tests.conftest import run_cli
from voxwalk.formats.plan import load_plan
from voxwalk.robot.config import load_robot
from voxwalk.robot.envelope import robot_envelope
from voxwalk.scene import load_scene


def stereo_run(tmp_path, scene: str) -> tuple[dict, object]:
    out = tmp_path / "out"
    run_cli("run", "--scene", scene, "--goal-from-scene", "--closed-loop", "--depth", "stereo", "--out", str(out),
            "--quiet", check=True)
    return json.loads((out / "summary.json").read_text()), load_plan(out / "plan.json")


def check_safe(s: dict) -> None:
    """Stereo for real (dense enough to map from), no fall, no contact."""
    assert s["depth"] == "stereo" and s["mode"] == "navigate"
    dens = [c["stereo_density_pct"] for c in s["cycles"]]
    assert dens and max(dens) > 10.0, "the matcher produced the depth the map was built from"
    assert s["walk"]["closed_loop"] and not s["walk"]["fell"], s["walk"]
    assert s["walk"]["collisions"] == [], s["walk"]["collisions"]


def test_beam_room_with_stereo_reaches_the_goal_ducking_under_the_beam(tmp_path):
    """A 0.2 m deep beam (underside 1.55 m) across the way: with the way round it not observed the
    robot ducks under it (README: a detour is chosen only when the way round has been observed),
    and its head does not touch it."""
    s, plan = stereo_run(tmp_path, "nav/beam_room")
    check_safe(s)
    goal = load_scene("nav/beam_room").navigation.goal_xy_m
    assert s["stop"]["kind"] == "goal_reached" and s["reached"] and s["goal_distance_m"] <= 0.10 + 1e-6
    assert math.dist((s["stop"]["x_m"], s["stop"]["y_m"]), goal) <= 0.10 + 1e-6
    env = robot_envelope(load_robot("talos"))
    assert s["min_waist_height_m"] < env.standard_waist_height_m - 0.1, "ducked"
    assert any(c["gaze"].startswith("unobserved space") for c in s["cycles"]), "the head looked where it had to"


def test_turn_around_with_stereo_reaches_the_goal_behind_the_start_with_its_heading(tmp_path):
    """The goal 2.5 m behind the start, facing -x, in space not observed at the start."""
    s, plan = stereo_run(tmp_path, "nav/turn_around")
    check_safe(s)
    nav = load_scene("nav/turn_around").navigation
    assert s["stop"]["kind"] == "goal_reached" and s["reached"]
    assert s["goal_distance_m"] <= 0.10 + 1e-6 and s["goal_yaw_error_rad"] <= 0.2 + 1e-6
    assert nav.goal_yaw_rad is not None and abs(abs(nav.goal_yaw_rad) - math.pi) < 1e-3, "a goal facing back"
    assert plan.stop.kind.value == "goal_reached" and min(p[0] for p in plan.extra["path"]) < -1.0, "walked behind"
