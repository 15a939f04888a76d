"""``voxwalk eval stereo|map``: each stage contributes its evaluation command as EVAL_COMMANDS."""

from __future__ import annotations

import importlib

import click


@click.group("eval")
def eval_group() -> None:
    """Evaluate a stage's output against ground truth."""


for _name in ("voxwalk.stereo.commands", "voxwalk.mapping.commands", "voxwalk.planning.commands",
              "voxwalk.walking.commands"):
    try:
        _mod = importlib.import_module(_name)
    except ModuleNotFoundError as e:
        if e.name is not None and (_name == e.name or _name.startswith(e.name + ".")):
            continue
        raise
    for _cmd in getattr(_mod, "EVAL_COMMANDS", []):
        eval_group.add_command(_cmd)

COMMANDS = [eval_group] if eval_group.commands else []
