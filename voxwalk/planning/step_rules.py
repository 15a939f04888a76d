"""The per-step rules of the straight-line planner (paper IV-B, steps 1-4 of
:mod:`voxwalk.planning.planner`): the waist height, step length and width posture of one step
from the slices of the movable space its body sweeps and the slices ahead, or the reason it
cannot be taken.

:class:`SliceTables` holds what does not depend on the step (the map is fixed during one
``plan_steps`` call); :class:`StepRules` decides one step from the current state
(:meth:`StepRules.decide`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..robot.envelope import Envelope
from .movable import BLOCK_NAMES, BLOCK_UNOBSERVED, MovableSpace

if TYPE_CHECKING:
    from .planner import PlanConfig

ATTEMPTS = 8  # step lengths tried per step (the full one, then shorter ones)


class SliceTables:
    """Per-slice quantities that do not depend on the step (the map is fixed during one call)."""

    def __init__(self, ms: MovableSpace, env: Envelope, cfg: PlanConfig, y0: float):
        self.ms, self.env, self.cfg, self.y0 = ms, env, cfg, y0
        last = len(env.width_postures) - 1
        self.narrowest_m = float(env.width_m[:, last].max())
        self.min_walk_width_m = self.narrowest_m + cfg.width_margin_m
        self.h_free, self.h_block = ms.height_at_width(self.min_walk_width_m, y0)
        H = np.maximum.accumulate(env.height_m.max(axis=1))
        hs = env.waist_heights_m
        body = self.h_free - cfg.height_margin_m
        if len(hs) == 1:
            allow = np.where(body >= H[0], hs[0], -np.inf)
        else:
            allow = np.interp(np.minimum(body, H[-1]), H, hs, left=-np.inf)
            allow = np.where(body >= H[-1], hs[-1], allow)
        self.h_allow = allow  # -inf: no safe waist height fits

    def width_allow(self, sl: slice, body_height_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        w, b = self.ms.width_at_height(body_height_m + self.cfg.height_margin_m, self.y0, sl)
        return w - self.cfg.width_margin_m, w, b


def _steps_until(xa: np.ndarray, front: float, L: float, cfg: PlanConfig) -> np.ndarray:
    """Steps after this one before the body's sweep reaches each slice ``xa`` (>= 1). A step in
    place (L = 0) exists to adapt the posture: what the next nominal step would sweep must be met
    at once."""
    n = np.maximum(np.ceil((xa - front) / max(L, cfg.min_step_length_m) - 1e-9), 1.0)
    if L == 0.0:
        n = np.where(xa <= front + cfg.nominal_step_length_m, 1.0, n)
    return n


def _change_per_step(value: float, allowed: np.ndarray, xa: np.ndarray, front: float, L: float,
                     cfg: PlanConfig, cap: float) -> float:
    """The minimum rate at which ``value`` (waist height or body width) must come down for every
    slice ``xa`` ahead to allow it when the sweep reaches it (``allowed``), capped at ``cap`` per
    step; with no limiting slice ahead it may rise back by ``cap``."""
    if len(allowed):
        n = _steps_until(xa, front, L, cfg)
        r = float(np.max((value - allowed) / n))
    else:
        r = -np.inf
    return float(np.clip(r, -cap, cap)) if math.isfinite(r) else -cap


def _shorter(L: float, min_step_m: float) -> float:
    """Next step length to try when the step is too long to adapt in time: halve it down to the
    shortest step, then 0 (the swing foot lands beside the stance foot: a step in place)."""
    if L <= min_step_m + 1e-9:
        return 0.0
    return max(min_step_m, L / 2)


def _first_bad(sl: slice, mask: np.ndarray) -> int:
    return sl.start + int(np.argmax(mask))


@dataclass(frozen=True)
class Candidate:
    """A step length whose waist height works out: its landing x, the slices its body sweeps
    (``sweep``) and those ahead of it (``ahead``), its body front x and the waist height after it."""

    length_m: float
    land_x_m: float
    front_x_m: float
    sweep: slice
    ahead: slice
    waist_height_m: float


@dataclass(frozen=True)
class Decision:
    """One decided step: the candidate with the width posture after it (``posture_u``) and the
    free width of the sweep's slices."""

    step: Candidate
    posture_u: float
    free_width_m: np.ndarray


class StepRules:
    """Decides one step at a time on one map (see the module docstring). ``map_x_m``: the map's
    cell centres along x; ``table_end_m``: where the movable space's slices end."""

    def __init__(self, tables: SliceTables, env: Envelope, cfg: PlanConfig, map_x_m: np.ndarray,
                 table_end_m: float):
        self.T, self.ms, self.env, self.cfg = tables, tables.ms, env, cfg
        self.map_x_m, self.table_end_m = map_x_m, table_end_m

    def step_length(self, waist_height_m: float) -> float:
        """The step length at a waist height (step 2 of the planner's docstring)."""
        cfg = self.cfg
        reach = self.env.step_length_limit_m(waist_height_m)
        return max(cfg.min_step_length_m, min(cfg.nominal_step_length_m, cfg.step_reach_fraction * reach))

    def decide(self, feet: dict[str, float], swing: str, waist_height_m: float, posture_u: float
               ) -> tuple[Decision | None, str | None, str | None]:
        """The next step of the ``swing`` foot from feet x ``feet``, waist height and posture u:
        (the decision or None, why the last try was refused, why the full-length step was refused
        first). A step too long to adapt in time is shortened (:func:`_shorter`) and tried again."""
        h = waist_height_m
        stance = "right" if swing == "left" else "left"
        p = 0.5 * (feet["left"] + feet["right"])
        w = self.env.width_at(h, posture_u)
        L_try = self.step_length(h)
        fail_reason = first_fail = None
        for attempt in range(ATTEMPTS):
            h_next = h
            for _it in range(2):  # the step length at the lower of the old and new waist height
                L = L_try if attempt else min(L_try, self.step_length(min(h, h_next)))
                cand, fail_reason = self._candidate(h, L, p, feet[stance])
                if fail_reason is not None:
                    break
                h_next = cand.waist_height_m
            if fail_reason is not None:
                first_fail = first_fail or fail_reason
                if fail_reason.startswith("cannot") and L_try > 0:
                    L_try = _shorter(L_try, self.cfg.min_step_length_m)
                    continue
                break
            decision, fail_reason, narrow = self._width(cand, h, w, L_try > 0)
            if narrow is not None:
                first_fail = first_fail or narrow
                L_try = _shorter(L_try, self.cfg.min_step_length_m)
                continue
            if fail_reason is not None:
                break
            return decision, None, first_fail
        return None, fail_reason, first_fail

    # --- 1. height ------------------------------------------------------------------------------
    def _candidate(self, h: float, L: float, p: float, stance_x_m: float) -> tuple[Candidate | None, str | None]:
        """A step of length ``L`` from the stance foot at waist height ``h`` (feet centre ``p``):
        the candidate with the waist height after it, or why its sweep does not allow it."""
        env, cfg, ms, T = self.env, self.cfg, self.ms, self.T
        h_std = env.standard_waist_height_m
        land = stance_x_m + L
        back = p + env.x_back_m - cfg.depth_margin_m
        front = land + env.x_front_m + cfg.depth_margin_m
        if front > self.table_end_m:
            return None, self._unobserved(front)
        sw = ms.slices_between(back, front)
        ahead = ms.slices_between(front + 1e-9, front + cfg.lookahead_m)
        ha_sw = T.h_allow[sw]
        if np.any(~np.isfinite(ha_sw)):
            return None, self._height_reason(_first_bad(sw, ~np.isfinite(ha_sw)))
        lim_sw = float(ha_sw.min()) if len(ha_sw) else h_std
        if h > lim_sw + 1e-6:
            i = _first_bad(sw, ha_sw < h - 1e-9)
            return None, (f"cannot lower the waist in time: {h:.3f} m > {lim_sw:.3f} m allowed at "
                          f"x = {ms.x_m[i]:.2f} m")
        ha = T.h_allow[ahead]
        bad = ~np.isfinite(ha)
        n_ok = int(np.argmax(bad)) if bad.any() else len(ha)
        ha = ha[:n_ok]
        xa = ms.x_m[ahead][:n_ok]
        limiting = ha < h_std - 1e-9  # slices allowing the standard height do not limit rising
        dh = _change_per_step(h, ha[limiting], xa[limiting], front, L, cfg, cfg.max_waist_change_m)
        h_next = float(np.clip(h - dh, env.lowest_waist_height_m, h_std))
        return Candidate(L, land, front, sw, ahead, min(h_next, lim_sw)), None

    def _unobserved(self, x_m: float) -> str:
        xs = self.map_x_m
        return f"space at x = {x_m:.2f} m is not observed enough (map x {xs[0]:.2f}..{xs[-1]:.2f} m)"

    def _height_reason(self, i: int) -> str:
        x = self.ms.x_m[i]
        if self.T.h_block[i] == BLOCK_UNOBSERVED:
            return self._unobserved(x)
        return (f"free height {self.T.h_free[i]:.2f} m at x = {x:.2f} m (at the minimum walking width "
                f"{self.T.min_walk_width_m:.2f} m) is below the lowest safe posture's "
                f"{self.env.lowest_height_m:.2f} m + margin {self.cfg.height_margin_m:.2f} m")

    # --- 3. width -------------------------------------------------------------------------------
    def _width(self, c: Candidate, h: float, w: float, can_shorten: bool
               ) -> tuple[Decision | None, str | None, str | None]:
        """The width posture after the candidate step from body width ``w``: (the decision, or
        why the sweep is too narrow, or - when ``can_shorten`` - why the body cannot narrow in
        time at this step length)."""
        env, ms, T = self.env, self.ms, self.T
        h_next, sw = c.waist_height_m, c.sweep
        body_h = env.robot_height_m(max(h, h_next))
        wa_sw, wf_sw, wb_sw = T.width_allow(sw, body_h)
        w_narrow = env.width_at(h_next, len(env.width_postures) - 1)
        if np.any(wa_sw < w_narrow - 1e-9):
            i = _first_bad(sw, wa_sw < w_narrow - 1e-9)
            return None, self._width_reason(i, i - sw.start, wf_sw, wb_sw, body_h, w_narrow), None
        lim_w = float(wa_sw.min()) if len(wa_sw) else np.inf
        if w > lim_w + 1e-6:
            if can_shorten:
                return None, None, f"cannot narrow in time: body {w:.3f} m > {lim_w:.3f} m allowed"
            i = _first_bad(sw, wa_sw < w - 1e-9)
            return None, (f"cannot narrow in time: body {w:.3f} m > {lim_w:.3f} m allowed at "
                          f"x = {ms.x_m[i]:.2f} m"), None
        # the minimum rate the space ahead demands, capped; never wider than the sweep allows
        w_target = min(w - self._width_change(c, w, w_narrow), lim_w)
        return Decision(c, env.u_for_width(h_next, w_target), wf_sw), None, None

    def _width_change(self, c: Candidate, w: float, w_narrow: float) -> float:
        """How much narrower the body must get this step for the slices ahead, where the body will
        be no higher than the waist allowed there (negative: it may widen)."""
        env, cfg, ms, T = self.env, self.cfg, self.ms, self.T
        ha_all = T.h_allow[c.ahead]
        h_there = np.minimum(c.waist_height_m, np.where(np.isfinite(ha_all), ha_all, env.lowest_waist_height_m))
        wa, _, _ = T.width_allow(c.ahead, env.body_height_table(h_there))
        okmask = np.isfinite(ha_all) & (wa >= w_narrow - 1e-9)
        n_ok = int(np.argmax(~okmask)) if (~okmask).any() else len(wa)
        wa = wa[:n_ok]
        xa = ms.x_m[c.ahead][:n_ok]
        limiting = wa < env.width_at(c.waist_height_m, 0) - 1e-9  # slices allowing the standard width
        return _change_per_step(w, np.minimum(wa[limiting], 1e6), xa[limiting], c.front_x_m, c.length_m, cfg,
                                cfg.max_width_change_m)

    def _width_reason(self, i: int, j: int, wf_sw: np.ndarray, wb_sw: np.ndarray, body_h: float,
                      w_narrow: float) -> str:
        x, hm, wm = self.ms.x_m[i], self.cfg.height_margin_m, self.cfg.width_margin_m
        if wb_sw[j] == BLOCK_UNOBSERVED:
            return (f"free width {wf_sw[j]:.2f} m at x = {x:.2f} m is bounded by space not "
                    f"observed enough (narrowest posture {w_narrow:.2f} m + margin {wm:.2f} m)")
        return (f"free width {wf_sw[j]:.2f} m at x = {x:.2f} m (at height "
                f"{body_h + hm:.2f} m, {BLOCK_NAMES[int(wb_sw[j])]}) is below the narrowest "
                f"posture's {w_narrow:.2f} m + margin {wm:.2f} m")
