"""Constructed data whose every number is worked out by hand, for the known-answer tests.

The analysis reads what a run leaves (run folders, MCAP logs, ``summary.json``); the tests of
its studies need inputs where the answer is known before the function runs.  This module
builds them at every level the analysis takes them:

- ``known_meta``: a ``RunMeta`` read by the analysis's own ``run_meta`` from metadata records
  shaped as a log carries them (config, lexicon, schema, body), for any lexicon;
- ``states``: the per replication and word test states (``h0..h7``, ``o0..o7``) that the
  hidden-unit studies take, from hand-chosen vectors;
- ``write_known_run``: a real run folder (manifest, ``rep-NNN.mcap`` through the project's
  MCAP writer, ``rep-NNN.json``, ``summary.json``) from a function that says what each action
  logs, following the curriculum's stages, trials and transfer cycles in lexicon order.  The
  results it writes (what the runner would: the test errors per word, success under the joint
  rule, the level means) are computed here with plain numpy, not by the analysis.

Nothing here imports the analysis's studies: the answers must come from somewhere else.
"""

from __future__ import annotations

import json
import math
import statistics
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import polars as pl
from fake_logs import FAKE_URDF

from grounding.analysis.meta import RunMeta, run_meta
from grounding.core import runfolder
from grounding.core.body import BODY_RECORD, body_record
from grounding.core.names import LEVELS, STAGES, level_name
from grounding.logging import schema
from grounding.logging.writer import McapLogWriter

H = [f"h{i}" for i in range(8)]
OUTS = [f"o{i}" for i in range(8)]
PAPER_WORDS = {"CLOSE_LEFT_ARM": (), "CLOSE_RIGHT_ARM": (), "MOVE_FORWARD": (),
               "GRAB": ("CLOSE_LEFT_ARM", "CLOSE_RIGHT_ARM"), "CARRY": ("GRAB", "MOVE_FORWARD")}


@dataclass(frozen=True)
class Plan:
    """What a constructed run is: its words (name -> defining words, in input-unit order) and
    its curriculum."""

    words: dict[str, tuple[str, ...]] = field(default_factory=lambda: dict(PAPER_WORDS))
    epochs: tuple[int, int, int] = (2, 2, 2)  # BG, HG1, HG2
    steps: int = 4  # per action
    transfer: str = "merge"
    tolerance: float = 0.1
    module_size: int = 2
    seed: int = 0
    replications: int = 1
    rehearse_in_hg2: bool = True

    def levels(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for w, parts in self.words.items():
            out[w] = 0 if not parts else 1 + max(out[p] for p in parts)
        return out

    def lexicon_toml(self) -> str:
        basic = [w for w, p in self.words.items() if not p]
        desc = [f"{w} is {' and '.join(p)}" for w, p in self.words.items() if p]
        return (f"input_units = 26\nbasic = {json.dumps(basic)}\n"
                f"descriptions = {json.dumps(desc)}\n")

    def config_toml(self) -> str:
        bg, hg1, hg2 = self.epochs
        return (f"seed = {self.seed}\nreplications = {self.replications}\n\n[network]\n"
                f"architecture = \"modular\"\nmodule_size = {self.module_size}\n"
                "hidden_units = 8\n\n[curriculum]\n"
                f"steps_per_action = {self.steps}\nbg_epochs = {bg}\nhg1_epochs = {hg1}\n"
                f"hg2_epochs = {hg2}\ntransfer = \"{self.transfer}\"\n"
                f"rehearse_in_hg2 = {str(self.rehearse_in_hg2).lower()}\n"
                "bg_learning_rate = 0.05\nhg_learning_rate = 0.01\n\n"
                f"[scoring]\nsuccess_tolerance = {self.tolerance}\n\n"
                "[sim]\nmotor = \"servo\"\n")

    def metadata(self, replication: int = 0) -> dict[str, dict[str, str]]:
        names = list(self.words)
        return {"config": {"toml": self.config_toml()},
                "lexicon": {"toml": self.lexicon_toml()},
                "schema": {"version": str(schema.SCHEMA_VERSION), "n_words": str(len(names)),
                           **{f"word.{i}": w for i, w in enumerate(names)}},
                "run": {"seed": str(self.seed), "replication": str(replication)},
                BODY_RECORD: body_record()}

    def log_metadata(self, replication: int = 0) -> dict[str, dict[str, str]]:
        """The records a log is written with (the writer adds ``schema`` itself)."""
        return {k: v for k, v in self.metadata(replication).items() if k != "schema"}


def known_meta(plan: Plan = Plan()) -> RunMeta:
    """The RunMeta the analysis reads from a log of ``plan``."""
    return run_meta(plan.metadata(), "constructed")


# ---------------------------------------------------------------------- test states
def states(rows: dict[tuple[int, str], tuple], plan: Plan = Plan()) -> pl.DataFrame:
    """Per replication and word, the test state frame of ``hidden.test_states``: ``rows`` maps
    (replication, word) to (hidden[8], output[8]) (output may be omitted: zeros)."""
    units = {w: i for i, w in enumerate(plan.words)}
    levels = plan.levels()
    out = []
    for (rep, word), value in sorted(rows.items(), key=lambda kv: (kv[0][0], units[kv[0][1]])):
        h, o = (value[0], value[1]) if len(value) == 2 and np.ndim(value[0]) else (value, None)
        h = np.asarray(h, float)
        o = np.zeros(8) if o is None else np.asarray(o, float)
        out.append({"replication": rep, "word": units[word], "word_name": word,
                    "level": levels[word], **dict(zip(H, h, strict=True)),
                    **dict(zip(OUTS, o, strict=True))})
    frame = pl.DataFrame(out, schema_overrides={"replication": pl.Int16, "word": pl.UInt8,
                                                "level": pl.Int8})
    return frame.with_columns(pl.col("word_name").cast(pl.Enum(list(plan.words))))


# ---------------------------------------------------------------------- a run folder
@dataclass(frozen=True)
class Action:
    """Where an action sits in the curriculum: what ``act`` is asked to fill."""

    replication: int
    stage: str
    epoch: int
    word: str  # the word heard (a defining word in a recall)
    phase: str  # imitate, recall, transfer, test
    cycle: int
    trial_word: str  # the trial's word


# act(action) -> (demonstrator angles, imitator angles, hidden, output): each (steps, 8) or (8,)
Act = Callable[[Action], tuple]


def rest(action: Action) -> tuple:
    """Every vector 0: a run in which nothing moves."""
    return (np.zeros(8),) * 4


def _stage_words(plan: Plan, stage: str) -> list[str]:
    levels = plan.levels()
    if stage == "TEST":
        return list(plan.words)
    top = STAGES.index(stage)
    low = top if stage == "HG2" and not plan.rehearse_in_hg2 else 0
    return [w for w in plan.words if low <= levels[w] <= top]


def _actions(plan: Plan, stage: str, word: str) -> list[tuple[str, str, int]]:
    """(word heard, phase, cycle) of each action of a trial of ``word`` in ``stage``."""
    parts = plan.words[word]
    if stage == "TEST":
        return [(word, "test", 0)]
    if not parts:
        return [(word, "imitate", 0)]
    if plan.transfer == "merge":
        return [(p, "recall", i) for i, p in enumerate(parts)] + [(word, "transfer", 0)]
    return [x for i, p in enumerate(parts) for x in ((p, "recall", i), (word, "transfer", i))]


def _rows(v, n: int) -> np.ndarray:
    a = np.asarray(v, np.float32)
    return np.broadcast_to(a, (n, 8)).copy() if a.ndim == 1 else a.astype(np.float32)


def write_known_log(path: Path, plan: Plan, act: Act, replication: int = 0,
                    stop_after: tuple[str, int, int] | None = None,
                    chunk_size: int | None = None,
                    extra: dict[str, dict[str, str]] | None = None) -> dict:
    """One replication's log; returns its rep-NNN.json (the test results computed here).
    ``stop_after`` = (stage, epoch, trial): the replication stops after that trial, as one
    stopped by Ctrl-C does (its log closed, its result not completed).  ``chunk_size``: the
    writer's (small ones make a log of many chunks); ``extra``: more metadata records."""
    n, names = plan.steps, list(plan.words)
    levels = plan.levels()
    epochs = dict(zip(("BG", "HG1", "HG2", "TEST"), (*plan.epochs, 1), strict=True))
    step = 0
    result: dict = {"index": replication, "seed": replication, "completed": False,
                    "steps": 0, "words": {}, "levels": {}, "stopped_at": "", "error": "",
                    "physics_steps": 0}
    stopped = False
    with McapLogWriter(path, urdf=FAKE_URDF, words=names + [""] * (26 - len(names)),
                       metadata=plan.log_metadata(replication) | (extra or {}),
                       chunk_size=chunk_size) as writer:
        for code, stage in enumerate(STAGES):
            for epoch in range(epochs[stage]):
                for trial, word in enumerate(_stage_words(plan, stage)):
                    first = step
                    scored = None
                    for heard, phase, cycle in _actions(plan, stage, word):
                        a = Action(replication, stage, epoch, heard, phase, cycle, word)
                        demo, imit, hid, out = (_rows(v, n) for v in act(a))
                        b = schema.empty_steps(n)
                        b["step"] = np.arange(step, step + n)
                        b["stage"], b["epoch"], b["trial"] = code, epoch, trial
                        b["phase"] = schema.PHASE_CODE[phase]
                        b["word"], b["cycle"] = names.index(heard), cycle
                        b["trial_step"] = np.arange(n)
                        b["demonstrator_angles"], b["imitator_angles"] = demo, imit
                        b["hidden"], b["output"] = hid, out
                        b["target"] = np.nan
                        d = demo.astype(np.float64) - imit.astype(np.float64)
                        rms = np.sqrt((d * d).mean(axis=1))
                        b["posture_error"] = np.nan if phase == "recall" else rms
                        b["learning_rate"] = 0.0 if phase in ("test", "recall") else 0.05
                        for pose in ("demonstrator_base_pose", "imitator_base_pose",
                                     "demonstrator_object_pose", "imitator_object_pose"):
                            b[pose][:, 6] = 1.0
                        writer.write_steps(b, (b["step"].astype(np.int64) + 1) * 10_000_000)
                        step += n
                        if phase != "recall":
                            scored = (phase, rms, d[-1])
                    phase, rms, last = scored
                    row = schema.empty_trials(1)
                    row["stage"], row["epoch"], row["trial"] = code, epoch, trial
                    row["word"], row["phase"] = names.index(word), schema.PHASE_CODE[phase]
                    row["first_step"], row["n_steps"] = first, step - first
                    row["final_posture_error"], row["average_posture_error"] = rms[-1], rms.mean()
                    writer.write_trial(row[0], step * 10_000_000)
                    if stage == "TEST":
                        result["words"][word] = {
                            "level": level_name(levels[word]), "final_rms": float(rms[-1]),
                            "average_rms": float(rms.mean()),
                            "success": bool(np.abs(last).max() <= plan.tolerance),
                            "final_joint_errors": [float(x) for x in last]}
                    if stop_after == (stage, epoch, trial):
                        stopped = True
                        break
                if stopped:
                    break
            if stopped:
                result["stopped_at"] = f"{stage} epoch {epoch}"
                break
    result["completed"] = not stopped
    result["steps"] = step
    for lv in LEVELS:
        ws = [w for w in result["words"].values() if w["level"] == lv]
        if ws:
            result["levels"][lv] = {k: statistics.fmean(w[k] for w in ws)
                                    for k in ("final_rms", "average_rms")}
    return result


def write_known_run(folder: Path, plan: Plan, act: Act, *,
                    stopped: dict[int, tuple[str, int, int]] | None = None,
                    status: str | None = None, chunk_size: int | None = None) -> Path:
    """A run folder of ``plan`` whose actions ``act`` fills; ``stopped``: replication ->
    (stage, epoch, trial) after which it stopped (an interrupted replication)."""
    folder = runfolder.RunFolder(Path(folder))
    folder.path.mkdir(parents=True)
    runfolder.write_text(folder.config, plan.config_toml())
    stopped = stopped or {}
    results = [write_known_log(folder.log(i), plan, act, i, stopped.get(i), chunk_size)
               for i in range(plan.replications)]
    for i, r in enumerate(results):
        runfolder.write_json(folder.result(i), r)
    status = status or ("interrupted" if stopped else "complete")
    runfolder.write_json(folder.manifest, runfolder.manifest(
        replications=plan.replications, seed=plan.seed, log_level="steps", status=status,
        command="tests/known_support.py"))
    runfolder.write_json(folder.summary, runfolder.summary(
        results, list(plan.words), asked=plan.replications, status=status))
    return folder.path


def rms(v) -> float:
    """RMS over a vector's entries, written the obvious way."""
    v = [float(x) for x in v]
    return math.sqrt(sum(x * x for x in v) / len(v))


def unit(i: int, value: float = 1.0) -> np.ndarray:
    """A vector of 8 zeros with ``value`` at ``i``."""
    v = np.zeros(8)
    v[i] = value
    return v


# ---------------------------------------------------------------------- a run of known errors
# The demonstrator stands still; the imitator's joints move away from it along a fixed vector
# (demonstrator - imitator = -e * (k + 1) / n at step k of n), so an action's final error is
# RMS(e), its largest joint error max|e|, and its average RMS(e) * (n + 1) / (2 n).  At test
# e is TEST_ERRORS[word] (x 1.5 in replication 1, x 2 in 2); in training that x (7 - epoch),
# the epoch counted across stages as the default plan's 2 epochs a stage count it.
TEST_ERRORS = {
    "CLOSE_LEFT_ARM": unit(0, 0.15),  # RMS 0.053 within the tolerance, one joint 0.15 beyond
    "CLOSE_RIGHT_ARM": np.full(8, 0.05),  # every joint within: success
    "MOVE_FORWARD": unit(6, -0.2),  # a negative joint error 0.2 beyond the tolerance
    "GRAB": np.array([0.06, -0.06, 0.06, -0.06, 0, 0, 0, 0]),  # within: success
    "CARRY": np.full(8, 0.3),  # every joint beyond
}
REPLICATION_SCALE = (1.0, 1.5, 2.0)


def error_vector(a: Action) -> np.ndarray:
    """e of ``a``'s action (see above); a recall stands at rest (e = 0)."""
    if a.phase == "recall":
        return np.zeros(8)
    e = TEST_ERRORS[a.word] * REPLICATION_SCALE[a.replication]
    if a.stage == "TEST":
        return e
    return e * (7 - global_epoch(a))


# What the network does at test: GRAB has exactly its defining words' codes on the modules
# they drive (left arm CLOSE_LEFT_ARM's, right arm CLOSE_RIGHT_ARM's) and is unlike every other
# word; CARRY's codes are its own.  Replication 1's network is replication 0's with hidden unit
# 0's sign flipped and the right arm's two units swapped: the same function, relabelled.
TEST_HIDDEN = {"CLOSE_LEFT_ARM": [.6, -.4, 0, 0, 0, 0, 0, 0],
               "CLOSE_RIGHT_ARM": [0, 0, .3, .7, 0, 0, 0, 0],
               "MOVE_FORWARD": [-.6, .4, -.3, -.7, 0, 0, .5, .5],
               "GRAB": [.6, -.4, .3, .7, 0, 0, 0, 0],
               "CARRY": [-.2, .1, .1, -.3, .9, .9, .5, .5]}
TEST_OUTPUT = {"CLOSE_LEFT_ARM": [.8, .8, 0, 0, 0, 0, 0, 0],
               "CLOSE_RIGHT_ARM": [0, 0, .7, .7, 0, 0, 0, 0],
               "MOVE_FORWARD": [0, 0, 0, 0, 0, 0, .6, .6],
               "GRAB": [.8, .8, .7, .7, 0, 0, 0, 0],
               "CARRY": [.8, .8, .7, .7, 0, 0, .6, .6]}


def relabelled_hidden(word: str, replication: int) -> np.ndarray:
    h = np.array(TEST_HIDDEN[word], float)
    if replication == 1:
        h[0] = -h[0]
        h[[2, 3]] = h[[3, 2]]
    return h


# In training, word i's hidden states lie about the centre 0.3 i on unit 0, alternately
# +s and -s on unit 7, s = 0.4 / 2^(global epoch): each word's dispersion about its centroid
# is s and halves every epoch, the centroids are 0.3 |i - j| apart, and all the variance of the
# states lies in the plane of units 0 and 7.
def spread(global_epoch: int) -> float:
    return 0.4 / 2.0 ** global_epoch


def training_hidden(word: str, global_epoch: int, steps: int) -> np.ndarray:
    h = np.zeros((steps, 8))
    h[:, 0] = 0.3 * list(PAPER_WORDS).index(word)
    h[:, 7] = spread(global_epoch) * np.where(np.arange(steps) % 2 == 0, 1.0, -1.0)
    return h


def global_epoch(a: Action) -> int:
    """The default plan's (2 epochs a stage) global epoch of ``a``."""
    return {"BG": 0, "HG1": 2, "HG2": 4, "TEST": 6}[a.stage] + a.epoch


def known_act(a: Action, steps: int = 4) -> tuple:
    """The run of known answers: errors (``error_vector``), hidden states and outputs as
    above."""
    e = error_vector(a)
    k = (np.arange(steps)[:, None] + 1) / steps
    if a.stage == "TEST":
        hidden, output = relabelled_hidden(a.word, a.replication), TEST_OUTPUT[a.word]
    else:
        hidden, output = training_hidden(a.word, global_epoch(a), steps), np.zeros(8)
    return np.zeros(8), e * k, hidden, output
