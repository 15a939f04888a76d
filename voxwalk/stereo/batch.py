"""Where a stereo batch's frames are matched: in this process, one after another (the plain run), or
on a Ray cluster (``voxwalk stereo ROOT --ray [--address ADDR]``, :mod:`voxwalk.stereo.batch_ray`).

The frame loops of :mod:`voxwalk.stereo.datasets` and :mod:`voxwalk.stereo.benchmarks` keep their
one code path for the resume rules and the writes; they only ask :func:`matched` for each frame's
match::

    for item, head, keep, res in matched(items, head, load):
        if head[-1] is not None:   # resume: the record kept from summary.json
            ...
        ...                        # res: the StereoResult, written as before

``head(item)`` is the frame's resume decision (a tuple whose last element is the record to keep,
or None to match it); ``load(item)`` returns ``(matcher, images, keep)``: the frame's
:class:`~voxwalk.stereo.matcher.StereoMatcher`, its ``match()`` arguments and what the loop needs
beside the result (e.g. the ground truth; it stays in this process). The plain run calls
head, load and match one frame after another, exactly as a loop would; a Ray runner computes the
matches on the cluster ahead of the loop and hands them back in the same order, so the files,
``summary.json`` and what a re-run keeps are the same.
"""

from __future__ import annotations

import contextlib
import contextvars
from typing import Any, Callable, Iterable, Iterator

from ..errors import VoxwalkError

_RUNNER: contextvars.ContextVar = contextvars.ContextVar("voxwalk_stereo_runner", default=None)


def matched(items: Iterable, head: Callable[[Any], tuple], load: Callable[[Any], tuple]) -> Iterator[tuple]:
    """``(item, head(item), keep, result)`` for each item in order; ``keep`` and ``result`` are
    None for an item whose head keeps a record (resume)."""
    runner = _RUNNER.get()
    if runner is not None:
        yield from runner.matched(items, head, load)
        return
    for item in items:
        h = head(item)
        if h[-1] is not None:
            yield item, h, None, None
            continue
        matcher, images, keep = load(item)
        yield item, h, keep, matcher.match(*images)


@contextlib.contextmanager
def batch_runner(ray: bool = False, address: str | None = None) -> Iterator[None]:
    """Inside it, :func:`matched` computes on the Ray cluster at ``address`` (None: the Ray of this
    process if initialised, else ``ray.init()``'s default: ``RAY_ADDRESS``, the latest cluster
    started on this machine, or a new local one) when ``ray`` is true; else in this process."""
    if address is not None and not ray:
        raise VoxwalkError(f"--address {address}: expected --ray with it (the Ray cluster to match the frames on)")
    if not ray:
        yield
        return
    from .batch_ray import RayRunner

    runner = RayRunner(address)
    token = _RUNNER.set(runner)
    try:
        yield
    finally:
        _RUNNER.reset(token)
        runner.close()
