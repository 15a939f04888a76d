"""Stage options made from config fields (voxwalk.options.ConfigOptions): ``--help`` shows each
field's help, unit and default, and the default comes from the dataclass alone."""

import re
from dataclasses import dataclass

import click
import pytest
from click.testing import CliRunner

from voxwalk.capture.commands import CAPTURE_OPTIONS
from voxwalk.cli import cli
from voxwalk.config import field, resolve
from voxwalk.mapping.commands import MAP_OPTIONS
from voxwalk.online.commands import RUN_OPTIONS
from voxwalk.options import ConfigOption, ConfigOptions, field_of, unit_of
from voxwalk.planning.commands import PLAN_OPTIONS, PLAN_OPTIONS_START
from voxwalk.stereo.commands import STEREO_OPTIONS
from voxwalk.stereo.config import StereoConfig
from voxwalk.walking.commands import WALK_OPTIONS

COMMANDS = {"stereo": [STEREO_OPTIONS], "map": [MAP_OPTIONS], "plan": [PLAN_OPTIONS_START, PLAN_OPTIONS],
            "capture": [CAPTURE_OPTIONS], "run": [RUN_OPTIONS], "walk": [WALK_OPTIONS]}


def _flat(text: str) -> str:
    """Help text without click's line wrapping (which also breaks after hyphens)."""
    return re.sub(r"-\s+", "-", " ".join(text.split()))


def _help(*args) -> str:
    r = CliRunner().invoke(cli, [*args, "--help"])
    assert r.exit_code == 0, r.output
    return _flat(r.output)


def _field_help(cls, dotted):
    return field_of(cls, dotted)[0].metadata["help"]


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_help_shows_each_fields_help_and_default(name):
    text = _help(name)
    cmd = cli.commands[name]
    for group in COMMANDS[name]:
        for spec in group.specs:
            assert _flat(_field_help(group.cls, spec.field)) in text, spec.field
            param = next(p for p in cmd.params if p.name == (spec.param or spec.field.rsplit(".", 1)[-1]))
            assert isinstance(param, ConfigOption) and param.default is None  # defaults < --config < flags
            shown = param.get_help_record(click.Context(cmd))[1]
            value = param.config_default()
            if value not in (None, False, ()):
                assert "default: " in shown, spec.field
                assert _flat(shown) in text


def test_defaults_and_units_as_shown():
    assert "[default: 15 px; 0<=x<=64]" in _help("stereo")
    assert "[default: 1 m]" in _help("stereo") and "[default: binocular]" in _help("stereo")
    m = _help("map")
    assert "[default: 0.02 m]" in m and "[default: 512 MiB]" in m and "[default: inf-as-unknown]" in m
    assert "[default: 0.5]" in m  # p_thd: "[0, 1]" in its help is a range, not a unit
    assert "[default: 1; 0<=x<=65535]" in _help("plan")  # a nested field: movable.min_observations
    assert "[default: 0 grey levels]" in _help("capture")
    assert "[default: 200; 1<=x<=10000]" in _help("run")


def test_option_names_kept():
    names = {o for p in cli.commands["stereo"].params for o in p.opts + p.secondary_opts}
    assert {"--matcher", "--window-half", "--min-depth", "--max-depth", "--min-disparity", "--num-disparities",
            "--trinocular", "--binocular", "--cloud"} <= names
    names = {o for p in cli.commands["map"].params for o in p.opts + p.secondary_opts}
    assert {"--resolution", "--bounds-min", "--bounds-max", "--p-thd", "--band-min", "--band-max", "--frame-step",
            "--max-frames", "--max-memory-mb", "--inf-as-free", "--inf-as-unknown"} <= names
    names = {o for p in cli.commands["plan"].params for o in p.opts}
    assert {"--start", "--goal-x", "--lookahead", "--p-thd", "--min-observations"} <= names


@dataclass(frozen=True)
class Wider(StereoConfig):
    window_half_px: int = field(7, "half window size of a wider test config [px]")


def test_default_comes_from_the_dataclass_only():
    """The same option list over a config whose field default and help differ: the option shows
    and yields the new ones (no second copy of them in the command)."""
    opts = ConfigOptions(Wider, *STEREO_OPTIONS.specs)
    seen = {}

    @click.command()
    @opts
    def cmd(**kw):
        seen["cfg"] = resolve(Wider, None, opts.overrides(kw))

    r = CliRunner().invoke(cmd, ["--help"])
    assert "half window size of a wider test config [px]" in _flat(r.output)
    assert "[default: 7 px; 0<=x<=64]" in _flat(r.output)
    assert CliRunner().invoke(cmd, []).exit_code == 0 and seen["cfg"].window_half_px == 7
    assert CliRunner().invoke(cmd, ["--window-half", "5"]).exit_code == 0 and seen["cfg"].window_half_px == 5
    r = CliRunner().invoke(cmd, ["--min-depth", "nan"])
    assert r.exit_code == 2 and "expected a finite number" in r.output


def test_unit_of():
    assert unit_of("min_depth_m") == "m" and unit_of("goal_yaw_rad") == "rad" and unit_of("single_support_s") == "s"
    assert unit_of("window_half_px") == "px" and unit_of("movable.min_observations") == ""
    assert unit_of("noise_std", "Gaussian image noise [grey levels, 0-255]") == "grey levels"
    assert unit_of("p_thd", "threshold, in [0, 1]") == ""
    assert unit_of("max_memory_mb", "more than this [MiB]") == "MiB"
