"""The posture ladder of a body model: its waist levels (0 = standard, increasing = lower) and
width levels, the class at each pair, and the tables the footstep placement
(:mod:`voxwalk.planning.footsteps`) reads from a fits array."""

from __future__ import annotations

import numpy as np

from .body import BodyModel


class PostureLadder:
    """Waist levels (0 = standard, increasing = lower) and width levels of a body model."""

    def __init__(self, body: BodyModel):
        self.body = body
        self.waist_desc = body.waist_levels_m[::-1].copy()   # level -> waist height
        self.nw, self.nu = len(self.waist_desc), len(body.u_levels)
        self.cls = np.full((self.nw, self.nu), -1, int)
        self.levels = np.zeros((len(body.classes), 2), np.int64)  # class -> (waist level, width level)
        for c in body.classes:
            wl = self.nw - 1 - int(np.searchsorted(body.waist_levels_m, c.waist_height_m - 1e-9))
            ul = int(np.searchsorted(body.u_levels, c.u - 1e-9))
            self.cls[wl, ul] = c.index
            self.levels[c.index] = (wl, ul)

    def allow_tables(self, fits: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per dense pose of ``fits`` (N, K): the highest fitting waist level (-1 none; 0 =
        standard) and, per waist level, the widest fitting width level (large = none)."""
        grid = np.where(self.cls >= 0, fits[:, self.cls], False)  # (N, waist levels, width levels)
        any_u = grid.any(axis=2)
        hl = np.where(any_u.any(axis=1), np.argmax(any_u, axis=1), -1)
        ul = np.where(any_u, np.argmax(grid, axis=2), 10 ** 6)
        return hl, ul

    def level_at_or_above(self, h: float) -> int:
        """The waist level whose height is the lowest one >= h (its body is at least as tall)."""
        ok = np.nonzero(self.waist_desc >= h - 1e-6)[0]
        return int(ok[-1]) if len(ok) else 0

    def class_at(self, h: float, ul: int) -> int:
        """The class of waist ``h`` (rounded up to a level) and width level ``ul`` (-1: none)."""
        return int(self.cls[self.level_at_or_above(h), ul])
