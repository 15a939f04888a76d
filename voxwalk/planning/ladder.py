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

    def feasible_widths(self, fits: np.ndarray, change_fits) -> np.ndarray:
        """(N, waist levels, width levels): whether the posture at each dense pose of ``fits``
        (N, K) fits there *and* leads on along the rest of the path, one ladder step at a time: to
        the same or a neighbouring waist level at the next pose, or to a neighbouring width level
        there or in place, where ``change_fits(i, a, b)`` says the change from class ``a`` to
        ``b`` at pose ``i`` fits (the arms' and waist's arc in between; asked only where a level
        cannot go on as it is). The widest *fitting* level can be a trap: a body twisted far with
        its arms down may pass a board whose edge its rear hand then blocks, where folding the
        arms would sweep the hand through the board (nav/gates_walled with stereo); ladder levels
        that fit are not an interval (the folded body twisted a little is wider than both ends).
        Beyond a pose where nothing fits on this reading every posture may go on (the rest is
        unknown: no constraint from there)."""
        grid = np.where(self.cls >= 0, fits[:, self.cls], False)  # (N, waist levels, width levels)
        n = len(grid)
        feas = np.zeros_like(grid)
        if n == 0:
            return feas
        feas[-1] = grid[-1]
        for i in range(n - 2, -1, -1):
            nxt = feas[i + 1] if grid[i + 1].any() else np.ones_like(grid[i + 1])
            on = nxt.copy()
            on[1:] |= nxt[:-1]
            on[:-1] |= nxt[1:]  # the same width level at this or a neighbouring waist level
            f = grid[i] & on
            for _ in range(self.nu):  # width changes by one level, chained in place
                grown = False
                for wl, ul in np.argwhere(grid[i] & ~f):
                    for u2 in (ul - 1, ul + 1):
                        if 0 <= u2 < self.nu and (f[wl, u2] or on[wl, u2]) and self.cls[wl, u2] >= 0 and \
                                change_fits(i, int(self.cls[wl, ul]), int(self.cls[wl, u2])):
                            f[wl, ul] = grown = True
                            break
                if not grown:
                    break
            feas[i] = f
        return feas

    def feasible_width_table(self, fits: np.ndarray, feas: np.ndarray) -> np.ndarray:
        """:meth:`allow_tables`' width table (N, waist levels) from ``feas`` (:meth:`feasible_widths`):
        the widest level that fits and leads on; where none does at a waist level, the widest that fits."""
        _, ul = self.allow_tables(fits)
        return np.where(feas.any(axis=2), np.argmax(feas, axis=2), ul)

    def level_at_or_above(self, h: float) -> int:
        """The waist level whose height is the lowest one >= h (its body is at least as tall)."""
        ok = np.nonzero(self.waist_desc >= h - 1e-6)[0]
        return int(ok[-1]) if len(ok) else 0

    def class_at(self, h: float, ul: int) -> int:
        """The class of waist ``h`` (rounded up to a level) and width level ``ul`` (-1: none)."""
        return int(self.cls[self.level_at_or_above(h), ul])
