"""The ``voxwalk`` command line: a thin click layer over each stage's library functions.

Each stage package exposes ``COMMANDS`` (a list of click commands) in ``<stage>/commands.py``;
only stages that exist are listed by ``voxwalk --help``. Errors of type
:class:`~voxwalk.errors.VoxwalkError` print as one ``error:`` line and exit with status 2.
"""

from __future__ import annotations

import contextlib
import importlib
import signal
import sys
import threading

import click

from . import __version__, backend
from .errors import Interrupted, VoxwalkError

STAGE_MODULES = (
    "voxwalk.capture.commands",
    "voxwalk.stereo.commands",
    "voxwalk.mapping.commands",
    "voxwalk.planning.commands",
    "voxwalk.walking.commands",
    "voxwalk.evaluation.commands",
    "voxwalk.online.commands",
)


def one_line(text: object) -> str:
    """Collapse a message onto one line (the CLI's promise: one ``error:`` line)."""
    return " ".join(str(text).split())


@contextlib.contextmanager
def _signals():
    """SIGINT and SIGTERM raise :class:`Interrupted` in the main thread, once: the handlers then
    ignore further signals so that cleanup finishes; the old handlers come back afterwards."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    names = {signal.SIGINT: "SIGINT", signal.SIGTERM: "SIGTERM"}
    old = {s: signal.getsignal(s) for s in names}

    def handler(signum, frame):
        for s in names:
            signal.signal(s, signal.SIG_IGN)
        raise Interrupted(names[signum], 128 + signum)

    for s in names:
        signal.signal(s, handler)
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h if h is not None else signal.SIG_DFL)


def _usage_line(e: click.ClickException) -> str:
    ctx = getattr(e, "ctx", None)
    where = f"{ctx.command_path}: " if ctx is not None else ""
    return f"error: {where}{one_line(e.format_message())}"


class _Main(click.Group):
    """Every failure is one ``error:`` line on stderr: bad input and usage errors exit 2,
    SIGINT 130, SIGTERM 143 (after the stages have removed their temporary outputs)."""

    def invoke(self, ctx):
        try:
            with _signals():
                return super().invoke(ctx)
        except VoxwalkError as e:
            click.echo(f"error: {one_line(e)}", err=True)
        except click.exceptions.NoArgsIsHelpError:
            raise
        except click.ClickException as e:
            click.echo(_usage_line(e), err=True)
        except (KeyboardInterrupt, Interrupted) as e:
            name, code = (e.signame, e.exit_code) if isinstance(e, Interrupted) else ("SIGINT", 130)
            click.echo(f"error: interrupted by {name}; temporary outputs removed, nothing half-written kept",
                       err=True)
            ctx.exit(code)
        except OSError as e:  # unwritable --out, full disk, ...: the file and the reason, one line
            where = f"{e.filename}: " if e.filename else ""
            click.echo(f"error: {where}{one_line(e.strerror or e)}", err=True)
        ctx.exit(2)

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        try:
            rv = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except click.exceptions.NoArgsIsHelpError as e:
            e.show()
            sys.exit(e.exit_code)
        except click.ClickException as e:  # usage errors: one line, like every other error
            click.echo(_usage_line(e), err=True)
            sys.exit(2)
        except click.exceptions.Abort:
            click.echo("error: aborted", err=True)
            sys.exit(130)
        sys.exit(rv if isinstance(rv, int) else 0)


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
