"""PostureLadder.feasible_widths: the widest width level that fits *and* leads on along the path."""

from types import SimpleNamespace

import numpy as np

from voxwalk.planning.ladder import PostureLadder

WAISTS_M = (0.8, 1.0)     # two waist levels (level 0 = the standard 1.0 m)
WIDTHS = (0.0, 1.0, 2.0, 3.0)  # four width levels (0 = widest)


def _ladder() -> PostureLadder:
    classes = [SimpleNamespace(index=k, waist_height_m=h, u=u)
               for k, (h, u) in enumerate((h, u) for h in WAISTS_M[::-1] for u in WIDTHS)]
    body = SimpleNamespace(waist_levels_m=np.array(WAISTS_M), u_levels=np.array(WIDTHS), classes=classes)
    return PostureLadder(body)


def _fits(lad: PostureLadder, per_pose: list[set[int]]) -> np.ndarray:
    """(N, K) fits where pose i fits the width levels per_pose[i] at every waist level."""
    fits = np.zeros((len(per_pose), len(lad.body.classes)), bool)
    for i, levels in enumerate(per_pose):
        for wl in range(lad.nw):
            for ul in levels:
                fits[i, lad.cls[wl, ul]] = True
    return fits


def test_a_level_that_fits_but_cannot_change_in_time_is_not_the_widest_feasible():
    lad = _ladder()
    # open floor, then a gate where level 2 does not fit (the fitting levels are not an interval),
    # then a stretch after it that only levels 2 and 3 fit
    per_pose = [{0, 1, 2, 3}] * 5 + [{1, 3}] * 5 + [{2, 3}] * 5
    fits = _fits(lad, per_pose)
    gate = slice(5, 10)
    blocked = lambda i, a, b: not (5 <= i <= 9 and lad.levels[a][1] == 1 and lad.levels[b][1] == 2)  # noqa: E731
    _, ul_fit = lad.allow_tables(fits)
    feas = lad.feasible_widths(fits, blocked)
    table = lad.feasible_width_table(fits, feas)
    assert (ul_fit[gate] == 1).all()                    # the widest that fits in the gate ...
    assert (table[gate] == 3).all()                     # ... is a trap: only level 3 leads on
    assert not feas[gate, :, 1].any() and feas[gate, :, 3].all()
    assert (table[:5] == 0).all() and feas[:5].all()    # before it every level can still narrow in time
    assert (table[10:] == 2).all()
    # with every change possible, level 1 changes to 2 where the gate ends: not a trap
    free = lad.feasible_width_table(fits, lad.feasible_widths(fits, lambda i, a, b: True))
    assert (free[gate] == 1).all()


def test_nothing_known_ahead_constrains_nothing_and_no_feasible_level_falls_back_to_the_fits():
    lad = _ladder()
    never = lambda i, a, b: False  # noqa: E731
    # a pose that nothing fits (unobserved ahead): no constraint from beyond it
    fits = _fits(lad, [{0, 1}] * 3 + [set()] + [{3}] * 2)
    feas = lad.feasible_widths(fits, never)
    assert feas[:3, :, :2].all() and not feas[:3, :, 2:].any()
    # no change possible and level 0 dies ahead where only 3 fits: no feasible level at the first
    # poses, whose table keeps the widest fitting level
    fits = _fits(lad, [{0}] * 3 + [{3}] * 2)
    feas = lad.feasible_widths(fits, never)
    assert not feas[:3].any()
    assert (lad.feasible_width_table(fits, feas)[:3] == 0).all()
    assert lad.feasible_widths(np.zeros((0, len(lad.body.classes)), bool), never).shape == (0, lad.nw, lad.nu)
