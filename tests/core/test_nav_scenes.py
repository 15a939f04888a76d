"""The navigation suite (configs/scenes/nav/): every scene loads, states its goal and expected
outcome, has its start and goal on its floor, builds in PyBullet, and its expected outcome holds
for the scene's exact geometry with Talos's posture envelope (a disc body per posture)."""

import math
import shutil

import numpy as np
import pytest
import yaml

from voxwalk.config import to_dict
from voxwalk.errors import ConfigError
from voxwalk.planning.topview import scene_free_height
from voxwalk.scene import SCENE_DIR, load_scene, nav_scene_names, scene_boxes

NAV = nav_scene_names()
REQUIRED = {"l_corridor", "offset_opening", "overhead_slab", "bar_corridor", "beam_room", "clutter",
            "dead_end", "gates_walled", "duck_twist_fold", "goal_in_obstacle"}

# Talos's envelope (README, robot section) and the planner's margins: 0.05 m above the head,
# ~0.16 m in width (0.08 m beside each side: margins and sway).
STANDARD_H, STANDARD_W = 1.693, 1.078
LOWEST_H, NARROWEST_W = 1.393, 0.567
HEAD_MARGIN, WIDTH_MARGIN = 0.05, 0.16
POSTURES = {  # name -> (free height needed [m], disc radius [m])
    "standard": (STANDARD_H + HEAD_MARGIN, (STANDARD_W + WIDTH_MARGIN) / 2),
    "ducked": (LOWEST_H + HEAD_MARGIN, (STANDARD_W + WIDTH_MARGIN) / 2),
    "folded": (STANDARD_H + HEAD_MARGIN, (NARROWEST_W + WIDTH_MARGIN) / 2),
    "compact": (LOWEST_H + HEAD_MARGIN, (NARROWEST_W + WIDTH_MARGIN) / 2),  # ducked and folded
}
RES = 0.01

# Per scene, what the exact geometry must allow (True) or refuse (False) for one posture held all
# the way ("standard" ...), or on the straight segment from the start to the goal ("line_...").
SHAPE = {
    "nav/l_corridor": {"standard": True, "line_standard": False},
    "nav/offset_opening": {"standard": True, "line_standard": False},
    "nav/overhead_slab": {"standard": False, "folded": False, "ducked": True},
    "nav/bar_corridor": {"ducked": False, "folded": False, "compact": True},
    "nav/beam_room": {"standard": True, "line_standard": False, "line_ducked": True},
    "nav/clutter": {"standard": True, "line_compact": False},
    "nav/dead_end": {"compact": False},
    "nav/gates_walled": {"ducked": False, "folded": False, "compact": True},
    "nav/duck_twist_fold": {"ducked": False, "folded": False, "compact": True},
    "nav/goal_in_obstacle": {},
    "nav/turn_around": {"standard": True, "line_standard": False},
    "nav/narrow_slot": {"compact": False, "line_compact": False},
}


def _on_floor(scene, xy, inset=0.0):
    (cx, cy), (sx, sy) = scene.floor.center_m, scene.floor.size_m
    return abs(xy[0] - cx) <= sx / 2 - inset and abs(xy[1] - cy) <= sy / 2 - inset


class Reach:
    """Where a disc body of one posture may stand (free height and clearance), on a 1 cm grid."""

    def __init__(self, scene):
        from scipy import ndimage

        self.ndimage = ndimage
        (cx, cy), (sx, sy) = scene.floor.center_m, scene.floor.size_m
        self.x0, self.y0 = cx - sx / 2 - 0.05, cy - sy / 2 - 0.05
        self.free = scene_free_height(scene, (self.x0, cx + sx / 2 + 0.05, self.y0, cy + sy / 2 + 0.05), RES)
        self.scene = scene
        self._ok = {}

    def allowed(self, posture):
        if posture not in self._ok:
            h, r = POSTURES[posture]
            # distance from a free cell centre to the nearest blocked cell centre overestimates the
            # clearance to the true edge by at most one cell: count half a cell off
            d = self.ndimage.distance_transform_edt(self.free >= h, sampling=RES)
            self._ok[posture] = d - RES / 2 >= r
        return self._ok[posture]

    def cell(self, xy):
        return int(round((xy[0] - self.x0) / RES)), int(round((xy[1] - self.y0) / RES))

    def reachable(self, posture):
        lab, _ = self.ndimage.label(self.allowed(posture))
        s, g = lab[self.cell(self.scene.start_xy_m)], lab[self.cell(self.scene.navigation.goal_xy_m)]
        return bool(s != 0 and s == g)

    def line_clear(self, posture):
        (x0, y0), (x1, y1) = self.scene.start_xy_m, self.scene.navigation.goal_xy_m
        n = int(math.hypot(x1 - x0, y1 - y0) / RES) + 2
        ok = self.allowed(posture)
        return all(ok[self.cell((x0 + t * (x1 - x0), y0 + t * (y1 - y0)))] for t in np.linspace(0, 1, n))


def test_suite_has_the_required_scenes():
    assert len(NAV) >= 10
    assert REQUIRED <= {n.split("/", 1)[1] for n in NAV}
    assert set(SHAPE) == set(NAV), "every scene needs its geometric expectations in SHAPE"


@pytest.mark.parametrize("name", NAV)
def test_scene_states_goal_and_outcome(name):
    s = load_scene(name)
    assert s.name == name  # load_scene(scene.name) finds it again
    nav = s.navigation
    assert nav is not None and nav.expect in ("goal_reached", "no_path", "unreachable_goal", "blocked")
    assert nav.tests.strip() and s.description.strip()
    assert s.floor.enabled and _on_floor(s, nav.goal_xy_m, inset=0.5) and _on_floor(s, s.start_xy_m, inset=0.5)
    assert 2.0 <= math.dist(s.start_xy_m, nav.goal_xy_m) <= 10.0  # compact: short closed-loop runs
    assert s.trajectory.start_xy_m == s.start_xy_m
    again = load_scene(name)
    assert again == s


@pytest.mark.parametrize("name", NAV)
def test_expected_outcome_holds_for_the_exact_geometry(name):
    s = load_scene(name)
    r = Reach(s)
    expect = s.navigation.expect
    goal_free = r.free[r.cell(s.navigation.goal_xy_m)]
    if expect == "unreachable_goal":
        assert goal_free <= 0.0  # inside a solid standing on the floor
        return
    assert goal_free >= POSTURES["standard"][0]  # the goal is on free floor
    if expect == "goal_reached":
        assert r.reachable("compact")
    else:  # no_path / blocked: not even the most compact posture gets there
        assert not r.reachable("compact")
    for key, want in SHAPE[name].items():
        got = r.line_clear(key[5:]) if key.startswith("line_") else r.reachable(key)
        assert got == want, f"{name}: {key}: expected {want}, got {got}"


def test_every_nav_scene_builds_in_pybullet():
    import pybullet as p

    from voxwalk.sim.world import build_world, connect

    cid = connect()
    try:
        for name in NAV:
            s = load_scene(name)
            p.resetSimulation(physicsClientId=cid)
            w = build_world(s, cid)
            assert len(w.body_ids) == 1 + len(scene_boxes(s))  # floor + every solid
            shutil.rmtree(w.texture_dir, ignore_errors=True)
    finally:
        p.disconnect(cid)


def test_old_scenes_have_no_navigation_and_roundtrip(tmp_path):
    for q in sorted(SCENE_DIR.glob("*.yaml")):
        assert load_scene(q.stem).navigation is None
    s = load_scene("nav/l_corridor")
    f = tmp_path / "scene.yaml"  # as `voxwalk capture` writes it into a dataset
    f.write_text(yaml.safe_dump(to_dict(s), sort_keys=False))
    assert load_scene(f).navigation == s.navigation


@pytest.mark.parametrize("nav, match", [
    ("{goal_xy_m: [.nan, 0.0], expect: goal_reached, tests: x}", r"navigation.goal_xy_m(\[0\])?: expected (two finite|a finite number)"),
    ("{goal_xy_m: [1.0, 0.0], goal_yaw_rad: .inf, expect: goal_reached, tests: x}", "navigation.goal_yaw_rad"),
    ("{goal_xy_m: [1.0, 0.0], expect: arrive, tests: x}", "navigation.expect: expected one of"),
    ("{goal_xy_m: [1.0, 0.0], expect: no_path}", "navigation.tests: expected one sentence"),
    ("{goal_xy_m: [1.0], expect: no_path, tests: x}", "navigation.goal_xy_m: expected a list of 2"),
])
def test_bad_navigation_block_is_one_line(tmp_path, nav, match):
    f = tmp_path / "bad.yaml"
    f.write_text(f"name: bad\nnavigation: {nav}\n")
    with pytest.raises(ConfigError, match=match):
        load_scene(f)


def test_unknown_scene_lists_the_suite():
    with pytest.raises(ConfigError, match=r"available: .*nav/l_corridor"):
        load_scene("nav/nowhere")
