"""What docs/INTERFERENCE.md reads from the talk and training logs (numpy, one log at a time).

- ``tests_by_epoch``: every test of a talk log, keyed by the teaching epochs logged before it,
  with the network's output (constant through a test: nothing learns) and the final error of
  every joint, demonstrator minus imitator.
- ``shared_updates``: the change each learning trial made to the weights every word shares,
  recomputed from the logged steps alone.  With o the logged output, e = target - o the logged
  error, h the logged hidden activations and lr the logged learning rate, one backprop step
  moves output bias i by lr * e_i * (1 - o_i^2) / 2 and the weight from hidden unit k by that
  times h_k (learner/network.py), so a trial's sums are exact up to the log's float32.  (The
  hidden biases' change needs the output weights, which a log does not carry: the checkpoint
  saved after a session gives it.)
- ``bg_errors``: the basic words' final posture errors per stage and epoch, from ``/trial``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from grounding.learner.lexicon import Lexicon
from grounding.logging.reader import LogData, read_log
from grounding.logging.schema import PHASE_CODE, STAGE_CODE

TEST = PHASE_CODE["test"]
TRANSFER = PHASE_CODE["transfer"]


@dataclass
class Test:
    word: str
    epochs: int  # teaching epochs logged before this test
    output: np.ndarray  # (8,)
    final_error: np.ndarray  # (8,) demonstrator - imitator at the last step


def trial_steps(log: LogData, trial) -> np.ndarray:
    first = int(trial["first_step"]) - int(log.steps["step"][0])
    return log.steps[first:first + int(trial["n_steps"])]


def tests_by_epoch(log: LogData) -> list[Test]:
    """The log's tests, in order; ``epochs`` counts the distinct teaching epochs before each."""
    out, seen = [], set()
    for trial in log.trials:
        if trial["phase"] != TEST:
            seen.add((int(trial["stage"]), int(trial["epoch"])))
            continue
        steps = trial_steps(log, trial)
        error = steps["demonstrator_angles"][-1].astype(float) - steps["imitator_angles"][-1]
        out.append(Test(log.words[trial["word"]], len(seen), steps["output"][0].astype(float),
                        error))
    return out


def after_each_epoch(tests: list[Test]) -> dict[int, dict[str, Test]]:
    """Per number of epochs done, the last test of every word (0: before the teaching)."""
    table: dict[int, dict[str, Test]] = {}
    for t in tests:
        table.setdefault(t.epochs, {})[t.word] = t
    return dict(sorted(table.items()))


def learning_trials(log: LogData) -> np.ndarray:
    """The log's trials that learned (every one but the tests), in order."""
    return log.trials[log.trials["phase"] != TEST]


def shared_updates(log: LogData, new_unit: int) -> list[dict]:
    """Per learning trial (``learning_trials``): stage, epoch, whether it was the new word's,
    and the summed change of the output biases (8,) and output weights (8, 8) its steps made."""
    rows = []
    for trial in learning_trials(log):
        steps = trial_steps(log, trial)
        steps = steps[steps["learning_rate"] > 0]
        o, e = steps["output"].astype(float), steps["error"].astype(float)
        delta = steps["learning_rate"][:, None] * e * 0.5 * (1.0 - o * o)  # (steps, 8)
        rows.append({"stage": int(trial["stage"]), "epoch": int(trial["epoch"]),
                     "new": int(trial["word"]) == new_unit,
                     "phase": int(trial["phase"]),
                     "b_out": delta.sum(axis=0),
                     "w_out": delta.T @ steps["hidden"].astype(float)})
    return rows


def bg_errors(path: Path) -> dict[tuple[str, int], float]:
    """Mean final posture error of the basic words' trials, per (stage, epoch)."""
    log = read_log(path)
    lexicon = Lexicon.from_toml(log.metadata["lexicon"]["toml"])
    basic = np.array([w.unit for w in lexicon.by_level(0)])
    names = {code: name for name, code in STAGE_CODE.items()}
    tr = log.trials[np.isin(log.trials["word"], basic) & (log.trials["phase"] != TEST)]
    out: dict[tuple[str, int], list[float]] = {}
    for row in tr:
        key = (names[int(row["stage"])], int(row["epoch"]))
        out.setdefault(key, []).append(float(row["final_posture_error"]))
    return {k: float(np.mean(v)) for k, v in out.items()}
