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
    DIR/report.md           mean ± sd, success  } from the tasks' json files

``<combination>`` is ``key=value,...``, e.g. ``network.architecture=full,imitation.alpha=0.4``.

Resume.  A second call with the same ``--out`` skips every finished task (its rep-XXX.json
parses, says completed, has no error and the expected seed) and runs the rest; a combination
folder whose config.toml differs from the combination's config is refused before anything
runs, so results of two configs never mix.  Failures.  A task that raises, or whose worker
process dies, is recorded as failed with its combination and error (rep-XXX.json has
``error`` and ``traceback``); the other tasks go on.  Bad input (an unknown or repeated grid
key, an empty value list, a bad value, an unusable folder, an unreachable Ray address) raises
``SweepError`` or ``ConfigError`` with one line before any folder is made or task started.

Engines.  ``local``: a process pool (spawn) of ``jobs`` workers (default: all cores).
``ray``: ``ray.init(address=ADDR)`` joins a running cluster (checked first with a short TCP
connect, because Ray itself waits minutes for a missing head); without an address a local Ray
instance with ``jobs`` CPUs is started, and stopped at the end.  If Ray is already initialised
in this process it is used as it is and left running.  Ray is the optional extra
``grounding-transfer[ray]``, imported only here.  On a multi-machine cluster every node needs
this package installed and ``DIR`` on a shared file system (the workers write the logs; the
driver writes each task's json again from the returned result).
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import json
import multiprocessing as mp
import os
import re
import socket
import sys
import time
import tomllib
import traceback
from collections import deque
from collections.abc import Callable, Iterable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from grounding.learner.config import (
    ConfigError,
    ExperimentConfig,
    deep_update,
    load_config,
    to_dict,
    to_toml,
)
from grounding.learner.lexicon import Lexicon
from grounding.learner.replication import replication_seed

from .runner import (
    LOG_LEVELS,
    RUN_FORMAT,
    RUN_FORMAT_VERSION,
    Job,
    _init_worker,
    load_lexicon,
    log_name,
    replicate,
    summarise,
    versions,
)

SWEEP_FORMAT = "grounding-sweep"
SWEEP_FORMAT_VERSION = 1
SWEEP_FILE = "sweep.json"
ENGINES = ("local", "ray")
RAY_CONNECT_TIMEOUT_S = 3.0
RAY_EXTRA = "pip install 'grounding-transfer[ray]'"
NOT_GRID_KEYS = {"replications": "the seeds of a sweep are --seeds N, not a grid key"}


class SweepError(ConfigError):
    """A sweep that cannot start (bad grid, folder or engine); one line saying why.

    A ConfigError, so that the CLI shows it as one line of bad input (exit status 2)."""


# ---------------------------------------------------------------------- the grid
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


def _toml_value(raw: str) -> Any:
    """A value read as TOML, like ``parse_override`` (a bare word is a string)."""
    try:
        return tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        return raw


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
        grid[key] = [_toml_value(r) for r in raws]
    if not grid:
        raise SweepError("a sweep needs at least one --grid KEY=V1,V2,...")
    return grid


def nested(key: str, value: Any) -> dict[str, Any]:
    """``("a.b", 1)`` -> ``{"a": {"b": 1}}``."""
    out: dict[str, Any] = {}
    node = out
    parts = key.split(".")
    for part in parts[:-1]:
        node = node.setdefault(part, {})
    node[parts[-1]] = value
    return out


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


_UNSAFE = re.compile(r"[^A-Za-z0-9._=,+\-\[\]]")


def combination_name(values: dict[str, Any]) -> str:
    """The folder name of a combination: ``key=value,...``, safe on any file system."""
    name = ",".join(f"{k}={format_value(v)}" for k, v in values.items())
    safe = _UNSAFE.sub("_", name)
    if safe != name or len(safe) > 120:
        digest = hashlib.sha1(name.encode()).hexdigest()[:8]
        safe = f"{safe[:110]}-{digest}" if len(safe) > 120 else f"{safe}-{digest}"
    return safe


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

    def result_path(self, out: Path) -> Path:
        return out / self.combination.name / f"rep-{self.seed:03d}.json"

    def job(self, out: Path, log_level: str) -> Job:
        c = self.combination
        return Job(c.config, c.lexicon_toml, self.seed, str(out / c.name), log_level)


@dataclass
class SweepPlan:
    out: Path  # absolute
    grid: dict[str, list[Any]]  # key -> resolved values
    seeds: int
    base: ExperimentConfig
    combinations: list[Combination]
    resume: bool  # out is an existing sweep folder

    @property
    def tasks(self) -> list[Task]:
        return [Task(c, s) for c in self.combinations for s in range(self.seeds)]


def plan_sweep(grid: dict[str, list[Any]] | Iterable[str], out: str | Path,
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
        except ValueError as e:  # ConfigError, LexiconError: this combination cannot run
            raise SweepError(f"combination {name}: {e}") from None
        if name in names:  # two values that print alike
            name = f"{name}-{len(names)}"
        names.add(name)
        combinations.append(Combination(name, values, cfg, lexicons[lex_key].to_toml()))
    path = Path(out).absolute()
    resume = _check_folder(path, combinations)
    return SweepPlan(path, resolved_grid, n, base, combinations, resume)


def _check_folder(out: Path, combinations: list[Combination]) -> bool:
    if out.exists() and not out.is_dir():
        raise SweepError(f"{out} exists and is not a folder")
    if not out.exists() or not any(out.iterdir()):
        return False
    sweep_file = out / SWEEP_FILE
    if not sweep_file.exists():
        raise SweepError(f"{out} exists and is not a sweep folder (no {SWEEP_FILE}); a folder "
                         "is never overwritten (choose another --out)")
    try:
        meta = json.loads(sweep_file.read_text())
    except (OSError, ValueError) as e:
        raise SweepError(f"{sweep_file} cannot be read: {e}") from None
    if meta.get("format") != SWEEP_FORMAT or meta.get("format_version") != SWEEP_FORMAT_VERSION:
        raise SweepError(f"{sweep_file}: not a {SWEEP_FORMAT} v{SWEEP_FORMAT_VERSION} folder")
    for c in combinations:
        cfg_file = out / c.name / "config.toml"
        if not cfg_file.exists():
            continue
        try:
            old = load_config(cfg_file)
        except ConfigError as e:
            raise SweepError(f"{cfg_file}: {e}") from None
        if dataclasses.replace(old, replications=1) != dataclasses.replace(c.config,
                                                                           replications=1):
            raise SweepError(f"{out / c.name} was run with another config; a sweep never mixes "
                             "configs (choose another --out, or the same --config/--set)")
    return True


# ---------------------------------------------------------------------- task results
def failure(job: Job, error: str, tb: str = "") -> dict:
    """A result of a task that did not run through (the runner's rep-XXX.json fields)."""
    return {"index": job.index, "seed": replication_seed(job.config.seed, job.index),
            "completed": False, "steps": 0, "words": {}, "levels": {}, "stopped_at": "",
            "error": error, "traceback": tb}


def run_task(job: Job) -> dict:
    """One task (in a worker): the runner's replication; any exception becomes a failure.

    The log of an earlier, unfinished attempt is removed first (the writer never overwrites a
    log): the task is re-run from its seed and writes the same steps again.
    """
    try:
        (Path(job.run_dir) / log_name(job.index)).unlink(missing_ok=True)
        return replicate(job)
    except Exception as e:  # a task's failure is reported and the sweep goes on
        out = failure(job, f"{type(e).__name__}: {e}", traceback.format_exc())
        write_result(Path(job.run_dir) / f"rep-{job.index:03d}.json", out)
        return out


def write_result(path: Path, result: dict) -> None:
    _write_json(path, result)


def finished(task: Task, out: Path) -> bool:
    """The task's result json is there and complete: a second call skips the task."""
    try:
        r = json.loads(task.result_path(out).read_text())
    except (OSError, ValueError):
        return False
    c = task.combination
    return (isinstance(r, dict) and r.get("completed") is True and not r.get("error")
            and r.get("index") == task.seed
            and r.get("seed") == replication_seed(c.config.seed, task.seed))


def _write_json(path: Path, data: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2))
    tmp.replace(path)


# ---------------------------------------------------------------------- engines
OnResult = Callable[[Any, Job, dict], None]


def run_local(items: list[tuple[Any, Job]], workers: int, on_result: OnResult,
              fn: Callable[[Job], dict] = run_task) -> bool:
    """Run ``fn(job)`` for every item on a spawn process pool; False if interrupted.

    At most ``workers`` tasks are in flight, so when a worker dies (the pool breaks) the suspects
    are known: each is run again alone, and one that kills its worker alone is a failure.
    """
    ctx = mp.get_context("spawn")
    stop = ctx.Event()
    queue = deque(items)
    suspects: deque = deque()
    interrupted = False
    while (queue or suspects) and not interrupted:
        alone = bool(suspects)
        source = deque([suspects.popleft()]) if alone else queue
        width = 1 if alone else workers
        crashed, interrupted = _pool_pass(ctx, stop, source, width, on_result, fn)
        for key, job in crashed:
            if alone:
                on_result(key, job, failure(job, "the worker process died while running this "
                                                 "task (a crash or out of memory)"))
            else:
                suspects.append((key, job))
    return not interrupted


def _pool_pass(ctx, stop, source: deque, width: int, on_result: OnResult,
               fn) -> tuple[list, bool]:
    running: dict = {}
    crashed: list = []
    interrupted = False
    with ProcessPoolExecutor(max_workers=width, mp_context=ctx, initializer=_init_worker,
                             initargs=(None, stop)) as pool:
        while source or running:
            try:
                while source and len(running) < width and not interrupted and not crashed:
                    key, job = source.popleft()
                    running[pool.submit(fn, job)] = (key, job)
                if not running:
                    break
                done, _ = wait(list(running), timeout=0.5, return_when=FIRST_COMPLETED)
                for f in done:
                    key, job = running.pop(f)
                    try:
                        result = f.result()
                    except BrokenProcessPool:
                        crashed.append((key, job))
                        continue
                    except Exception as e:  # e.g. a result that cannot be pickled
                        result = failure(job, f"{type(e).__name__}: {e}")
                    on_result(key, job, result)
                if crashed and not running:
                    break
            except KeyboardInterrupt:
                if not interrupted:
                    interrupted = True
                    stop.set()  # running replications stop after their current trial
                    print("stopping after the current trials (logs are being closed)...",
                          file=sys.stderr)
    return crashed, interrupted  # what was never submitted stays in ``source``


def check_ray_address(address: str, timeout: float = RAY_CONNECT_TIMEOUT_S) -> None:
    """Fail fast (one line) when nothing listens at a Ray address; Ray itself waits minutes."""
    if address in ("auto", "local"):
        return
    rest, default_port = address, 6379
    if rest.startswith("ray://"):
        rest, default_port = rest[len("ray://"):], 10001
    if "://" in rest:
        raise SweepError(f"--address {address!r} must be HOST:PORT or ray://HOST:PORT")
    host, sep, port = rest.rpartition(":")
    if not sep or "]" in port:
        host, port = rest, str(default_port)
    host = host.strip("[]")
    if not host or not port.isdigit():
        raise SweepError(f"--address {address!r} must be HOST:PORT or ray://HOST:PORT")
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except OSError as e:
        why = e.strerror or str(e) or type(e).__name__
        raise SweepError(f"cannot reach a Ray cluster at {address}: {why} (start one with "
                         "`ray start --head`, or leave out --address for a local one)") from None


def ray_module():
    try:
        import ray
    except ImportError:
        raise SweepError(f"--engine ray needs Ray, an optional extra: {RAY_EXTRA}") from None
    return ray


def connect_ray(address: str | None, jobs: int) -> bool:
    """Ray up for this process; True if this call started (and so must stop) it."""
    import importlib.util
    import logging

    if address:
        check_ray_address(address)
    if importlib.util.find_spec("ray") is None:
        raise SweepError(f"--engine ray needs Ray, an optional extra: {RAY_EXTRA}")
    ray = ray_module()
    if ray.is_initialized():
        return False
    kwargs: dict[str, Any] = {"log_to_driver": False, "logging_level": logging.WARNING,
                              "include_dashboard": False}
    if address:
        kwargs["address"] = address
    else:
        kwargs.update(address="local", num_cpus=jobs or os.cpu_count() or 1)
    try:
        ray.init(**kwargs)
    except (ConnectionError, RuntimeError, ValueError) as e:
        raise SweepError(f"cannot start Ray ({address or 'local'}): "
                         f"{str(e).splitlines()[0] if str(e) else type(e).__name__}") from None
    return True


def run_ray(items: list[tuple[Any, Job]], limit: int, on_result: OnResult,
            fn: Callable[[Job], dict] = run_task) -> bool:
    """Run ``fn(job)`` for every item as Ray tasks (1 CPU each); False if interrupted."""
    ray = ray_module()
    remote = ray.remote(num_cpus=1, max_retries=0)(fn)
    queue = deque(items)
    pending: dict = {}
    limit = limit or len(items) or 1
    try:
        while queue or pending:
            while queue and len(pending) < limit:
                key, job = queue.popleft()
                pending[remote.remote(job)] = (key, job)
            done, _ = ray.wait(list(pending), num_returns=1, timeout=0.5)
            for ref in done:
                key, job = pending.pop(ref)
                try:
                    result = ray.get(ref)
                except Exception as e:  # the worker died, or Ray could not run the task
                    first = (str(e).strip().splitlines() or [type(e).__name__])[0]
                    result = failure(job, f"Ray: {type(e).__name__}: {first}")
                on_result(key, job, result)
    except KeyboardInterrupt:
        for ref in pending:
            ray.cancel(ref, force=True)
        return False
    return True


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
              jobs: int = 0, log_level: str = "steps", show_progress: bool = True,
              command: str = "") -> SweepOutcome:
    """Run the plan's unfinished tasks; the table is ``analysis.sweep_table``'s job."""
    if engine not in ENGINES:
        raise SweepError(f"--engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    if log_level not in LOG_LEVELS:
        raise SweepError(f"--log must be one of {', '.join(LOG_LEVELS)}")
    if jobs < 0:
        raise SweepError("--jobs must be >= 0")
    if address and engine != "ray":
        raise SweepError("--address is for --engine ray")
    out = plan.out
    tasks = plan.tasks
    todo = [t for t in tasks if not finished(t, out)] if plan.resume else list(tasks)
    started_ray = connect_ray(address, jobs) if engine == "ray" and todo else False
    try:
        return _run(plan, tasks, todo, engine, address, jobs, log_level, show_progress,
                    command)
    finally:
        if started_ray:
            ray_module().shutdown()


def _run(plan: SweepPlan, tasks: list[Task], todo: list[Task], engine: str,
         address: str | None, jobs: int, log_level: str, show_progress: bool,
         command: str) -> SweepOutcome:
    from tqdm import tqdm

    out = plan.out
    out.mkdir(parents=True, exist_ok=True)
    meta = _sweep_meta(plan, engine, address, log_level, command)
    _write_json(out / SWEEP_FILE, meta)
    for c in plan.combinations:
        folder = out / c.name
        folder.mkdir(exist_ok=True)
        (folder / "config.toml").write_text(to_toml(c.config))
    todo_set = {id(t) for t in todo}
    outcomes = {id(t): TaskOutcome(t, "not run" if id(t) in todo_set else "skipped")
                for t in tasks}
    _update_folders(plan, outcomes, log_level, command)
    workers = min(len(todo), jobs or os.cpu_count() or 1) or 1
    where = (f"Ray ({address})" if address else "a local Ray instance") if engine == "ray" \
        else f"{workers} process{'es' if workers > 1 else ''}"
    bar = tqdm(total=len(tasks), initial=len(tasks) - len(todo), unit="task", file=sys.stderr,
               disable=not show_progress, smoothing=0.0,
               desc=f"sweep: {len(plan.combinations)} combination"
                    f"{'s' if len(plan.combinations) > 1 else ''} x {plan.seeds} seed"
                    f"{'s' if plan.seeds > 1 else ''} on {where}")
    failed = 0

    def on_result(task: Task, job: Job, result: dict) -> None:
        nonlocal failed
        write_result(task.result_path(out), result)
        error = result.get("error", "")
        status = "failed" if error else "complete" if result.get("completed") else "interrupted"
        outcomes[id(task)] = TaskOutcome(task, status, error)
        if error:
            failed += 1
            bar.set_postfix(failed=failed)
        bar.update(1)

    items = [(t, t.job(out, log_level)) for t in todo]
    started = time.perf_counter()
    try:
        if not items:
            completed = True
        elif engine == "ray":
            completed = run_ray(items, jobs if address else 0, on_result)
        else:
            completed = run_local(items, workers, on_result)
    finally:
        bar.close()
    elapsed = time.perf_counter() - started

    results = [outcomes[id(t)] for t in tasks]
    errors = [f"{o.task.label}: {o.error}" for o in results if o.status == "failed"]
    if errors:
        status = "failed"
    elif not completed or any(o.status in ("interrupted", "not run") for o in results):
        status = "interrupted"
    else:
        status = "complete"
    _update_folders(plan, outcomes, log_level, command)
    meta.update(status=status, elapsed_s=round(elapsed, 2), ran=len(todo),
                skipped=len(tasks) - len(todo),
                failed=[{"combination": o.task.combination.name, "seed": o.task.seed,
                         "error": o.error} for o in results if o.status == "failed"])
    _write_json(out / SWEEP_FILE, meta)
    return SweepOutcome(out, status, results, elapsed, errors)


def _sweep_meta(plan: SweepPlan, engine: str, address: str | None, log_level: str,
                command: str) -> dict:
    return {
        "format": SWEEP_FORMAT, "format_version": SWEEP_FORMAT_VERSION,
        "grid": {k: [list(v) if isinstance(v, tuple) else v for v in vs]
                 for k, vs in plan.grid.items()},
        "seeds": plan.seeds, "seed_rule": "task (combination, s) is replication s of the "
                                          "combination: seed SeedSequence([config.seed, s])",
        "combinations": [{"name": c.name, "values": _jsonable(c.values)}
                         for c in plan.combinations],
        "tasks": [{"combination": t.combination.name, "seed": t.seed,
                   "result": f"{t.combination.name}/rep-{t.seed:03d}.json",
                   "log": f"{t.combination.name}/{log_name(t.seed)}"
                   if log_level != "off" else ""} for t in plan.tasks],
        "base_config": to_toml(plan.base), "engine": engine, "address": address or "",
        "log_level": log_level, "status": "running", "command": command,
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "versions": versions(),
    }


def _jsonable(values: dict[str, Any]) -> dict[str, Any]:
    return {k: list(v) if isinstance(v, tuple) else v for k, v in values.items()}


def _update_folders(plan: SweepPlan, outcomes: dict, log_level: str, command: str) -> None:
    """Each combination folder: a run manifest and summary.json, as `grounding run` leaves."""
    by_combo: dict[str, list[TaskOutcome]] = {}
    for o in outcomes.values():
        by_combo.setdefault(o.task.combination.name, []).append(o)
    for c in plan.combinations:
        folder = plan.out / c.name
        os_ = by_combo.get(c.name, [])
        results = []
        for o in sorted(os_, key=lambda o: o.task.seed):
            try:
                results.append(json.loads(o.task.result_path(plan.out).read_text()))
            except (OSError, ValueError):
                pass
        done = [r for r in results if r.get("completed") and not r.get("error")]
        states = {o.status for o in os_}
        status = ("failed" if "failed" in states else "complete"
                  if len(done) == plan.seeds else "running" if "not run" in states
                  else "interrupted")
        _write_json(folder / "manifest.json", {
            "format": RUN_FORMAT, "format_version": RUN_FORMAT_VERSION,
            "replications": plan.seeds, "seed": c.config.seed, "log_level": log_level,
            "logs": [log_name(s) for s in range(plan.seeds)] if log_level != "off" else [],
            "status": status, "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "command": command, "versions": versions(), "sweep": "..",
        })
        lexicon = Lexicon.from_toml(c.lexicon_toml)
        summary = summarise(done, lexicon)
        summary.update({
            "status": status, "replications_completed": len(done),
            "replications_asked": plan.seeds,
            "replications": [{k: r.get(k, "") for k in ("index", "seed", "completed", "steps",
                                                         "stopped_at", "error")}
                             for r in results],
            "run_seed": c.config.seed, "grid": _jsonable(c.values),
            "success_tolerance_rad": c.config.scoring.success_tolerance,
            "transfer": c.config.curriculum.transfer,
            "architecture": c.config.network.architecture,
        })
        _write_json(folder / "summary.json", summary)
