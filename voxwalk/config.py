"""Frozen, validated configs from YAML: defaults < ``--config FILE`` < command-line flags.

Every stage describes its options as a frozen dataclass whose fields all have defaults and whose
field docs (``metadata={"help": ...}``) say the unit. This module turns plain dicts (YAML) into
such dataclasses, refusing unknown keys, wrong types and impossible values with one line that
names the file, the key and what was expected::

    cfg = resolve(StereoConfig, config_file="my.yaml", overrides={"window_half_px": 7})
    write_config(cfg, out_dir / "config.yaml")

Validation lives in each dataclass's ``__post_init__`` through :func:`check`, which raises a
:class:`FieldError` naming the field; :func:`from_dict` adds the file and the key path.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from pathlib import Path
from typing import Any, Literal, TypeVar, get_args, get_origin, get_type_hints

import yaml

from .errors import ConfigError

T = TypeVar("T")

__all__ = [
    "FieldError",
    "check",
    "check_number",
    "is_finite_number",
    "field",
    "from_dict",
    "to_dict",
    "load_yaml",
    "resolve",
    "write_config",
    "replace",
]


class FieldError(ValueError):
    """Raised inside ``__post_init__``: the field ``key`` holds an impossible value."""

    def __init__(self, key: str, expected: str, got: Any = dataclasses.MISSING):
        self.key = key
        self.expected = expected
        self.got = got
        msg = f"expected {expected}"
        if got is not dataclasses.MISSING:
            msg += f", got {got!r}"
        super().__init__(f"{key}: {msg}")


def check(condition: bool, key: str, expected: str, got: Any = dataclasses.MISSING) -> None:
    """Raise :class:`FieldError` for ``key`` unless ``condition`` holds."""
    if not condition:
        raise FieldError(key, expected, got)


def is_finite_number(value: Any) -> bool:
    """True for an int or float (not a bool) that is neither NaN nor infinite."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def check_number(value: Any, key: str, lo: float | None = None, hi: float | None = None, *,
                 lo_open: bool = False, hi_open: bool = False, unit: str = "") -> float:
    """``float(value)`` if it is a finite number within [lo, hi] (open ends with ``*_open``);
    else :class:`FieldError` naming ``key``. The one range check of configs, scenes, plan.json
    and walk specs."""
    u = f" {unit}" if unit else ""
    if lo is not None and hi is not None:
        rng = f" in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}{u}"
    elif lo is not None:
        rng = f" {'>' if lo_open else '>='} {lo:g}{u}"
    elif hi is not None:
        rng = f" {'<' if hi_open else '<='} {hi:g}{u}"
    else:
        rng = ""
    expected = f"a finite number{rng}"
    check(is_finite_number(value), key, expected, value)
    v = float(value)
    ok = (lo is None or (v > lo if lo_open else v >= lo)) and (hi is None or (v < hi if hi_open else v <= hi))
    check(ok, key, expected, value)
    return v


def field(default: Any = dataclasses.MISSING, help: str = "", **kwargs: Any) -> Any:
    """A dataclass field with a help string (shown by ``--help`` and in the docs).

    Mutable defaults (``dict``/``list`` or instances of them, dataclass instances) go through
    ``default_factory``; tuples are fine as they are.
    """
    md = {"help": help}
    if default in (dict, list):
        return dataclasses.field(default_factory=default, metadata=md, **kwargs)
    if isinstance(default, (dict, list)):
        value = default
        return dataclasses.field(default_factory=lambda: type(value)(value), metadata=md, **kwargs)
    if default is not dataclasses.MISSING and dataclasses.is_dataclass(default):
        value = default
        return dataclasses.field(default_factory=lambda: value, metadata=md, **kwargs)
    return dataclasses.field(default=default, metadata=md, **kwargs)


def _type_name(tp: Any) -> str:
    origin = get_origin(tp)
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in get_args(tp))
    if origin in (typing.Union, types.UnionType):
        args = [a for a in get_args(tp) if a is not type(None)]
        inner = " or ".join(_type_name(a) for a in args)
        return f"{inner} or null" if len(args) < len(get_args(tp)) else inner
    if origin is tuple:
        args = get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return f"a list of {_type_name(args[0])}"
        return f"a list of {len(args)} ({', '.join(_type_name(a) for a in args)})"
    if origin is dict:
        k, v = get_args(tp)
        return f"a mapping of {_type_name(k)} to {_type_name(v)}"
    if dataclasses.is_dataclass(tp):
        return f"a mapping ({tp.__name__})"
    return {float: "a number", int: "an integer", bool: "true or false", str: "a string"}.get(
        tp, getattr(tp, "__name__", str(tp))
    )


class _TypeMismatch(Exception):
    pass


def _convert(value: Any, tp: Any, key: str, source: str) -> Any:
    """Convert a YAML value to ``tp``; raise ConfigError naming ``source`` and ``key``."""

    def fail() -> typing.NoReturn:
        raise ConfigError(f"{source}: {key}: expected {_type_name(tp)}, got {value!r}")

    origin = get_origin(tp)
    if tp is Any:
        return value
    if origin is Literal:
        if value not in get_args(tp):
            fail()
        return value
    if origin in (typing.Union, types.UnionType):
        args = get_args(tp)
        if float in args and isinstance(value, float) and not math.isfinite(value):
            raise ConfigError(f"{source}: {key}: expected a finite number, got {value!r}")
        if value is None:
            if type(None) in args:
                return None
            fail()
        real = [a for a in args if a is not type(None)]
        if len(real) == 1:  # "X or null": X's own error names the inner key
            return _convert(value, real[0], key, source)
        for a in args:
            if a is type(None):
                continue
            try:
                return _convert(value, a, key, source)
            except ConfigError:
                continue
        fail()
    if dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        if not isinstance(value, dict):
            fail()
        return from_dict(tp, value, source=source, prefix=f"{key}.")
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            fail()
        args = get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{key}[{i}]", source) for i, v in enumerate(value))
        if len(value) != len(args):
            fail()
        return tuple(_convert(v, a, f"{key}[{i}]", source) for i, (v, a) in enumerate(zip(value, args)))
    if origin is dict:
        if not isinstance(value, dict):
            fail()
        kt, vt = get_args(tp)
        return {
            _convert(k, kt, key, source): _convert(v, vt, f"{key}.{k}", source) for k, v in value.items()
        }
    if tp is bool:
        if not isinstance(value, bool):
            fail()
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            fail()
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            fail()
        if not math.isfinite(value):  # NaN and inf are refused everywhere, naming the key
            raise ConfigError(f"{source}: {key}: expected a finite number, got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            fail()
        return value
    if isinstance(tp, type):
        if not isinstance(value, tp):
            fail()
        return value
    return value


def from_dict(cls: type[T], data: dict, *, source: str = "<config>", prefix: str = "") -> T:
    """Build the frozen dataclass ``cls`` from ``data``; missing keys take their defaults."""
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: {prefix.rstrip('.') or 'top level'}: expected a mapping, got {data!r}")
    hints = get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = [k for k in data if k not in fields]
    if unknown:
        raise ConfigError(
            f"{source}: unknown key {prefix + str(unknown[0])!r} in {cls.__name__}; "
            f"expected one of: {', '.join(sorted(fields))}"
        )
    kwargs = {k: _convert(v, hints[k], f"{prefix}{k}", source) for k, v in data.items()}
    try:
        return cls(**kwargs)
    except FieldError as e:
        got = "" if e.got is dataclasses.MISSING else f", got {e.got!r}"
        raise ConfigError(f"{source}: {prefix}{e.key}: expected {e.expected}{got}") from None
    except TypeError as e:  # a required field without default was not given
        raise ConfigError(f"{source}: {prefix.rstrip('.') or cls.__name__}: {e}") from None


def to_dict(obj: Any) -> Any:
    """Plain (YAML/JSON-ready) form of a config dataclass: tuples become lists."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [to_dict(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_dict(v) for k, v in obj.items()}
    if isinstance(obj, Path):
        return str(obj)
    return obj


def load_yaml(path: str | Path) -> dict:
    """Read a YAML mapping; one-line errors for a missing file or bad YAML."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such config file")
    try:
        data = yaml.safe_load(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError as e:
        raise ConfigError(f"{path}: not a YAML text file (not UTF-8 at byte {e.start})") from None
    except OSError as e:
        raise ConfigError(f"{path}: cannot read ({e.strerror})") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        problem = " ".join(str(getattr(e, "problem", None) or e).split())
        raise ConfigError(f"{path}: not valid YAML{where}: {problem}") from None
    except RecursionError:
        raise ConfigError(f"{path}: not valid YAML: nested too deeply") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a YAML mapping at the top level, got {type(data).__name__}")
    return data


def _deep_update(base: dict, extra: dict) -> dict:
    out = dict(base)
    for k, v in extra.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _deep_update(out[k], v)
        else:
            out[k] = v
    return out


def _set_dotted(d: dict, dotted: str, value: Any) -> None:
    parts = dotted.split(".")
    for p in parts[:-1]:
        d = d.setdefault(p, {})
    d[parts[-1]] = value


def resolve(
    cls: type[T],
    config_file: str | Path | None = None,
    overrides: dict[str, Any] | None = None,
    base: T | None = None,
) -> T:
    """defaults (or ``base``) < ``config_file`` < ``overrides`` (dotted keys; None = not given)."""
    data = to_dict(base if base is not None else cls())
    if config_file is not None:
        file_data = load_yaml(config_file)
        from_dict(cls, _deep_update(data, file_data), source=str(config_file))  # name the file
        data = _deep_update(data, file_data)
    if overrides:
        given = {k: v for k, v in overrides.items() if v is not None}
        for k, v in given.items():
            _set_dotted(data, k, to_dict(v))
        return from_dict(cls, data, source="command line")
    return from_dict(cls, data, source=str(config_file) if config_file else "<defaults>")


def replace(obj: T, **changes: Any) -> T:
    """``dataclasses.replace`` that reports bad values as ConfigError."""
    try:
        return dataclasses.replace(obj, **changes)
    except FieldError as e:
        raise ConfigError(f"{type(obj).__name__}.{e.key}: expected {e.expected}") from None


def write_config(cfg: Any, path: str | Path) -> Path:
    """Write the resolved config as YAML beside a stage's outputs (atomically)."""
    from .formats.atomic import atomic_write_text

    return atomic_write_text(path, yaml.safe_dump(to_dict(cfg), sort_keys=False))
