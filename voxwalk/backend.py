"""The one place Taichi is initialised.

Kernel modules call :func:`ensure_taichi` before allocating fields; the CLI calls
:func:`init_taichi` with ``--arch``. Nothing is allocated at import time.
"""

from __future__ import annotations

import os
from typing import Any

from .errors import VoxwalkError

ARCHS = ("cpu", "cuda", "vulkan", "gpu")
_state: dict[str, Any] = {"arch": None, "default": None}


def set_default_arch(arch: str) -> None:
    """The arch :func:`ensure_taichi` picks (the CLI's ``--arch``); does not initialise yet."""
    if arch not in ARCHS:
        raise VoxwalkError(f"--arch: expected one of {', '.join(ARCHS)}, got {arch!r}")
    _state["default"] = arch


def init_taichi(arch: str = "cpu", *, threads: int | None = None, debug: bool = False,
                random_seed: int = 0) -> Any:
    """Initialise Taichi once for the process; later calls with the same arch are no-ops.

    ``arch``: cpu (default), cuda, vulkan or gpu (the best available). A request for an arch the
    machine lacks is refused with a clear error rather than silently falling back.
    """
    import taichi as ti

    if arch not in ARCHS:
        raise VoxwalkError(f"--arch: expected one of {', '.join(ARCHS)}, got {arch!r}")
    if _state["arch"] is not None:
        if _state["arch"] != arch:
            raise VoxwalkError(
                f"Taichi is already initialised on {_state['arch']}; cannot switch to {arch} in one process"
            )
        return ti
    kwargs: dict[str, Any] = dict(debug=debug, random_seed=random_seed, log_level=ti.WARN,
                                  offline_cache=True)
    if arch == "cpu":
        kwargs["cpu_max_num_threads"] = threads or os.cpu_count() or 1
    ti.init(arch=getattr(ti, arch), **kwargs)
    actual = ti.lang.impl.current_cfg().arch
    if arch in ("cuda", "vulkan") and actual != getattr(ti, arch):
        ti.reset()
        raise VoxwalkError(f"--arch {arch}: this machine has no usable {arch} device")
    _state["arch"] = arch
    return ti


def ensure_taichi() -> Any:
    """Initialise Taichi on the default arch (``VOXWALK_ARCH`` or cpu) if nobody has yet."""
    if _state["arch"] is None:
        return init_taichi(_state["default"] or os.environ.get("VOXWALK_ARCH", "cpu"))
    import taichi as ti

    return ti


def current_arch() -> str | None:
    return _state["arch"]


def default_arch() -> str:
    """The arch this process runs (or would run) its kernels on: given to stereo's Ray workers."""
    return _state["arch"] or _state["default"] or os.environ.get("VOXWALK_ARCH", "cpu")
