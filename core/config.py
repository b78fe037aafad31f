"""Typed TOML configs: frozen dataclasses whose fields carry their own checks.

A field's type says what it takes and its annotation says what range: ::

    hidden_units: Annotated[int, Range(gt=0)] = 8
    architecture: Literal["modular", "full"] = "modular"

``merge`` applies a TOML table to such a dataclass, refusing an unknown key, a wrong type, a
value out of range or not among the choices with one line naming the key (``ConfigError``), so
a check lives beside its field and goes wherever the field goes.  ``to_toml`` writes a config
back; reading that text gives the same config.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from . import inputs
from .errors import GroundingError


class ConfigError(GroundingError):
    """A config file or override that cannot be used; one line naming the key."""


@dataclass(frozen=True)
class Range:
    """Bounds on a number field: ``Annotated[float, Range(ge=0, le=1)]``."""

    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None

    def check(self, key: str, value: Any) -> None:
        low_ok = ((self.gt is None or value > self.gt) and (self.ge is None or value >= self.ge))
        high_ok = ((self.lt is None or value < self.lt) and (self.le is None or value <= self.le))
        if not (low_ok and high_ok):
            raise ConfigError(f"{key} must be {self.text()}, got {value!r}")

    def text(self) -> str:
        low = ("(", self.gt) if self.gt is not None else ("[", self.ge)
        high = (")", self.lt) if self.lt is not None else ("]", self.le)
        if low[1] is not None and high[1] is not None:
            return f"in {low[0]}{_bound(low[1])}, {_bound(high[1])}{high[0]}"
        if low[1] is not None:
            return f"{'>' if low[0] == '(' else '>='} {_bound(low[1])}"
        return f"{'<' if high[0] == ')' else '<='} {_bound(high[1])}"


def _bound(value: float) -> str:
    """A bound as written: an integer whole (65535, not 65535.0 or 6.5535e+04)."""
    return str(value) if isinstance(value, int) else f"{value:g}"


@dataclass(frozen=True)
class OneOf:
    """The choices of a field typed ``str`` (``Literal`` says the same in the type itself)."""

    choices: tuple[str, ...]

    def check(self, key: str, value: Any) -> None:
        _choose(key, value, self.choices)


def _choose(key: str, value: Any, choices: tuple) -> None:
    if value not in choices:
        raise ConfigError(f"{key} must be one of {', '.join(map(str, choices))}, "
                          f"got {value!r}")


def check_value(key: str, value: Any, typ: Any, checks: tuple = ()) -> Any:
    """``value`` (from TOML) as a value of type ``typ``, or a ConfigError naming ``key``."""
    if typing.get_origin(typ) is typing.Annotated:
        typ, *more = typing.get_args(typ)
        checks = (*more, *checks)
    origin = typing.get_origin(typ)
    if origin is typing.Literal:
        _choose(key, value, typing.get_args(typ))
    elif origin is tuple:
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{key} must be a list, got {value!r}")
        args = typing.get_args(typ)
        if len(value) != len(args):
            raise ConfigError(f"{key} must have {len(args)} elements, got {len(value)}")
        value = tuple(check_value(f"{key}[{i}]", v, a)
                      for i, (v, a) in enumerate(zip(value, args, strict=True)))
    elif typ is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key} must be true or false, got {value!r}")
    elif typ is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key} must be an integer, got {value!r}")
    elif typ is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{key} must be a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):  # TOML reads inf and nan; no config value is either
            raise ConfigError(f"{key} must be a finite number, got {value!r}")
    elif typ is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key} must be a string, got {value!r}")
    for check in checks:
        if hasattr(check, "check"):
            check.check(key, value)
    return value


def merge(obj: Any, data: dict[str, Any], prefix: str = "") -> Any:
    """A copy of dataclass ``obj`` with the values of ``data`` (nested tables) applied."""
    cls = type(obj)
    hints = typing.get_type_hints(cls, include_extras=True)
    names = {f.name for f in dataclasses.fields(obj)}
    changes = {}
    for k, v in data.items():
        key = f"{prefix}{k}"
        if k not in names:
            near = [n for n in names if n.startswith(k[:3])]
            hint = f" (did you mean {', '.join(sorted(near))}?)" if near else ""
            raise ConfigError(f"unknown config key {key}{hint}")
        current = getattr(obj, k)
        if dataclasses.is_dataclass(current):
            if not isinstance(v, dict):
                raise ConfigError(f"{key} must be a table")
            changes[k] = merge(current, v, f"{key}.")
        else:
            changes[k] = check_value(key, v, hints[k])
    try:
        return dataclasses.replace(obj, **changes)
    except ValueError as e:  # a dataclass's own __post_init__ check, if it has one
        raise ConfigError(str(e)) from None


def read_toml(path: str | Path) -> dict[str, Any]:
    try:
        return tomllib.loads(inputs.read_text(path, "config"))
    except inputs.InputError as e:
        raise ConfigError(str(e)) from None
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"config {path} is not valid TOML: {e}") from None


def toml_value(raw: str) -> Any:
    """A command-line value read as TOML (``0.5``, ``true``, ``[1, 2]``); a bare word is a
    string."""
    try:
        return tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        return raw


def nested(key: str, value: Any) -> dict[str, Any]:
    """``("a.b", 1)`` -> ``{"a": {"b": 1}}``."""
    out: dict[str, Any] = {}
    node = out
    parts = key.strip().split(".")
    for part in parts[:-1]:
        node = node.setdefault(part, {})
    node[parts[-1]] = value
    return out


def parse_override(text: str) -> dict[str, Any]:
    """``curriculum.transfer=sequential`` as a nested dict, the value read as TOML."""
    if "=" not in text:
        raise ConfigError(f"override {text!r} must look like KEY=VALUE")
    key, raw = text.split("=", 1)
    return nested(key, toml_value(raw))


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """Every ``--set KEY=VALUE`` of a command line as one nested override table."""
    overrides: dict[str, Any] = {}
    for item in items:
        deep_update(overrides, parse_override(item))
    return overrides


def deep_update(into: dict, new: dict) -> dict:
    """Merge nested override tables (``--set a.b=1 --set a.c=2``) into one."""
    for k, v in new.items():
        if isinstance(v, dict) and isinstance(into.get(k), dict):
            deep_update(into[k], v)
        else:
            into[k] = v
    return into


def to_dict(config: Any) -> dict[str, Any]:
    """A config as plain TOML-ready data (tuples as lists)."""

    def fix(x):
        if isinstance(x, dict):
            return {k: fix(v) for k, v in x.items()}
        if isinstance(x, tuple):
            return list(x)
        return x

    return fix(dataclasses.asdict(config))


def to_toml(config: Any) -> str:
    """A config as TOML: top-level values first, then one table per nested dataclass."""
    d = to_dict(config)
    lines: list[str] = []
    tables: list[tuple[str, dict]] = []
    for k, v in d.items():
        if isinstance(v, dict):
            tables.append((k, v))
        else:
            lines.append(f"{k} = {_toml_text(v)}")
    for name, table in tables:
        lines.append(f"\n[{name}]")
        lines += [f"{k} = {_toml_text(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def _toml_text(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_text(x) for x in v) + "]"
    return repr(v)
