"""Whether a sweep's ``--out`` is a new sweep or one to resume, and whether it may be resumed.

A sweep resumes only what it was started as: the same grid, seeds, log level and config
(how it is run, ``--jobs`` or the engine, may change: a task's results do not depend on it).
Anything else would mix results of two experiments in one folder, or (another ``--log``)
rewrite manifests that name logs that do not exist, so it is refused before anything runs,
with every difference listed.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from grounding.config.experiment import ExperimentConfig, RunConfig, config_from_toml, load_config
from grounding.core import runfolder, shapes
from grounding.core.config import ConfigError, to_dict
from grounding.core.lock import LOCK_NAME
from grounding.core.runfolder import RunFolder

from .grid import SweepError, format_value


def science(config: ExperimentConfig) -> ExperimentConfig:
    """What a combination's results depend on: not its replications, not how it was run."""
    return dataclasses.replace(config, replications=1, run=RunConfig())


def grid_json(grid: dict[str, list[Any]]) -> dict[str, list[Any]]:
    """The grid as sweep.json holds it (tuples as lists)."""
    return {k: [list(v) if isinstance(v, tuple) else v for v in vs] for k, vs in grid.items()}


def is_resume(out: Path, plan) -> bool:
    """True if ``out`` holds this sweep, started earlier; False if it is free (absent or an
    empty folder); SweepError if it holds anything else, or this sweep with other options."""
    if out.exists() and not out.is_dir():
        raise SweepError(f"{out} exists and is not a folder")
    if not out.exists() or not any(p.name != LOCK_NAME for p in out.iterdir()):
        return False  # the lock file is the one a sweep starting now has just taken
    sweep_file = out / runfolder.SWEEP
    if not sweep_file.exists():
        raise SweepError(f"{out} exists and is not a sweep folder (no {runfolder.SWEEP}); a "
                         "folder is never overwritten (choose another --out)")
    try:
        meta = runfolder.read_json(sweep_file, shapes.SWEEP)
    except runfolder.RunFolderError as e:
        raise SweepError(f"cannot resume the sweep: {e}") from None
    if (meta["format"] != runfolder.SWEEP_FORMAT
            or meta["format_version"] != runfolder.SWEEP_FORMAT_VERSION):
        raise SweepError(f"{sweep_file}: not a {runfolder.SWEEP_FORMAT} "
                         f"v{runfolder.SWEEP_FORMAT_VERSION} folder")
    differences = _differences(meta, plan, sweep_file)
    if differences:
        raise SweepError(f"{out} is a sweep started with other options or another config, "
                         f"and a sweep resumes only as it was started: {'; '.join(differences)}"
                         " (choose another --out, or give the options it was started with)")
    for c in plan.combinations:
        cfg_file = RunFolder(out / c.name).config
        if not cfg_file.exists():
            continue
        try:
            old = load_config(cfg_file)
        except ConfigError as e:
            raise SweepError(f"{cfg_file}: {e}") from None
        if science(old) != science(c.config):
            raise SweepError(f"{out / c.name} was run with another config; a sweep never mixes "
                             "configs (choose another --out, or the same --config/--set)")
    return True


def _differences(meta: dict, plan, where: Path) -> list[str]:
    """Each option of ``plan`` that differs from what sweep.json says it was started with."""
    out = []
    if meta["log_level"] != plan.base.run.log:
        out.append(f"--log {plan.base.run.log} (it was started with {meta['log_level']})")
    if meta["seeds"] != plan.seeds:
        out.append(f"--seeds {plan.seeds} (it was started with {meta['seeds']})")
    old_grid, new_grid = meta["grid"], grid_json(plan.grid)
    for key in dict.fromkeys([*old_grid, *new_grid]):
        old, new = old_grid.get(key), new_grid.get(key)
        if old != new:
            out.append(f"--grid {key}={_values(new)} (it was started with {_values(old)})")
    try:
        base = config_from_toml(meta["base_config"])
    except ConfigError as e:
        raise SweepError(f"{where}: its base_config: {e}") from None
    was, now = _flat(to_dict(science(base))), _flat(to_dict(science(plan.base)))
    for key in dict.fromkeys([*was, *now]):
        if was.get(key) != now.get(key):
            out.append(f"{key} = {format_value(now.get(key))} (it was started with "
                       f"{format_value(was.get(key))})")
    return out


def _values(values: list | None) -> str:
    return "(none)" if values is None else ",".join(format_value(v) for v in values)


def _flat(table: dict, prefix: str = "") -> dict[str, Any]:
    flat: dict[str, Any] = {}
    for k, v in table.items():
        if isinstance(v, dict):
            flat.update(_flat(v, f"{prefix}{k}."))
        else:
            flat[f"{prefix}{k}"] = v
    return flat
