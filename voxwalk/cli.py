"""The ``voxwalk`` command line: a thin click layer over each stage's library functions.

Each stage package exposes ``COMMANDS`` (a list of click commands) in ``<stage>/commands.py``;
only stages that exist are listed by ``voxwalk --help``. Errors of type
:class:`~voxwalk.errors.VoxwalkError` print as one ``error:`` line and exit with status 2.
"""

from __future__ import annotations

import importlib
import sys

import click

from . import __version__, backend
from .errors import VoxwalkError

STAGE_MODULES = (
    "voxwalk.capture.commands",
    "voxwalk.stereo.commands",
    "voxwalk.mapping.commands",
    "voxwalk.planning.commands",
    "voxwalk.walking.commands",
    "voxwalk.evaluation.commands",
    "voxwalk.online.commands",
)


class _Main(click.Group):
    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except VoxwalkError as e:
            click.echo(f"error: {e}", err=True)
            ctx.exit(2)


@click.group(cls=_Main, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="voxwalk")
@click.option("--arch", type=click.Choice(backend.ARCHS), default=None, envvar="VOXWALK_ARCH",
              help="Taichi backend for the parallel kernels (default cpu).")
def cli(arch: str | None) -> None:
    """voxwalk: stereo -> 3D grid map -> step plan -> ZMP walking for humanoids.

    Stages chain through files (see datasets/README.md):
    capture -> stereo -> map -> plan -> walk; `run` does them in memory.
    """
    if arch:
        backend.set_default_arch(arch)


def _register() -> None:
    for name in STAGE_MODULES:
        try:
            mod = importlib.import_module(name)
        except ModuleNotFoundError as e:
            if e.name is not None and (name == e.name or name.startswith(e.name + ".")):
                continue  # the stage does not exist (yet)
            raise
        for cmd in getattr(mod, "COMMANDS", []):
            cli.add_command(cmd)


_register()


def main() -> None:
    cli(prog_name="voxwalk")


if __name__ == "__main__":
    sys.exit(main())
