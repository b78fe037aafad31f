"""A sweep's grid: ``--grid KEY=V1,V2,...`` lists, read as TOML, and the folder name of each
combination of their values (``key=value,...``, e.g. ``network.architecture=full``)."""

from __future__ import annotations

import hashlib
import re
from collections.abc import Iterable
from typing import Any

from grounding.config.experiment import ExperimentConfig
from grounding.core.config import to_dict, toml_value
from grounding.core.errors import GroundingError

NOT_GRID_KEYS = {"replications": "the seeds of a sweep are --seeds N, not a grid key"}
_UNSAFE = re.compile(r"[^A-Za-z0-9._=,+\-\[\]]")


class SweepError(GroundingError):
    """A sweep that cannot start (bad grid, folder or combination); one line saying why."""


def split_values(raw: str) -> list[str]:
    """``0.4,0.5,[1,2],"a,b"`` -> the four values: commas inside brackets or quotes stay."""
    out, cur, depth, quote = [], [], 0, ""
    for ch in raw:
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            out.append("".join(cur))
            cur = []
            continue
        cur.append(ch)
    out.append("".join(cur))
    return [v.strip() for v in out]


def parse_grid(items: Iterable[str]) -> dict[str, list[Any]]:
    """``["a.b=1,2", "c.d=x,y"]`` -> ``{"a.b": [1, 2], "c.d": ["x", "y"]}`` (order kept)."""
    grid: dict[str, list[Any]] = {}
    for item in items:
        if "=" not in item:
            raise SweepError(f"--grid {item!r} must look like KEY=V1,V2,...")
        key, raw = (s.strip() for s in item.split("=", 1))
        if not key:
            raise SweepError(f"--grid {item!r} has no key (KEY=V1,V2,...)")
        if key in grid:
            raise SweepError(f"--grid {key} is given twice; list all its values in one --grid")
        if key in NOT_GRID_KEYS:
            raise SweepError(f"--grid {key}: {NOT_GRID_KEYS[key]}")
        raws = split_values(raw) if raw.strip() else []
        if not raws:
            raise SweepError(f"--grid {key} has an empty value list (KEY=V1,V2,...)")
        if any(not r for r in raws):
            raise SweepError(f"--grid {key}={raw}: empty value in the list")
        grid[key] = [toml_value(r) for r in raws]
    if not grid:
        raise SweepError("a sweep needs at least one --grid KEY=V1,V2,...")
    return grid


def resolved(config: ExperimentConfig, key: str) -> Any:
    """The value of ``a.b`` in a resolved config (so ``1`` for a float field reads ``1.0``)."""
    node: Any = to_dict(config)
    for part in key.split("."):
        node = node[part]
    return node


def format_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list | tuple):
        return "[" + ",".join(format_value(v) for v in value) + "]"
    return str(value)


def combination_name(values: dict[str, Any]) -> str:
    """The folder name of a combination: ``key=value,...``, safe on any file system."""
    name = ",".join(f"{k}={format_value(v)}" for k, v in values.items())
    safe = _UNSAFE.sub("_", name)
    if safe != name or len(safe) > 120:
        digest = hashlib.sha1(name.encode()).hexdigest()[:8]
        safe = f"{safe[:110]}-{digest}" if len(safe) > 120 else f"{safe}-{digest}"
    return safe
