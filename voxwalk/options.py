"""click parameter types shared by the stage commands: finite numbers, optionally in a range.

click's own ``float`` accepts ``nan`` and ``inf`` (and ``FloatRange`` lets NaN through, since
every comparison with NaN is false); these refuse them as a usage error naming the option::

    @click.option("--goal-x", type=FINITE)
    @click.option("--p-thd", type=finite(0, 1))
    @click.option("--start", type=(FINITE, FINITE))

and :class:`ConfigOptions`, which makes a stage's options from its config dataclass's fields
(name, type, default, unit and help in one place: the ``field(default, help)`` of the config).
"""

from __future__ import annotations

import dataclasses
import math
import re
import types
import typing
from typing import Any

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


# ---------------------------------------------------------------------------------------------
# Stage options generated from a config dataclass's fields: one source for name, type, default,
# unit and help (``voxwalk.config.field(default, help)``).

_SUFFIX_UNITS = (("_rad", "rad"), ("_deg", "deg"), ("_px", "px"), ("_mb", "MiB"), ("_m", "m"), ("_s", "s"))


@dataclasses.dataclass(frozen=True)
class Opt:
    """One option from a config field: ``field`` (dotted for nested configs, e.g. ``movable.p_thd``),
    the option's declarations (default ``--<field without its unit suffix>``, ``--x/--no-x`` for a
    bool), the function's parameter name (default the field's last part) and click.option overrides
    (``type=`` a narrower type, ``is_flag=True``, ``metavar=``, ...)."""

    field: str
    decls: tuple[str, ...] = ()
    param: str | None = None
    kwargs: dict = dataclasses.field(default_factory=dict)


def opt(field: str, *decls: str, param: str | None = None, **kwargs: Any) -> Opt:
    return Opt(field, decls, param, kwargs)


def unit_of(name: str, help_text: str = "") -> str:
    """The unit of a config field: from its name's suffix (``_m``, ``_s``, ``_rad``, ``_px``,
    ``_deg``, ``_mb``), else the first bracketed unit of its help (``[grey levels, 0-255]`` ->
    ``grey levels``); '' if none."""
    last = name.rsplit(".", 1)[-1]
    for suffix, unit in _SUFFIX_UNITS:
        if last.endswith(suffix):
            return unit
    for m in re.finditer(r"\[([^\]\[]+)\]", help_text):
        unit = re.split(r"[,;]", m.group(1))[0].strip()
        if re.match(r"[A-Za-z]", unit):  # not a range such as [0, 1]
            return unit
    return ""


def field_of(cls: type, dotted: str) -> tuple[dataclasses.Field, Any]:
    """The dataclass field at ``dotted`` and its type hint (nested configs followed)."""
    parts = dotted.split(".")
    for k, part in enumerate(parts):
        fields = {f.name: f for f in dataclasses.fields(cls)}
        if part not in fields:
            raise TypeError(f"{cls.__name__} has no field {part!r} (option for {dotted!r})")
        hint = typing.get_type_hints(cls)[part]
        if k == len(parts) - 1:
            return fields[part], hint
        cls = hint


def _strip_none(tp: Any) -> Any:
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return tp


def _click_type(tp: Any, name: str) -> Any:
    tp = _strip_none(tp)
    origin = typing.get_origin(tp)
    if origin is typing.Literal:
        return click.Choice([str(a) for a in typing.get_args(tp)])
    if origin is tuple and Ellipsis not in typing.get_args(tp):
        return tuple(_click_type(a, name) for a in typing.get_args(tp))
    if tp in (float, int, str):
        return FINITE if tp is float else tp
    raise TypeError(f"option for {name!r}: no click type for {tp!r}; give type= in opt()")


def _default_text(value: Any, unit: str, option: click.Option) -> str:
    """The field default as ``--help`` shows it: ``15 px``, ``0.5, -1, 0 m``, ``binocular``."""
    if value is None or value == ():
        return ""
    if isinstance(value, bool):
        if option.secondary_opts:
            return (option.opts if value else option.secondary_opts)[0].lstrip("-")
        return "on" if value else ""
    if isinstance(value, (tuple, list)):
        text = ", ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in value)
    else:
        text = f"{value:g}" if isinstance(value, float) else str(value)
    return f"{text} {unit}" if unit else text


class ConfigOption(click.Option):
    """A click option whose shown default is read from its config dataclass when ``--help`` is
    drawn (the option's own default stays None: defaults < ``--config FILE`` < flags)."""

    def __init__(self, *args: Any, config_field: tuple[type, str, str] | None = None, **kwargs: Any):
        self.config_field = config_field
        super().__init__(*args, **kwargs)

    def config_default(self) -> Any:
        cls, dotted, _ = self.config_field
        value = cls()
        for part in dotted.split("."):
            value = getattr(value, part)
        return value

    def get_help_record(self, ctx: click.Context):
        rec = super().get_help_record(ctx)
        if rec is None or self.config_field is None:
            return rec
        text = _default_text(self.config_default(), self.config_field[2], self)
        if not text:
            return rec
        spec, help_text = rec
        extra = f"default: {text}"
        if help_text.endswith("]") and "  [" in help_text:  # click's own [range] / [required]
            head, _, tail = help_text.rpartition("  [")
            return spec, f"{head}  [{extra}; {tail}"
        return spec, f"{help_text}  [{extra}]" if help_text else f"[{extra}]"


class ConfigOptions:
    """The click options of a stage command made from its config dataclass ``cls``::

        STEREO_OPTIONS = ConfigOptions(StereoConfig, "matcher", opt("window_half_px", type=click.IntRange(0, 64)), ...)

        @click.command("stereo")
        @STEREO_OPTIONS
        def stereo(matcher, window_half_px, ...):
            cfg = resolve(StereoConfig, config_file, STEREO_OPTIONS.overrides(locals()))

    Each option takes the field's help (with its unit appended when the help does not state it),
    shows the field's default, and has the type of the field's annotation (``float`` -> FINITE,
    ``Literal`` -> a choice, ``tuple[float, ...]`` -> that many numbers, ``bool`` -> ``--x/--no-x``)
    unless ``opt(type=...)`` narrows it. Not given, an option is None: the config file's value or
    the field default holds.
    """

    def __init__(self, cls: type, *specs: str | Opt):
        self.cls = cls
        self.specs = tuple(s if isinstance(s, Opt) else Opt(s) for s in specs)
        self._options = [self._option(s) for s in self.specs]

    def _option(self, spec: Opt):
        f, hint = field_of(self.cls, spec.field)
        help_text = f.metadata.get("help", "")
        unit = unit_of(spec.field, help_text)
        if unit in _UNIT_SUFFIXES_SHOWN and f"[{unit}]" not in help_text and "[" not in help_text:
            help_text = f"{help_text} [{unit}]"
        last = spec.field.rsplit(".", 1)[-1]
        param = spec.param or last
        kwargs = dict(spec.kwargs)
        decls = spec.decls
        is_bool = _strip_none(hint) is bool
        if not decls:
            flag = "--" + _strip_unit(last).replace("_", "-")
            decls = (f"{flag}/--no-{flag[2:]}",) if is_bool and not kwargs.get("is_flag") else (flag,)
        if not is_bool and "type" not in kwargs:
            kwargs["type"] = _click_type(hint, spec.field)
        kwargs.setdefault("default", None)
        kwargs.setdefault("help", help_text)
        return click.option(*decls, param, cls=ConfigOption, config_field=(self.cls, spec.field, unit), **kwargs)

    def __call__(self, fn):
        for o in reversed(self._options):
            fn = o(fn)
        return fn

    def overrides(self, values: dict) -> dict:
        """``{dotted field: value}`` of these options from the command's parameters (``locals()``)."""
        return {s.field: values[s.param or s.field.rsplit(".", 1)[-1]] for s in self.specs}


_UNIT_SUFFIXES_SHOWN = {u for _, u in _SUFFIX_UNITS}
_NAME_SUFFIXES = ("_rad", "_deg", "_px", "_m", "_s")  # dropped from option names (--min-depth); _mb is kept


def _strip_unit(name: str) -> str:
    for suffix in _NAME_SUFFIXES:
        if name.endswith(suffix):
            return name[: -len(suffix)]
    return name
