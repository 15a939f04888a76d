from dataclasses import dataclass

import pytest

from voxwalk.config import check, field, from_dict, resolve, to_dict, write_config
from voxwalk.errors import ConfigError
from voxwalk.robot.config import load_robot
from voxwalk.scene import load_scene


@dataclass(frozen=True)
class Inner:
    resolution_m: float = field(0.02, "voxel edge [m]")

    def __post_init__(self):
        check(self.resolution_m > 0, "resolution_m", "a positive resolution in metres", self.resolution_m)


@dataclass(frozen=True)
class Outer:
    name: str = field("x", "name")
    count: int = field(3, "count")
    inner: Inner = field(Inner(), "inner")
    size_m: tuple[float, float] = field((1.0, 2.0), "size")


def test_defaults_file_flags_order(tmp_path):
    f = tmp_path / "c.yaml"
    f.write_text("count: 5\ninner: {resolution_m: 0.05}\n")
    cfg = resolve(Outer, f, {"count": 7, "name": None})
    assert cfg.count == 7 and cfg.inner.resolution_m == 0.05 and cfg.name == "x"
    assert resolve(Outer, f).count == 5
    assert resolve(Outer).count == 3


def test_unknown_key_names_file_and_key(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("inner: {resolutoin_m: 0.05}\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml: unknown key 'inner\.resolutoin_m'"):
        resolve(Outer, f)


def test_wrong_type_and_impossible_value(tmp_path):
    f = tmp_path / "t.yaml"
    f.write_text("count: three\n")
    with pytest.raises(ConfigError, match=r"t\.yaml: count: expected an integer, got 'three'"):
        resolve(Outer, f)
    f.write_text("inner: {resolution_m: -0.02}\n")
    with pytest.raises(ConfigError, match=r"t\.yaml: inner\.resolution_m: expected a positive resolution"):
        resolve(Outer, f)
    with pytest.raises(ConfigError, match="size_m"):
        from_dict(Outer, {"size_m": [1.0]})


def test_bad_yaml_and_missing_file(tmp_path):
    f = tmp_path / "broken.yaml"
    f.write_text("a: [1, 2\n")
    with pytest.raises(ConfigError, match=r"broken\.yaml: not valid YAML"):
        resolve(Outer, f)
    with pytest.raises(ConfigError, match="no such config file"):
        resolve(Outer, tmp_path / "nope.yaml")


def test_written_config_reloads(tmp_path):
    cfg = resolve(Outer, None, {"count": 9})
    path = write_config(cfg, tmp_path / "config.yaml")
    assert resolve(Outer, path) == cfg
    assert to_dict(cfg)["size_m"] == [1.0, 2.0]


def test_bundled_scenes_and_robot_load():
    for name in ("gates", "gates_hrp2", "around_robot", "chessboard"):
        s = load_scene(name)
        assert s.name == name
    g = load_scene("gates")
    assert [x.distance_m for x in g.gates] == [4.0, 7.0, 10.0]
    r = load_robot("talos")
    assert r.rig.baseline_m == 0.144 and r.rig.top_offset_m == 0.070
    assert (r.rig.camera.width_px, r.rig.camera.height_px, r.rig.camera.vfov_deg) == (616, 472, 25.4)


def test_scene_refuses_opening_wider_than_board(tmp_path):
    f = tmp_path / "s.yaml"
    f.write_text("gates:\n  - {name: g, width_m: 1.0, opening: {width_m: 1.5, height_m: 1.0}}\n")
    with pytest.raises(ConfigError, match=r"s\.yaml: gates\[0\]\.opening\.width_m: expected an opening that fits"):
        load_scene(f)


def test_unknown_robot_and_scene_names():
    with pytest.raises(ConfigError, match="unknown robot 'asimo'; available: .*talos"):
        load_robot("asimo")
    with pytest.raises(ConfigError, match="unknown scene 'nowhere'; available: .*gates"):
        load_scene("nowhere")
