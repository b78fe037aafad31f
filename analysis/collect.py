"""One pass over a run: each replication's log is decoded once, reduced by every study, dropped.

A replication's steps (~750k rows for the paper) are the only large thing the analysis ever
holds, and it holds one at a time: what each study keeps of a replication is small (a row per
trial, per word at test, per word and epoch, a few thousand thinned hidden states), and those
pieces are concatenated across replications.  With ``workers`` > 1 replications are reduced
in parallel processes (each holding one log), for a 10-replication run on several cores.
"""

from __future__ import annotations

import multiprocessing
import os
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

import polars as pl

from grounding.logging.schema import STAGE_CODE

from . import categorical, curves, hidden, projection
from .frames import ReplicationFrames, load
from .source import LogRef, Run

STEP_COLUMNS = ("hidden", "output", "posture_rms", "max_joint_error")
TEST = STAGE_CODE["TEST"]


@dataclass
class Partial:
    """What the studies keep of one replication."""

    replication: int
    complete: bool
    n_steps: int
    scored: pl.DataFrame
    trials: pl.DataFrame
    check: dict
    test_states: pl.DataFrame
    word_epochs: pl.DataFrame
    early_late: pl.DataFrame
    notes: list[str] = field(default_factory=list)


def reduce_replication(frames: ReplicationFrames, run: Run) -> Partial:
    steps, meta = frames.steps, run.meta
    notes = []
    if steps.height:
        scored = curves.scored_actions(steps, meta)
        check = curves.check_trials(scored, frames.trials)
    else:  # a log written with --log trials: the runner's scores are all there is
        scored = scored_from_trials(frames.trials)
        check = {}
        if frames.trials.height:
            notes.append(f"Replication {frames.replication} logged trials only (no steps): its "
                         "curves use the runner's /trial scores and it has no hidden states.")
    test_states = hidden.test_states(steps)
    tested = scored.filter(pl.col("stage") == TEST)["word"].n_unique()
    if 0 < tested < len(meta.words) and not meta.session:
        # stopped or killed during its test: a level's mean over the words it reached would
        # stand beside the others' over all of them (summary.json leaves it out too)
        notes.append(f"Replication {frames.replication}'s test was cut short ({tested} of "
                     f"{len(meta.words)} words tested): it is left out of the test-stage "
                     "tables and studies, as summary.json leaves it out.")
        scored = scored.filter(pl.col("stage") != TEST)
        test_states = test_states.clear()
    return Partial(
        replication=frames.replication, complete=frames.complete, n_steps=steps.height,
        scored=scored, trials=frames.trials, check=check, test_states=test_states,
        word_epochs=categorical.word_epochs(steps), early_late=projection.early_late(steps),
        notes=notes)


def scored_from_trials(trials: pl.DataFrame) -> pl.DataFrame:
    """The /trial rows in the shape of ``curves.scored_actions`` (no per-joint errors)."""
    return trials.select(
        pl.col("first_step").cast(pl.Int64).alias("action"), *curves.TRIAL_KEYS, "phase",
        "word", "word_name", "level", "global_epoch",
        final=pl.col("final_posture_error").cast(pl.Float64),
        average=pl.col("average_posture_error").cast(pl.Float64),
        final_max_joint_error=pl.lit(None, dtype=pl.Float32))


def _reduce_ref(run: Run, ref: LogRef) -> Partial:
    frames = load(run, ref, STEP_COLUMNS)
    partial = reduce_replication(frames, run)
    partial.notes = ([frames.note] if frames.note else []) + partial.notes
    return partial


@dataclass
class Collected:
    run: Run
    partials: list[Partial]
    seconds: float

    def cat(self, name: str) -> pl.DataFrame:
        frames = [getattr(p, name) for p in self.partials if getattr(p, name).height]
        return pl.concat(frames, how="vertical_relaxed") if frames else pl.DataFrame()

    @property
    def n_steps(self) -> int:
        return sum(p.n_steps for p in self.partials)


def collect(run: Run, workers: int | None = None,
            on_log: Callable[[], None] | None = None) -> Collected:
    """Reduce every replication of ``run``.  ``workers``: processes (default: one per core,
    at most 2, since each holds a whole log in memory; 1 = in this process); ``on_log`` is
    called as each log is done (a progress bar)."""
    done = on_log or (lambda: None)
    started = time.perf_counter()
    if workers is None:
        workers = min(2, os.cpu_count() or 1, len(run.logs))
    if workers > 1 and len(run.logs) > 1:
        # spawn, not fork: a forked child of a process whose polars threads hold locks hangs
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            partials = []
            for partial in pool.map(_reduce_ref, [run] * len(run.logs), run.logs):
                partials.append(partial)
                done()
    else:
        partials = []
        for ref in run.logs:
            partials.append(_reduce_ref(run, ref))
            done()
    for p in partials:
        run.notes += p.notes
    return Collected(run, partials, time.perf_counter() - started)
