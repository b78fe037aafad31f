"""One run of the experiment: its replications, its run folder, its report and its replay.

``run(config)`` is what `grounding run` does and what a Python caller gets: the run folder
(grounding.core.runfolder), then, from its logs, ``report/`` and ``replay.rrd``.  How it runs
is the config's ``[run]`` table: the processes (``jobs``), what is logged, a live view, and
whether the report and the replay follow.

Replications share nothing, so each runs in its own process on the local pool
(experiment/engines.py).  The parent only shows progress and
collects results; a Ctrl-C asks every replication to stop after its current trial, so every
log is closed properly and every finished replication is kept.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import sys
import threading
import time
import traceback
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from grounding.config.experiment import ExperimentConfig, to_toml
from grounding.core import files, lock, runfolder
from grounding.core.body import BODY_RECORD, body_record
from grounding.core.errors import GroundingError
from grounding.core.files import WriteError
from grounding.core.names import STAGES
from grounding.core.runfolder import RunFolder
from grounding.core.signals import sigint_deferred
from grounding.learner.checkpoint import Checkpoint
from grounding.learner.curriculum import load_lexicon, total_steps
from grounding.learner.lexicon import Lexicon
from grounding.learner.replication import (
    ReplicationResult,
    open_world,
    replication_seed,
    robot_description,
    run_replication,
)
from grounding.logging.step_records import StepRecorder
from grounding.logging.writer import open_sink

from . import engines
from .progress import Phase, TrainingBar, compile_notice, uncompiled_kernels


# ---------------------------------------------------------------------- worker side
@dataclass
class Job:
    """One replication of a config, written into ``run_dir``: a task of any engine."""

    config: ExperimentConfig
    lexicon_toml: str
    index: int
    run_dir: str
    log_level: str
    checkpoints: bool = True
    live: str = ""  # live view target for this replication (grounding.logging.rerun.live)
    run_id: str = ""  # the run folder's identity (its manifest's), which checkpoints carry


def log_metadata(config: ExperimentConfig, lexicon: Lexicon, index: int,
                 step_io: str = "") -> dict:
    """The metadata records of a replication's log: what a reader needs besides the steps,
    and how the world stepped (``step_io``, the step backend's name: sim/stepio/)."""
    return {
        "config": {"toml": to_toml(config)},
        "lexicon": {"toml": lexicon.to_toml()},
        "run": {"seed": str(config.seed), "replication": str(index),
                "replication_seed": str(replication_seed(config.seed, index)),
                **runfolder.versions(), **({"step_io": step_io} if step_io else {})},
        BODY_RECORD: body_record(),
    }


def replicate(job: Job) -> dict:
    """One replication in this process; returns its result as JSON-ready data.  It fails
    alone, whatever goes wrong: a GroundingError (a NaN, a full disk) or a bug (its traceback
    kept in rep-XXX.json) is its result's ``error``."""
    config = job.config
    lexicon = Lexicon.from_toml(job.lexicon_toml)
    folder = RunFolder(Path(job.run_dir))
    seed = replication_seed(config.seed, job.index)
    urdf = robot_description(config)
    words = lexicon.by_unit() + [""] * (lexicon.input_units - len(lexicon.words))
    try:
        clear_attempt(folder, job.index)
    except AttemptInUseError as e:  # nothing of the other process's is touched
        return engines.failure(job, str(e))

    def progress(n: int) -> None:
        engines.report_progress(job.index, n)

    def on_stage_end(stage, network, rng) -> None:
        if job.checkpoints:
            Checkpoint(network, lexicon, to_toml(config), rng.bit_generator.state, stage,
                       job.index, seed, run_id=job.run_id).save(folder.checkpoint(job.index,
                                                                                  stage))

    error = tb = ""
    result = ReplicationResult(index=job.index, seed=seed, completed=False, steps=0)
    try:
        if job.checkpoints:
            files.make_folder(folder.path / runfolder.CHECKPOINTS, "checkpoint folder",
                              exist_ok=True)
        with open_world(config, announce=engines.report_note) as world:
            metadata = log_metadata(config, lexicon, job.index, world.step_io.name)
            hidden = config.network.hidden_units  # the model's: its steps' records say so
            with open_sink(folder.log(job.index), job.log_level, urdf=urdf, words=words,
                           metadata=metadata, hidden_units=hidden) as sink:
                if job.live:
                    from grounding.logging.rerun.live import LiveSink

                    sink = LiveSink(sink, job.live, urdf=urdf, words=words,
                                    metadata=metadata, replication=job.index)
                recorder = StepRecorder(sink, time_step=config.sim.time_step,
                                        steps=job.log_level == "steps" or bool(job.live),
                                        hidden_units=hidden)
                result, _ = run_replication(config, lexicon, job.index, recorder,
                                            progress=progress,
                                            should_stop=engines.stop_requested,
                                            on_stage_end=on_stage_end, world=world)
    except GroundingError as e:  # a NaN weight, a full disk: this replication failed
        error = str(e)
    except Exception as e:  # a bug: this replication fails, the others go on
        error = (f"{type(e).__name__}: {e} (a bug; its traceback is in "
                 f"{runfolder.result_name(job.index)})")
        tb = traceback.format_exc()
    out = result.to_json()
    out["error"] = error
    if tb:
        out["traceback"] = tb
    if engines.orphaned():  # the run that asked is gone: its folder may be another's by now
        return out
    runfolder.write_result(folder.result(job.index), out)
    return out


class AttemptInUseError(GroundingError):
    """An earlier attempt's log is still being written by a live process."""


def clear_attempt(folder: RunFolder, index: int) -> None:
    """Remove what an earlier attempt of replication ``index`` left in its run folder (its
    worker was killed, or a sweep re-runs it): the replication runs again from its seed and
    writes the same bytes, and nothing is ever written over an existing file.  A log that a
    live process still writes (it holds it locked: grounding.core.lock) is never removed: the
    task fails instead, and nothing of that attempt is touched."""
    if not lock.remove_unless_held(folder.log(index)):
        raise AttemptInUseError(f"{folder.log(index)} is being written by another live process "
                                "(a worker of an earlier run of this folder?); it was left "
                                "alone: run this again once that process has ended")
    for path in (folder.result(index), *(folder.checkpoint(index, stage) for stage in STAGES)):
        path.unlink(missing_ok=True)


# ---------------------------------------------------------------------- parent side
@dataclass
class RunOutcome:
    run_dir: Path
    summary: dict
    status: str  # complete, interrupted, failed
    errors: list[str] = field(default_factory=list)
    report: Path | None = None  # the report folder, if written
    replay: Path | None = None  # the replay file, if written
    skipped: dict[str, str] = field(default_factory=dict)  # output -> why it was not written


def live_targets(target: str, n: int) -> list[str]:
    """Each replication's live-view target: one shared viewer for ``spawn`` (started here, so
    the workers connect to it), a file per replication for ``save=FILE`` with several.  Each
    is checked here, before any work: a viewer to connect to must answer, a file to save to
    must not exist."""
    if not target:
        return [""] * n
    from grounding.logging.rerun.viewer import check_target, parse_target, spawn_viewer

    mode, arg = parse_target(target)
    if mode == "spawn":
        targets = [f"connect={spawn_viewer()}"] * n
    elif mode == "save" and n > 1:
        path = Path(arg)
        targets = [f"save={path.with_name(f'{path.stem}-rep{i:03d}{path.suffix}')}"
                   for i in range(n)]
    else:
        targets = [target] * n
    for t in dict.fromkeys(targets):
        check_target(t)
    return targets


def config_facts(config: ExperimentConfig) -> dict:
    """What a summary.json says of the config it was run with."""
    return {"success_tolerance_rad": config.scoring.success_tolerance,
            "transfer": config.curriculum.transfer, "architecture": config.network.architecture}


def run(config: ExperimentConfig, out: str | Path | None = None, *, show_progress: bool = True,
        command: str = "") -> RunOutcome:
    """Run the experiment ``config`` describes into a new run folder (``out``, or
    runs/<date-time>), then write its report and replay as ``config.run`` asks."""
    opts = config.run
    lexicon = load_lexicon(config)
    n = config.replications
    jobs = min(n, opts.jobs or mp.cpu_count() or 1)
    live = live_targets(opts.live, n)  # a bad target fails here, before any work
    folder = runfolder.new_run_folder(out)
    with lock.folder_lock(folder.path, "run"):  # one writer: this process and its workers
        return _run_in(folder, config, lexicon, live, jobs, show_progress, command)


def _run_in(folder: RunFolder, config: ExperimentConfig, lexicon: Lexicon, live: list[str],
            jobs: int, show_progress: bool, command: str) -> RunOutcome:
    opts, n = config.run, config.replications
    head = dict(replications=n, seed=config.seed, log_level=opts.log, command=command,
                run_id=runfolder.new_run_id())
    created = time.strftime("%Y-%m-%dT%H:%M:%S%z")
    try:
        runfolder.write_text(folder.config, to_toml(config))
        runfolder.write_json(folder.manifest, runfolder.manifest(**head, status="running",
                                                                 created=created))
    except GroundingError:  # a full disk, say: no run began, so no folder is left of it
        for path in (folder.config, folder.path / lock.LOCK_NAME, folder.path):
            with contextlib.suppress(OSError):
                path.unlink() if path.is_file() else path.rmdir()
        raise

    results: dict[int, dict] = {}
    started = time.perf_counter()
    items = [(i, Job(config, lexicon.to_toml(), i, str(folder.path), opts.log, live=live[i],
                     run_id=head["run_id"])) for i in range(n)]
    finish = _Finish(folder, config, lexicon.by_unit(), head, created, started, results)
    preload = _preload(opts) if opts.log == "steps" else None
    try:
        bar = _progress_bar(total_steps(lexicon, config.curriculum) * n, show_progress, n, jobs)
        try:
            completed = engines.run_local(items, jobs,
                                          lambda i, job, r: results.__setitem__(i, r),
                                          replicate, progress=bar.update,
                                          notice=lambda text: bar.write(text, sys.stderr))
        finally:
            bar.close()
    except KeyboardInterrupt:  # what finished is kept, and the folder says it was interrupted
        completed = False
    except BaseException:
        with sigint_deferred():
            finish(False)  # the manifest never stays at "running"
        raise
    with sigint_deferred():
        outcome = finish(completed)
    if opts.log == "steps" and outcome.summary["replications"]:
        if preload is not None:
            preload.join()
        _follow_ups(outcome, folder, config, show_progress)
    return outcome


def _preload(opts) -> threading.Thread:
    """Import what the report and the replay need while the workers train, on the core the
    parent leaves idle, so that their phase begins with work, not with imports."""
    def imports() -> None:
        with contextlib.suppress(Exception):  # an import that fails here fails again later
            if opts.report:
                import grounding.analysis.report  # noqa: F401
            if opts.replay:
                import grounding.logging.rerun.export  # noqa: F401

    thread = threading.Thread(target=imports, name="preload", daemon=True)
    thread.start()
    return thread


@dataclass
class _Finish:
    """The end of a run, however it ends: every replication's result (from its worker, or
    from its rep-XXX.json if the parent missed it), summary.json, and the manifest's last
    status (complete, interrupted or failed; never left at running)."""

    folder: RunFolder
    config: ExperimentConfig
    words: list[str]
    head: dict
    created: str
    started: float
    results: dict[int, dict]

    def __call__(self, completed: bool) -> RunOutcome:
        elapsed = time.perf_counter() - self.started
        n, folder = self.config.replications, self.folder
        for i in range(n):
            path = folder.result(i)
            if i not in self.results and (found := runfolder.read_result(path)) is not None:
                self.results[i] = found
            elif i in self.results and not path.exists():  # its worker died: nobody wrote it
                runfolder.write_result(path, self.results[i])
        ordered = [r for _, r in sorted(self.results.items())]
        errors = [f"replication {r['index']}: {r['error']}" for r in ordered if r.get("error")]
        done = [r for r in ordered if r["completed"] and not r.get("error")]
        status = ("failed" if errors else "interrupted" if not completed or len(done) < n
                  else "complete")
        total = sum(r["steps"] for r in ordered)
        summary = runfolder.summary(
            ordered, self.words, asked=n, status=status, run_seed=self.config.seed,
            elapsed_s=round(elapsed, 2),
            steps_per_s=round(total / elapsed) if elapsed > 0 else 0,
            # the replications' physics, timed in place: the run's floor is this over the
            # cores it ran on (bench/bench_experiment.py)
            physics_steps=sum(r.get("physics_steps", 0) for r in ordered),
            physics_s=round(sum(r.get("physics_s", 0.0) for r in ordered), 2),
            # how the worlds stepped (sim/stepio/): replications per step backend
            step_io=dict(Counter(r["step_io"] for r in ordered if r.get("step_io"))),
            **config_facts(self.config))
        # the manifest first: its temporary copy frees the old one's space again, so on a
        # nearly full disk both fit in that order, and the status never stays at running
        runfolder.write_json(folder.manifest, runfolder.manifest(
            **self.head, status=status, created=self.created, elapsed_s=round(elapsed, 2)),
            replace=True)
        runfolder.write_json(folder.summary, summary)
        return RunOutcome(folder.path, summary, status, errors)


def _follow_ups(outcome: RunOutcome, folder: RunFolder, config: ExperimentConfig,
                show: bool = True) -> None:
    """The report and the replay, from the logs.  The run is done and kept whatever happens
    here: what there is nothing to make from (say, an interrupted run never reached the test)
    is noted as skipped; a file that cannot be written (a full disk) is an error of the run."""
    from grounding.logging.errors import LogWriteError

    def follow(name: str, make):
        try:
            return make()
        except (WriteError, LogWriteError) as e:
            outcome.errors.append(f"{name}: {e}")
        except GroundingError as e:
            outcome.skipped[name] = str(e)
        return None

    if config.run.report:
        from grounding.analysis.report import write_report

        with Phase("writing report", show) as phase:
            outcome.report = follow("report", lambda: write_report(folder.path,
                                                                   progress=phase.parts))
    if config.run.replay:
        from grounding.logging.rerun.export import write_replay

        with Phase("writing replay", show, unit="step") as phase:
            outcome.replay = follow("replay", lambda: write_replay(folder.path, folder.replay,
                                                                   progress=phase.parts))


def _progress_bar(total: int, show: bool, n: int, jobs: int) -> TrainingBar:
    """The training's bar; before the first step it says what the run waits for."""
    compiling = bool(uncompiled_kernels())
    if compiling and show:
        print(compile_notice(jobs), file=sys.stderr, flush=True)
    waiting = "compiling kernels" if compiling else "starting the worker" + \
        ("s" if jobs > 1 else "")
    return TrainingBar(total, show, f"{n} replication{'s' if n > 1 else ''} on {jobs} process"
                                    f"{'es' if jobs > 1 else ''}", waiting)
