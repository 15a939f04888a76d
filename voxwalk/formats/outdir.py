"""Output folders committed as a set: checks, a lock, a temporary sibling, one rename.

Every stage that writes a folder (``--out``) goes through :func:`staged_output` (or, for the
resumable stereo stage, :func:`check_out` + :func:`output_lock`)::

    with staged_output(out, overwrite=overwrite, inputs=[dataset]) as tmp:
        ...write everything into tmp...
    # tmp was renamed onto out; on any error, SIGINT or SIGTERM it was removed instead

* ``--out`` may not be an input or inside one, nor hold an input (replacing it would delete it);
  an existing file is refused; an existing non-empty folder needs ``overwrite``.
* ``.OUT.lock`` beside the folder holds the writer's pid: a second run on the same ``--out``
  is refused while that process lives; a lock whose process is gone (SIGKILL) is stale and taken
  over, and the temporary folders it left (``.OUT.partial-*``, ``.OUT.old-*``) are removed.
* Nothing appears under ``out`` until everything was written; an existing ``out`` is moved aside,
  the new folder renamed in, the old one removed.
"""

from __future__ import annotations

import contextlib
import glob
import os
import shutil
import socket
import tempfile
from pathlib import Path
from typing import Iterable, Iterator

from ..errors import VoxwalkError
from .atomic import current_umask

_HELD: set[str] = set()  # locks held by this process (the CLI can run in-process, e.g. in tests)


def lock_path(out: Path) -> Path:
    return out.parent / f".{out.name}.lock"


def leftovers(out: Path) -> list[Path]:
    """Temporary folders of earlier runs on ``out`` (``.OUT.partial-*``, ``.OUT.old-*``)."""
    if not out.parent.is_dir():
        return []
    name = glob.escape(out.name)
    return sorted(p for pat in (f".{name}.partial-*", f".{name}.old-*") for p in out.parent.glob(pat))


def _resolved(p: Path) -> Path:
    return Path(os.path.realpath(p))


def check_out(out: str | Path, inputs: Iterable[str | Path | None] = (), overwrite: bool = False,
              resumable: bool = False) -> Path:
    """Refuse an ``--out`` that is a file, an input, inside an input, holds an input, or is not
    empty without ``overwrite`` (``resumable`` stages may continue in a folder of their own)."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise VoxwalkError(f"--out {out}: exists and is not a folder")
    r_out = _resolved(out)
    cwd, home = _resolved(Path.cwd()), _resolved(Path.home())
    if r_out == cwd or r_out in cwd.parents or r_out == home or r_out == Path(r_out.anchor):
        raise VoxwalkError(f"--out {out}: is the current folder, one above it, the home folder or the root; "
                           f"choose a dedicated output folder (it would be replaced as a whole)")
    for inp in inputs:
        if inp is None:
            continue
        r_in = _resolved(Path(inp))
        if r_out == r_in or r_in in r_out.parents:
            raise VoxwalkError(f"--out {out}: is the input {inp} or inside it; choose a folder outside the input")
        if r_out in r_in.parents:
            raise VoxwalkError(f"--out {out}: holds the input {inp}; writing there would replace the input")
    if out.is_dir() and not overwrite and not resumable and any(out.iterdir()):
        raise VoxwalkError(f"--out {out}: not empty; pass --overwrite to replace it")
    parent = out.parent if str(out.parent) else Path(".")
    existing = next((p for p in (parent, *parent.parents) if p.exists()), Path("."))
    if not existing.is_dir():
        raise VoxwalkError(f"--out {out}: {existing} is not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise VoxwalkError(f"--out {out}: cannot write in {existing} (permission denied)")
    return out


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # another user's live process
    return True


@contextlib.contextmanager
def output_lock(out: str | Path) -> Iterator[Path]:
    """Hold ``.OUT.lock`` (pid and host) while writing ``out``; stale locks and their temporary
    folders are cleaned first."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    lp = lock_path(out)
    key = str(_resolved(lp))
    me = f"{os.getpid()} {socket.gethostname()}\n"
    for _ in range(2):
        try:
            fd = os.open(lp, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666)
        except FileExistsError:
            try:
                pid_s, _, host = lp.read_text().partition(" ")
                pid = int(pid_s)
            except (OSError, ValueError):
                pid, host = -1, ""
            held_here = pid == os.getpid() and key in _HELD
            other_host = host.strip() not in ("", socket.gethostname())
            if held_here or (pid > 0 and pid != os.getpid() and not other_host and _pid_alive(pid)) or other_host:
                raise VoxwalkError(f"--out {out}: another voxwalk run (pid {pid}) is writing it (lock {lp}); "
                                   f"wait for it, or remove the lock if that process is gone") from None
            lp.unlink(missing_ok=True)  # stale: its process was killed (SIGKILL) or crashed
            continue
        with os.fdopen(fd, "w") as f:
            f.write(me)
        break
    else:
        raise VoxwalkError(f"--out {out}: could not take the lock {lp}")
    _HELD.add(key)
    try:
        for p in leftovers(out):  # nobody else writes out while we hold the lock: these are dead runs'
            shutil.rmtree(p, ignore_errors=True)
        yield lp
    finally:
        _HELD.discard(key)
        lp.unlink(missing_ok=True)


def make_partial(out: Path) -> Path:
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
    os.chmod(tmp, 0o777 & ~current_umask())
    return tmp


def commit_folder(tmp: Path, out: Path) -> Path:
    """Rename ``tmp`` onto ``out``; an existing ``out`` is moved aside first and then removed."""
    if out.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
        old.rmdir()
        out.rename(old)
        tmp.rename(out)
        shutil.rmtree(old, ignore_errors=True)
    else:
        tmp.rename(out)
    return out


@contextlib.contextmanager
def staged_output(out: str | Path, *, overwrite: bool = False,
                  inputs: Iterable[str | Path | None] = ()) -> Iterator[Path]:
    """Yield a temporary sibling folder of ``out``; rename it onto ``out`` when the block ends
    without an exception, remove it otherwise (also on SIGINT/SIGTERM via the CLI)."""
    out = check_out(out, list(inputs), overwrite)
    with output_lock(out):
        tmp = make_partial(out)
        try:
            yield tmp
            commit_folder(tmp, out)
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)
