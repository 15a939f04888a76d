"""Stereo batches on a Ray cluster: :class:`RayRunner` matches the frames of ``voxwalk stereo ROOT
--ray [--address HEAD:6379]`` on the cluster's workers and hands the results back in frame order.

Only the match moves: this process still reads the inputs, decides what a re-run keeps and writes
every file through the same atomic writers (:mod:`voxwalk.stereo.batch`), so the outputs are
byte-identical to the plain run's. The workers get the images through Ray's object store and need
voxwalk installed (the same version), not the dataset or the output folder.
"""

from __future__ import annotations

import collections
import logging
import os
import re
import signal
import socket
from typing import Any, Callable, Iterable, Iterator

from ..errors import VoxwalkError

CONNECT_TIMEOUT_S = 5.0
_ADDRESS = re.compile(r"^(?:ray://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(\d{1,5})$")
_END = object()


def one_line(text: object) -> str:
    return " ".join(str(text).split())


def check_address(address: str) -> tuple[str, int]:
    """(host, port) of ``HOST:PORT`` (or ``ray://HOST:PORT``) if a TCP connection opens there;
    else a one-line error naming the address."""
    m = _ADDRESS.match(address)
    if m is None or not 0 < int(m.group(2)) < 65536:
        raise VoxwalkError(f"--address {address!r}: expected HOST:PORT of a Ray cluster's head "
                           f"(e.g. 192.168.0.10:6379, as printed by `ray start --head`)")
    host, port = m.group(1).strip("[]"), int(m.group(2))
    try:
        with socket.create_connection((host, port), timeout=CONNECT_TIMEOUT_S):
            pass
    except OSError as e:
        why = e.strerror or type(e).__name__.replace("Error", " error").lower() or str(e)
        raise VoxwalkError(f"--address {address}: no Ray cluster reachable there ({one_line(why)}); start one "
                           f"with `ray start --head` on that machine") from None
    return host, port


def _match_on_worker(arch: str, spec: tuple, images: tuple):
    """Runs on a Ray worker: the frame's match with a matcher cached per config and rig."""
    from .. import backend
    from .matcher import match

    if backend.current_arch() is None:
        backend.set_default_arch(arch)
    cfg, focal_px, baseline_m, top_offset_m = spec
    top = images[2] if len(images) > 2 else None
    return match(images[0], images[1], cfg, top, focal_px=focal_px, baseline_m=baseline_m,
                 top_offset_m=top_offset_m)


class RayRunner:
    """Connects on the first frame that needs matching (a fully resumed batch never starts Ray);
    disconnects in :meth:`close`, and shuts down a local Ray only if it started it."""

    def __init__(self, address: str | None = None):
        try:
            import ray  # noqa: F401
        except ImportError:
            raise VoxwalkError("--ray: the ray package is not installed (pip install 'ray>=2.9')") from None
        if address is not None:
            check_address(address)
        self.address = address
        self._remote = None
        self._owner = False
        self.window = 2

    def _connect(self):
        import ray

        if self._remote is not None:
            return ray
        if not ray.is_initialized():
            kwargs: dict[str, Any] = dict(log_to_driver=False, logging_level=logging.WARNING)
            if self.address is None and not os.environ.get("RAY_ADDRESS"):
                kwargs["include_dashboard"] = False
            handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
            try:
                ray.init(address=self.address, **kwargs)
            except Exception as e:  # noqa: BLE001 - Ray raises ConnectionError, RuntimeError, ValueError...
                where = f"--address {self.address}" if self.address else "--ray"
                raise VoxwalkError(f"{where}: could not connect to a Ray cluster: {one_line(e)}") from None
            finally:
                for s, h in handlers.items():  # ray.init sets its own SIGTERM handler: keep the CLI's
                    if h is not None:
                        signal.signal(s, h)
            self._owner = True
        self.window = max(2, 2 * int(ray.cluster_resources().get("CPU", 1)))
        self._remote = ray.remote(num_cpus=1, max_retries=0)(_match_on_worker)
        return ray

    def _submit(self, matcher, images: tuple):
        from .. import backend

        ray = self._connect()
        spec = (matcher.cfg, matcher.focal_px, matcher.baseline_m, matcher.top_offset_m)
        return self._remote.remote(backend.default_arch(), spec, tuple(images))

    def _get(self, ref, item):
        import ray
        from ray.exceptions import RayError, RayTaskError

        try:
            return ray.get(ref)
        except RayTaskError as e:
            cause = getattr(e, "cause", None)
            if isinstance(cause, Exception) and not isinstance(cause, RayError):
                raise cause from None  # the worker's own error (e.g. a VoxwalkError), as the plain run raises it
            raise VoxwalkError(f"Ray: matching {item}: {one_line(e)[:300]}") from None
        except RayError as e:
            raise VoxwalkError(f"Ray: matching {item}: {type(e).__name__}: {one_line(e)[:300]}") from None

    def matched(self, items: Iterable, head: Callable, load: Callable) -> Iterator[tuple]:
        """As :func:`voxwalk.stereo.batch.matched`: up to ``window`` matches in flight, results
        in item order; an error in head/load is raised at that item's turn, as in the plain loop."""
        queue: collections.deque = collections.deque()
        it = iter(items)
        state = {"inflight": 0, "stop": False}

        def fill():
            while not state["stop"] and state["inflight"] < self.window:
                item = next(it, _END)
                if item is _END:
                    state["stop"] = True
                    return
                try:
                    h = head(item)
                    if h[-1] is not None:
                        queue.append((item, h, None, None))
                        continue
                    matcher, images, keep = load(item)
                    ref = self._submit(matcher, images)
                except Exception as e:  # noqa: BLE001 - re-raised in order below
                    queue.append((item, None, None, e))
                    state["stop"] = True
                    return
                queue.append((item, h, keep, ref))
                state["inflight"] += 1

        try:
            fill()
            while queue:
                item, h, keep, x = queue.popleft()
                if isinstance(x, Exception):
                    raise x
                if x is None:
                    yield item, h, None, None
                    continue
                state["inflight"] -= 1
                fill()  # keep the cluster busy while this frame is written
                yield item, h, keep, self._get(x, item)
        finally:
            self._cancel(x for *_, x in queue)

    def _cancel(self, refs) -> None:
        if self._remote is None:
            return
        import ray

        for r in refs:
            if r is not None and not isinstance(r, Exception):
                try:
                    ray.cancel(r, force=True)
                except Exception:  # noqa: BLE001 - best effort: the task may be done already
                    pass

    def close(self) -> None:
        if self._owner:
            import ray

            if ray.is_initialized():
                ray.shutdown()
            self._owner = False
        self._remote = None
