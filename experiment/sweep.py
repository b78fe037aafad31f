"""Sweeps: a grid of configurations x seeds, each task one replication, on a local process pool
or on a Ray cluster.

Tasks and seeds.  The grid is the product of the ``--grid KEY=V1,V2,...`` value lists (in the
order given); each combination is a config (defaults, preset, file, ``--set``, then the grid
values).  Task (combination, s) for s = 0..N-1 is *replication s* of that combination's config:
the runner's ``replicate`` with index s, so its seed is ``SeedSequence([config.seed, s])`` and
it is exactly replication s of ``grounding run --replications N`` with that config (same step
bytes).  A task is a pure function of its ``Job``: whichever engine runs it, and in whatever
order, its results and its log are the same.

The sweep folder::

    DIR/sweep.json          what was asked (grid, seeds, tasks), engine, command, status
    DIR/<combination>/      a run folder of that combination: config.toml (replications = N),
                            manifest.json, summary.json, rep-XXX.mcap and rep-XXX.json for each
                            seed s, checkpoints/ (``grounding analyze`` reads it as a run)
    DIR/results.parquet     one row per task  } written by grounding.analysis.sweep_table
    DIR/report.html, .md    mean ± sd, success  } from the tasks' json files

``<combination>`` is ``key=value,...``, e.g. ``network.architecture=full,imitation.alpha=0.4``.

Resume.  A second call with the same ``--out`` skips every finished task (its rep-XXX.json
parses, says completed, has no error and the expected seed) and runs the rest; a sweep started
with other options (grid, seeds, --log, config), or a combination folder whose config.toml
differs from the combination's config, is refused before anything runs, with the differences
listed (experiment/resume.py), so results of two experiments never mix.  Failures.  A task
that raises, or whose worker process dies, is recorded as failed with its combination and
error (rep-XXX.json has ``error``, and ``traceback`` for a bug); the other tasks go on.
Bad input (an unknown or repeated grid key, an empty value list, a bad value, an unusable
folder, an unreachable Ray address) raises a GroundingError (``SweepError``, ``ConfigError``,
``EngineError``) with one line before any folder is made or task started.

Engines (experiment/engines.py).  ``local``: the process pool of `grounding run`, ``jobs``
workers (the config's ``run.jobs``; 0: all cores).  ``ray``: joins a running cluster at
``address``, or starts a local Ray instance with ``jobs`` CPUs and stops it at the end (one
already initialised in this process is used as it is and left running).  On a multi-machine
cluster every node needs this package installed and ``DIR`` on a shared file system (the
workers write the logs; the driver writes each task's json again from the returned result).
"""


from __future__ import annotations

import copy
import itertools
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from grounding.config.experiment import ExperimentConfig, load_config, to_toml
from grounding.core import files, lock, runfolder
from grounding.core.config import ConfigError, deep_update, nested
from grounding.core.errors import GroundingError
from grounding.core.names import ENGINES
from grounding.core.runfolder import RunFolder
from grounding.core.signals import sigint_deferred
from grounding.learner.curriculum import load_lexicon
from grounding.learner.lexicon import Lexicon
from grounding.learner.replication import replication_seed

from . import engines
from .grid import SweepError, combination_name, format_value, parse_grid, resolved
from .resume import grid_json, is_resume
from .runner import Job, config_facts, replicate


# ---------------------------------------------------------------------- the plan
@dataclass(frozen=True)
class Combination:
    name: str  # its folder
    values: dict[str, Any]  # grid key -> resolved value
    config: ExperimentConfig  # replications = the sweep's seeds
    lexicon_toml: str


@dataclass(frozen=True)
class Task:
    combination: Combination
    seed: int  # s = the replication index in the combination

    @property
    def label(self) -> str:
        return f"{self.combination.name} seed {self.seed}"

    def folder(self, out: Path) -> RunFolder:
        return RunFolder(out / self.combination.name)

    def result_path(self, out: Path) -> Path:
        return self.folder(out).result(self.seed)

    def job(self, out: Path, run_id: str = "") -> Job:
        c = self.combination
        return Job(c.config, c.lexicon_toml, self.seed, str(out / c.name), c.config.run.log,
                   run_id=run_id)


@dataclass
class SweepPlan:
    out: Path  # absolute
    grid: dict[str, list[Any]]  # key -> resolved values
    seeds: int
    base: ExperimentConfig
    combinations: list[Combination]
    resume: bool  # out is an existing sweep folder
    run_ids: dict[str, str] = field(default_factory=dict)  # combination -> its folder's id

    @property
    def tasks(self) -> list[Task]:
        return [Task(c, s) for c in self.combinations for s in range(self.seeds)]


def plan_sweep(grid: dict[str, list[Any]] | list[str], out: str | Path,
               seeds: int | None = None, config_path: str | Path | None = None,
               preset: str | None = None, overrides: dict[str, Any] | None = None) -> SweepPlan:
    """Every combination resolved and checked, the folder checked; nothing written."""
    if not isinstance(grid, dict):
        grid = parse_grid(grid)
    overrides = overrides or {}
    base = load_config(config_path, preset, overrides)
    n = base.replications if seeds is None else seeds
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise SweepError(f"--seeds must be >= 1, got {n!r}")
    # each value alone first, so a bad value is named by its key
    resolved_grid: dict[str, list[Any]] = {}
    for key, values in grid.items():
        seen = []
        for v in values:
            try:
                cfg = load_config(config_path, preset,
                                  deep_update(copy.deepcopy(overrides), nested(key, v)))
                r = resolved(cfg, key)
            except ConfigError as e:
                raise SweepError(f"--grid {key}: {e}") from None
            except (KeyError, TypeError):
                raise SweepError(f"--grid {key}: not a config value") from None
            if r in seen:
                raise SweepError(f"--grid {key} lists {format_value(r)} twice")
            seen.append(r)
        resolved_grid[key] = seen
    lexicons: dict[tuple[str, int], Lexicon] = {}
    combinations, names = [], set()
    for combo in itertools.product(*resolved_grid.values()):
        values = dict(zip(resolved_grid, combo, strict=True))
        ov = copy.deepcopy(overrides)
        for k, v in values.items():
            deep_update(ov, nested(k, list(v) if isinstance(v, tuple) else v))
        ov["replications"] = n
        name = combination_name(values)
        try:
            cfg = load_config(config_path, preset, ov)
            lex_key = (cfg.lexicon, cfg.network.input_units)  # what load_lexicon checks
            if lex_key not in lexicons:
                lexicons[lex_key] = load_lexicon(cfg)
        except GroundingError as e:  # a bad config or lexicon: this combination cannot run
            raise SweepError(f"combination {name}: {e}") from None
        if name in names:  # two values that print alike
            name = f"{name}-{len(names)}"
        names.add(name)
        combinations.append(Combination(name, values, cfg, lexicons[lex_key].to_toml()))
    plan = SweepPlan(Path(out).absolute(), resolved_grid, n, base, combinations, False)
    plan.resume = is_resume(plan.out, plan)
    return plan


def finished(task: Task, out: Path) -> bool:
    """The task's result json is there and complete: a second call skips the task."""
    r = runfolder.read_result(task.result_path(out))
    c = task.combination
    return (r is not None and r.get("completed") is True and not r.get("error")
            and r.get("index") == task.seed
            and r.get("seed") == replication_seed(c.config.seed, task.seed))


# ---------------------------------------------------------------------- the sweep
@dataclass
class TaskOutcome:
    task: Task
    status: str  # complete, failed, interrupted, skipped (finished before), not run
    error: str = ""


@dataclass
class SweepOutcome:
    out: Path
    status: str  # complete, failed, interrupted
    tasks: list[TaskOutcome]
    elapsed_s: float
    errors: list[str] = field(default_factory=list)  # "<combination> seed s: <error>"

    @property
    def ran(self) -> int:
        return sum(t.status not in ("skipped", "not run") for t in self.tasks)

    @property
    def skipped(self) -> int:
        return sum(t.status == "skipped" for t in self.tasks)


def run_sweep(plan: SweepPlan, engine: str = "local", address: str | None = None,
              show_progress: bool = True, command: str = "") -> SweepOutcome:
    """Run the plan's unfinished tasks, on ``plan.base.run.jobs`` workers, each logging what
    ``plan.base.run.log`` says; the table is ``analysis.sweep_table``'s job."""
    if engine not in ENGINES:
        raise SweepError(f"--engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    if address and engine != "ray":
        raise SweepError("--address is for --engine ray")

    def unfinished(tasks: list[Task]) -> list[Task]:
        return [t for t in tasks if not finished(t, plan.out)] if plan.resume else tasks

    jobs = plan.base.run.jobs
    # Ray first (an address that does not answer, a Ray that does not start: nothing made),
    # if the folder as planned has tasks left; they are counted again under the lock
    started_ray = engines.connect_ray(address, jobs) if engine == "ray" and \
        unfinished(plan.tasks) else False
    try:
        if not plan.out.exists():
            files.make_folder(plan.out, "sweep folder")
        with lock.folder_lock(plan.out, "sweep"):  # one writer: this process and its workers
            plan.resume = is_resume(plan.out, plan)  # as the folder is now, under the lock
            tasks = plan.tasks
            return _run(plan, tasks, unfinished(tasks), engine, address, show_progress,
                        command)
    finally:
        if started_ray:
            engines.ray_module().shutdown()


def _run(plan: SweepPlan, tasks: list[Task], todo: list[Task], engine: str,
         address: str | None, show_progress: bool, command: str) -> SweepOutcome:
    from tqdm import tqdm

    out, opts = plan.out, plan.base.run
    meta = _sweep_meta(plan, engine, address, command)
    # a new sweep claims its folder with the first sweep.json, which must not exist yet
    runfolder.write_json(out / runfolder.SWEEP, meta, replace=plan.resume)
    for c in plan.combinations:
        folder = RunFolder(out / c.name)
        if not folder.path.exists():
            files.make_folder(folder.path, "run")
        if not folder.config.exists():  # a resumed one keeps its own (checked the same)
            runfolder.write_text(folder.config, to_toml(c.config))
        plan.run_ids[c.name] = _own_run_id(folder)
    todo_set = {id(t) for t in todo}
    outcomes = {id(t): TaskOutcome(t, "not run" if id(t) in todo_set else "skipped")
                for t in tasks}
    _update_folders(plan, outcomes, command)
    workers = min(len(todo), opts.jobs or os.cpu_count() or 1) or 1
    where = (f"Ray ({address})" if address else "a local Ray instance") if engine == "ray" \
        else f"{workers} process{'es' if workers > 1 else ''}"
    bar = tqdm(total=len(tasks), initial=len(tasks) - len(todo), unit="task", file=sys.stderr,
               disable=not show_progress, smoothing=0.0,
               desc=f"sweep: {len(plan.combinations)} combination"
                    f"{'s' if len(plan.combinations) > 1 else ''} x {plan.seeds} seed"
                    f"{'s' if plan.seeds > 1 else ''} on {where}")
    failed = 0
    engine_error = ""

    def on_result(task: Task, job: Job, result: dict) -> None:
        nonlocal failed
        runfolder.write_result(task.result_path(out), result, replace=True)
        error = result.get("error", "")
        status = "failed" if error else "complete" if result.get("completed") else "interrupted"
        outcomes[id(task)] = TaskOutcome(task, status, error)
        if error:
            failed += 1
            bar.set_postfix(failed=failed)
        bar.update(1)

    items = [(t, t.job(out, plan.run_ids[t.combination.name])) for t in todo]
    started = time.perf_counter()
    try:
        try:
            if not items:
                completed = True
            elif engine == "ray":
                completed = engines.run_ray(items, opts.jobs if address else 0, on_result,
                                            replicate)
            else:
                completed = engines.run_local(items, workers, on_result, replicate,
                                              notice=lambda text: bar.write(text, sys.stderr))
        finally:
            bar.close()
    except KeyboardInterrupt:  # what finished is kept; the folders say interrupted
        completed = False
    except engines.EngineError as e:  # Ray went away mid-sweep: what finished is kept
        completed, engine_error = False, str(e)
    elapsed = time.perf_counter() - started

    results = [outcomes[id(t)] for t in tasks]
    errors = [f"{o.task.label}: {o.error}" for o in results if o.status == "failed"]
    if engine_error:
        errors.append(f"{engine_error} (the same command runs them)")
    if errors:
        status = "failed"
    elif not completed or any(o.status in ("interrupted", "not run") for o in results):
        status = "interrupted"
    else:
        status = "complete"
    meta.update(status=status, elapsed_s=round(elapsed, 2), ran=len(todo),
                skipped=len(tasks) - len(todo),
                failed=[{"combination": o.task.combination.name, "seed": o.task.seed,
                         "error": o.error} for o in results if o.status == "failed"])
    with sigint_deferred():  # the folders' last word is written whole
        _update_folders(plan, outcomes, command, final=True)
        runfolder.write_json(out / runfolder.SWEEP, meta, replace=True)
    return SweepOutcome(out, status, results, elapsed, errors)


def _jsonable(values: dict[str, Any]) -> dict[str, Any]:
    return {k: list(v) if isinstance(v, tuple) else v for k, v in values.items()}


def _sweep_meta(plan: SweepPlan, engine: str, address: str | None, command: str) -> dict:
    log_level = plan.base.run.log
    return {
        "format": runfolder.SWEEP_FORMAT, "format_version": runfolder.SWEEP_FORMAT_VERSION,
        "grid": grid_json(plan.grid),
        "seeds": plan.seeds, "seed_rule": "task (combination, s) is replication s of the "
                                          "combination: seed SeedSequence([config.seed, s])",
        "combinations": [{"name": c.name, "values": _jsonable(c.values)}
                         for c in plan.combinations],
        "tasks": [{"combination": t.combination.name, "seed": t.seed,
                   "result": f"{t.combination.name}/{runfolder.result_name(t.seed)}",
                   "log": f"{t.combination.name}/{runfolder.log_name(t.seed)}"
                   if log_level != "off" else ""} for t in plan.tasks],
        "base_config": to_toml(plan.base), "engine": engine, "address": address or "",
        "log_level": log_level, "status": "running", "command": command,
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "versions": runfolder.versions(),
    }


def _own_run_id(folder: RunFolder) -> str:
    """A combination folder's id: the one its manifest has (a resumed sweep keeps it), or a
    new one."""
    try:
        manifest = runfolder.read_manifest(folder.path)
    except runfolder.RunFolderError:  # rewritten below, whole
        manifest = None
    return str((manifest or {}).get("run_id") or runfolder.new_run_id())


def _update_folders(plan: SweepPlan, outcomes: dict, command: str, final: bool = False) -> None:
    """Each combination folder: a run manifest and summary.json, as `grounding run` leaves;
    ``final``: the sweep is over, so a task not run makes its folder interrupted, not running."""
    by_combo: dict[str, list[TaskOutcome]] = {}
    for o in outcomes.values():
        by_combo.setdefault(o.task.combination.name, []).append(o)
    for c in plan.combinations:
        folder = RunFolder(plan.out / c.name)
        mine = sorted(by_combo.get(c.name, []), key=lambda o: o.task.seed)
        results = [r for o in mine if (r := runfolder.read_result(o.task.result_path(plan.out)))]
        done = [r for r in results if r.get("completed") and not r.get("error")]
        states = {o.status for o in mine}
        status = ("failed" if "failed" in states else "complete"
                  if len(done) == plan.seeds else "running" if "not run" in states and not final
                  else "interrupted")
        runfolder.write_json(folder.manifest, runfolder.manifest(
            replications=plan.seeds, seed=c.config.seed, log_level=c.config.run.log,
            status=status, command=command, sweep="..", run_id=plan.run_ids[c.name]),
            replace=True)
        summary = runfolder.summary(
            results, Lexicon.from_toml(c.lexicon_toml).by_unit(), asked=plan.seeds,
            status=status, run_seed=c.config.seed, grid=_jsonable(c.values),
            **config_facts(c.config))
        runfolder.write_json(folder.summary, summary, replace=True)
