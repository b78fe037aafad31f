"""The shape of JSON that the project reads back (manifest, summary, results, sweep state),
checked before it is used: a file edited by hand or damaged then fails in one line naming the
file and the key, instead of deep inside the code that trusted it.

A shape is written as the data it describes:

- a type (``str``, ``int``, ``float``, ``bool``, ``dict``, ``list``): a value of that type
  (``float`` takes an integer too; neither number takes ``true``);
- ``{"key": shape, "key?": shape}``: an object with those keys (``?``: may be absent); other
  keys are allowed, so a newer writer's additions do not break an older reader;
- ``{str: shape}``: an object of any keys, each value of that shape;
- ``[shape]``: a list of values of that shape;
- a tuple of shapes: any one of them.
"""

from __future__ import annotations

from typing import Any

_NAMES = {str: "a string", int: "an integer", float: "a number", bool: "true or false",
          dict: "an object", list: "a list", type(None): "null"}


def shape_error(data: Any, shape: Any, where: str = "") -> str | None:
    """What is wrong with ``data`` for ``shape`` (``"levels.BG.final_rms must be an object,
    got 3"``), or None."""
    if isinstance(shape, tuple):
        errors = [shape_error(data, s, where) for s in shape]
        return None if None in errors else errors[0]
    if isinstance(shape, type):
        ok = (isinstance(data, shape) and not (shape in (int, float) and isinstance(data, bool))
              or shape is float and isinstance(data, int) and not isinstance(data, bool))
        return None if ok else _wrong(where, _NAMES.get(shape, shape.__name__), data)
    if isinstance(shape, list):
        if not isinstance(data, list):
            return _wrong(where, "a list", data)
        for i, item in enumerate(data):
            if (e := shape_error(item, shape[0], f"{where}[{i}]")) is not None:
                return e
        return None
    if not isinstance(data, dict):
        return _wrong(where, "an object", data)
    if str in shape:
        for key, value in data.items():
            if (e := shape_error(value, shape[str], _join(where, key))) is not None:
                return e
        return None
    for key, sub in shape.items():
        name = key.removesuffix("?")
        if name not in data:
            if key.endswith("?"):
                continue
            return f"{_join(where, name)} is missing"
        if (e := shape_error(data[name], sub, _join(where, name))) is not None:
            return e
    return None


def _join(where: str, key: str) -> str:
    return f"{where}.{key}" if where else str(key)


def _wrong(where: str, expected: str, got: Any) -> str:
    text = repr(got)
    if len(text) > 40:
        text = text[:37] + "..."
    return f"{where or 'the file'} must be {expected}, got {text}"


# ---------------------------------------------------------------------- the project's files
MEAN_SD = {"mean": float, "sd": float}
LEVEL_ERRORS = {str: {"final_rms": float, "average_rms": float}}
RESULT = {"index": int, "seed": int, "completed": bool, "steps": int,
          "words": {str: {"level": str, "final_rms": float, "average_rms": float,
                          "success": bool, "final_joint_errors?": [float]}},
          "levels": LEVEL_ERRORS, "stopped_at?": str, "error?": str, "physics_steps?": int}
MANIFEST = {"format": str, "format_version": int, "replications?": int, "seed?": int,
            "log_level?": str, "logs": [str], "status": str, "run_id?": str}
SUMMARY = {"levels": {str: {"final_rms": MEAN_SD, "average_rms": MEAN_SD}},
           "words": {str: {"level": str, "final_rms": float, "average_rms": float,
                           "success_rate": float}},
           "status": str, "replications_completed?": int, "replications_asked?": int,
           "replications?": [dict]}
SWEEP = {"format": str, "format_version": int, "grid": {str: list}, "seeds": int,
         "combinations": [{"name": str, "values": dict}],
         "tasks": [{"combination": str, "seed": int, "result": str, "log": str}],
         "base_config": str, "log_level": str, "status": str}
