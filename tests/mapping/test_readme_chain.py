"""The README's stage-by-stage command line (capture -> stereo -> map -> plan), exactly as printed
there, with the default configs, in a fresh folder.

The commands are read from README.md itself. Only the map stage's Open3D renders (about a minute
here; tested in test_pipeline.py) are replaced by a stub that reports them skipped."""

import json
import os
import shlex
from pathlib import Path

import pytest
from click.testing import CliRunner

from voxwalk.cli import cli

ROOT = Path(__file__).resolve().parents[2]


def readme_commands() -> list[list[str]]:
    """The capture, stereo, map and plan lines of the README's "The command line" block."""
    text = (ROOT / "README.md").read_text()
    block = text.split("## The command line", 1)[1].split("```", 2)[1]
    cmds = []
    for line in block.splitlines():
        words = shlex.split(line.split("  #", 1)[0])
        if words[:1] == ["voxwalk"] and words[1] in ("capture", "stereo", "map", "plan"):
            cmds.append(words[1:])
    return cmds


def test_readme_command_line_runs_with_the_default_configs(tmp_path, monkeypatch):
    import voxwalk.mapping.render as render

    cmds = readme_commands()
    assert [c[0] for c in cmds] == ["capture", "stereo", "map", "plan"]
    assert not any("--config" in c for c in cmds)  # the default configs
    monkeypatch.setattr(render, "render_map_subprocess",
                        lambda *a, **k: {"ok": False, "error": "renders skipped in this test", "files": []})
    monkeypatch.chdir(tmp_path)
    os.symlink(ROOT / "configs", tmp_path / "configs")  # as from the repository root
    for cmd in cmds:
        r = CliRunner().invoke(cli, cmd + (["--quiet"] if cmd[0] in ("capture", "stereo", "map") else []))
        assert r.exit_code == 0, f"voxwalk {' '.join(cmd)}:\n{r.output}"
    m = json.loads((tmp_path / "data" / "map" / "summary.json").read_text())
    g = m["grid"]
    assert g["bounds_from"] == "camera poses"
    assert g["origin_m"][0] < 0.0 < g["bounds_max_m"][0]  # the robot's start (0, 0) is inside the map ...
    assert g["bounds_max_m"][0] > 10.5                     # ... and it reaches past the third gate (10 m)
    assert g["origin_m"][1] < -0.9 and g["bounds_max_m"][1] > 0.9
    assert m["octomap"]["offset_m"] == [0.0, 0.0, 0.0]
    for f in ("map.npz", "map.ply", "map_points.ply", "map.bt"):
        assert (tmp_path / "data" / "map" / f).is_file()
    p = json.loads((tmp_path / "data" / "plan" / "summary.json").read_text())
    assert p["start_x_m"] == 0.0
    # the online loop's planner settings walk on the same map (not the default: the first metres in
    # front of the feet are never seen by the head cameras, so the default planner stops there)
    r = CliRunner().invoke(cli, ["plan", "data/map/map.npz", "--robot", "talos", "--scene", "gates", "--config",
                                 "configs/run/plan.yaml", "--out", "data/plan-run"])
    assert r.exit_code == 0, r.output
    assert json.loads((tmp_path / "data" / "plan-run" / "summary.json").read_text())["steps"] > 10
