"""Running an experiment: replications as separate processes, one run folder, one summary.

Replications share nothing, so each runs in its own process (DESIGN.md: two cores give
~1.95x).  The parent only shows progress and collects results; a Ctrl-C asks every worker to
stop after its current trial, so every log is closed properly and every finished replication
is kept.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import platform
import queue as queue_mod
import signal
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from importlib import metadata as importlib_metadata
from pathlib import Path

from grounding.learner.checkpoint import Checkpoint, checkpoint_path
from grounding.learner.config import ConfigError, ExperimentConfig, to_toml
from grounding.learner.curriculum import check_lexicon, total_steps
from grounding.learner.errors import TrainingError
from grounding.learner.lexicon import LEVEL_NAMES, Lexicon
from grounding.learner.replication import ReplicationResult, replication_seed, run_replication
from grounding.logging.errors import LogError
from grounding.logging.writer import open_sink
from grounding.sim.urdf import UrdfOptions, robot_urdf

RUN_FORMAT = "grounding-run"
RUN_FORMAT_VERSION = 1
LOG_LEVELS = ("steps", "trials", "off")


class RunFolderError(ValueError):
    """The output folder cannot be used (it exists: a run is never overwritten)."""


def versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for dist in ("grounding-transfer", "numpy", "pybullet", "mcap", "rerun-sdk", "polars"):
        try:
            out[dist] = importlib_metadata.version(dist)
        except importlib_metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def log_name(index: int) -> str:
    return f"rep-{index:03d}.mcap"


def load_lexicon(config: ExperimentConfig) -> Lexicon:
    lexicon = Lexicon.load(config.lexicon or None)
    if lexicon.input_units != config.network.input_units:
        raise ConfigError(f"the lexicon has {lexicon.input_units} input units but "
                          f"network.input_units is {config.network.input_units}")
    check_lexicon(lexicon)
    return lexicon


def new_run_folder(out: str | Path | None) -> Path:
    """A fresh folder: ``out`` if given and absent (or empty), else runs/<time stamp>."""
    if out is None:
        base = Path("runs") / time.strftime("%Y%m%d-%H%M%S")
        path, k = base, 1
        while path.exists():
            k += 1
            path = base.with_name(f"{base.name}-{k}")
    else:
        path = Path(out)
        if path.exists() and (not path.is_dir() or any(path.iterdir())):
            raise RunFolderError(f"{path} already exists and is not empty; a run is never "
                                 "overwritten (choose another --out)")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise RunFolderError(f"cannot create run folder {path}: {e.strerror}") from None
    return path


# ---------------------------------------------------------------------- worker side
_progress: mp.Queue | None = None
_stop = None


def _init_worker(progress_queue, stop_event) -> None:
    """Workers leave Ctrl-C to the parent, which asks them to stop between trials."""
    global _progress, _stop
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _progress, _stop = progress_queue, stop_event


@dataclass
class Job:
    config: ExperimentConfig
    lexicon_toml: str
    index: int
    run_dir: str
    log_level: str
    checkpoints: bool = True
    rerun: str = ""  # live view target for this replication (see grounding.logging.rerun.live)


def replicate(job: Job) -> dict:
    """One replication in this process; returns its result as JSON-ready data."""
    config = job.config
    lexicon = Lexicon.from_toml(job.lexicon_toml)
    run_dir = Path(job.run_dir)
    seed = replication_seed(config.seed, job.index)
    urdf = robot_urdf(options=UrdfOptions(wheel_collision=config.sim.wheel_collision))
    words = lexicon.by_unit() + [""] * (lexicon.input_units - len(lexicon.words))
    metadata = {
        "config": {"toml": to_toml(config)},
        "lexicon": {"toml": lexicon.to_toml()},
        "run": {"seed": str(config.seed), "replication": str(job.index),
                "replication_seed": str(seed), **versions()},
    }

    def progress(n: int) -> None:
        if _progress is not None:
            _progress.put((job.index, n))

    def should_stop() -> bool:
        return _stop is not None and _stop.is_set()

    def on_stage_end(stage, network, rng) -> None:
        if job.checkpoints:
            Checkpoint(network, lexicon, to_toml(config), rng.bit_generator.state, stage,
                       job.index, seed).save(checkpoint_path(run_dir, job.index, stage))

    error = ""
    result = ReplicationResult(index=job.index, seed=seed, completed=False, steps=0)
    try:
        with open_sink(run_dir / log_name(job.index), job.log_level, urdf=urdf, words=words,
                       metadata=metadata) as sink:
            if job.rerun:
                from grounding.logging.rerun.live import LiveSink

                sink = LiveSink(sink, job.rerun, urdf=urdf, words=words, metadata=metadata,
                                replication=job.index)
            result, _ = run_replication(config, lexicon, job.index, sink,
                                        log_steps=job.log_level == "steps" or bool(job.rerun),
                                        progress=progress, should_stop=should_stop,
                                        on_stage_end=on_stage_end)
    except (TrainingError, LogError) as e:
        error = str(e)
    out = result.to_json()
    out["error"] = error
    (run_dir / f"rep-{job.index:03d}.json").write_text(json.dumps(out, indent=2))
    return out


# ---------------------------------------------------------------------- parent side
@dataclass
class RunOutcome:
    run_dir: Path
    summary: dict
    status: str  # complete, interrupted, failed
    errors: list[str] = field(default_factory=list)


def live_targets(target: str, n: int, jobs: int) -> list[str]:
    """Each replication's live-view target: one shared viewer for ``spawn`` (started here, so
    the workers connect to it), a file per replication for ``save=FILE`` with several."""
    if not target:
        return [""] * n
    from grounding.logging.rerun.live import parse_target, spawn_viewer

    mode, arg = parse_target(target)
    if mode == "spawn":
        return [f"connect={spawn_viewer()}"] * n
    if mode == "save" and n > 1:
        path = Path(arg)
        return [f"save={path.with_name(f'{path.stem}-rep{i:03d}{path.suffix}')}"
                for i in range(n)]
    return [target] * n


def run_experiment(config: ExperimentConfig, out: str | Path | None = None, jobs: int = 0,
                   log_level: str = "steps", show_progress: bool = True,
                   command: str = "", rerun: str = "") -> RunOutcome:
    if log_level not in LOG_LEVELS:
        raise ConfigError(f"--log must be one of {', '.join(LOG_LEVELS)}")
    lexicon = load_lexicon(config)
    n = config.replications
    jobs = min(n, jobs or mp.cpu_count() or 1)
    live = live_targets(rerun, n, jobs)  # a bad target fails here, before any work
    run_dir = new_run_folder(out)
    (run_dir / "config.toml").write_text(to_toml(config))
    manifest = {
        "format": RUN_FORMAT, "format_version": RUN_FORMAT_VERSION, "replications": n,
        "seed": config.seed, "log_level": log_level,
        "logs": [log_name(i) for i in range(n)] if log_level != "off" else [],
        "status": "running", "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "command": command, "versions": versions(),
    }
    _write_manifest(run_dir, manifest)

    per_rep = total_steps(lexicon, config.curriculum)
    ctx = mp.get_context("spawn")
    progress_queue, stop = ctx.Queue(), ctx.Event()
    results: dict[int, dict] = {}
    interrupted = False
    started = time.perf_counter()
    bar = _progress_bar(per_rep * n, show_progress, n, jobs)
    with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_init_worker,
                             initargs=(progress_queue, stop)) as pool:
        futures = {pool.submit(replicate, Job(config, lexicon.to_toml(), i, str(run_dir),
                                              log_level, rerun=live[i])): i for i in range(n)}
        pending = set(futures)
        while pending:
            try:
                try:
                    _, k = progress_queue.get(timeout=0.2)
                    bar.update(k)
                except queue_mod.Empty:
                    pass
                for f in [f for f in pending if f.done()]:
                    pending.discard(f)
                    results[futures[f]] = f.result()
            except KeyboardInterrupt:
                if not interrupted:
                    interrupted = True
                    stop.set()
                    bar.write("stopping after the current trials (logs are being closed)...")
        while True:  # drain what is left so the bar ends where the run did
            try:
                bar.update(progress_queue.get_nowait()[1])
            except queue_mod.Empty:
                break
    bar.close()
    elapsed = time.perf_counter() - started

    errors = [f"replication {i}: {r['error']}" for i, r in sorted(results.items())
              if r.get("error")]
    done = [r for _, r in sorted(results.items()) if r["completed"]]
    status = "failed" if errors else "interrupted" if interrupted or len(done) < n else "complete"
    summary = summarise(done, lexicon)
    total = sum(r["steps"] for r in results.values())
    summary.update({
        "status": status, "replications_completed": len(done), "replications_asked": n,
        "replications": [{"index": r["index"], "seed": r["seed"], "completed": r["completed"],
                          "steps": r["steps"], "stopped_at": r.get("stopped_at", ""),
                          "error": r.get("error", "")} for _, r in sorted(results.items())],
        "run_seed": config.seed, "elapsed_s": round(elapsed, 2),
        "steps_per_s": round(total / elapsed) if elapsed > 0 else 0,
        "success_tolerance_rad": config.scoring.success_tolerance,
        "transfer": config.curriculum.transfer, "architecture": config.network.architecture,
    })
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    manifest["status"] = status
    manifest["elapsed_s"] = round(elapsed, 2)
    _write_manifest(run_dir, manifest)
    return RunOutcome(run_dir, summary, status, errors)


def _write_manifest(run_dir: Path, manifest: dict) -> None:
    tmp = run_dir / "manifest.json.tmp"
    tmp.write_text(json.dumps(manifest, indent=2))
    tmp.replace(run_dir / "manifest.json")


def _progress_bar(total: int, show: bool, n: int, jobs: int):
    from tqdm import tqdm

    return tqdm(total=total, unit="step", unit_scale=True, disable=not show, file=sys.stderr,
                desc=f"{n} replication{'s' if n > 1 else ''} on {jobs} process"
                     f"{'es' if jobs > 1 else ''}", smoothing=0.1)


def _mean_sd(values: list[float]) -> dict[str, float]:
    if not values:
        return {"mean": float("nan"), "sd": float("nan")}
    sd = statistics.stdev(values) if len(values) > 1 else 0.0
    return {"mean": statistics.fmean(values), "sd": sd}


def summarise(results: list[dict], lexicon: Lexicon) -> dict:
    """Test-stage errors per level and per word over the completed replications."""
    levels = {}
    for level in LEVEL_NAMES:
        per_rep = [r["levels"][level] for r in results if level in r["levels"]]
        if per_rep:
            levels[level] = {m: _mean_sd([x[m] for x in per_rep])
                             for m in ("final_rms", "average_rms")}
    words = {}
    for name in lexicon.by_unit():
        rs = [r["words"][name] for r in results if name in r["words"]]
        if rs:
            words[name] = {
                "level": rs[0]["level"],
                "final_rms": statistics.fmean(w["final_rms"] for w in rs),
                "average_rms": statistics.fmean(w["average_rms"] for w in rs),
                "success_rate": sum(w["success"] for w in rs) / len(rs),
            }
    return {"levels": levels, "words": words}
