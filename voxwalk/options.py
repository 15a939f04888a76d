"""click parameter types shared by the stage commands: finite numbers, optionally in a range.

click's own ``float`` accepts ``nan`` and ``inf`` (and ``FloatRange`` lets NaN through, since
every comparison with NaN is false); these refuse them as a usage error naming the option::

    @click.option("--goal-x", type=FINITE)
    @click.option("--p-thd", type=finite(0, 1))
    @click.option("--start", type=(FINITE, FINITE))
"""

from __future__ import annotations

import math

import click


class FiniteFloat(click.ParamType):
    name = "number"

    def __init__(self, lo: float | None = None, hi: float | None = None, lo_open: bool = False,
                 hi_open: bool = False):
        self.lo, self.hi, self.lo_open, self.hi_open = lo, hi, lo_open, hi_open

    def _range(self) -> str:
        if self.lo is not None and self.hi is not None:
            return f" in {'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}{')' if self.hi_open else ']'}"
        if self.lo is not None:
            return f" {'>' if self.lo_open else '>='} {self.lo:g}"
        if self.hi is not None:
            return f" {'<' if self.hi_open else '<='} {self.hi:g}"
        return ""

    def convert(self, value, param, ctx):
        expected = f"a finite number{self._range()}"
        try:
            v = float(value)
        except (TypeError, ValueError):
            self.fail(f"expected {expected}, got {value!r}", param, ctx)
        ok = math.isfinite(v)
        if ok and self.lo is not None:
            ok = v > self.lo if self.lo_open else v >= self.lo
        if ok and self.hi is not None:
            ok = v < self.hi if self.hi_open else v <= self.hi
        if not ok:
            self.fail(f"expected {expected}, got {value!r}", param, ctx)
        return v


FINITE = FiniteFloat()


def finite(lo: float | None = None, hi: float | None = None, *, lo_open: bool = False,
           hi_open: bool = False) -> FiniteFloat:
    return FiniteFloat(lo, hi, lo_open, hi_open)


POSITIVE = FiniteFloat(0.0, None, lo_open=True)
NON_NEGATIVE = FiniteFloat(0.0, None)
PROBABILITY = FiniteFloat(0.0, 1.0)
