"""Helpers of the tests of one action in process (test_mutants_episode.py,
test_step_io.py): a short action of the tiny lexicon, a sink that keeps what it is given, and
every world's actions through pybullet's Python functions."""

from __future__ import annotations

import numpy as np

from grounding.config.experiment import load_config
from grounding.learner.action import TrialContext
from grounding.learner.episode import Session
from grounding.learner.lexicon import Lexicon
from grounding.learner.replication import new_network
from grounding.logging.step_records import StepRecorder
from grounding.sim.stepio.capi import CapiStepIO

TINY = Lexicon.load("tiny")
STEPS = 20


class Keep:
    """A StepSink that keeps what it is given."""

    def __init__(self):
        self.blocks, self.times, self.trials, self.trial_times = [], [], [], []

    def write_steps(self, steps, log_time_ns):
        self.blocks.append(steps.copy())
        self.times.append(np.array(log_time_ns))

    def write_trial(self, trial, log_time_ns):
        self.trials.append(trial.copy())
        self.trial_times.append(log_time_ns)

    def close(self):
        pass

    def steps(self):
        return np.concatenate(self.blocks)


def config(**sim):
    return load_config(preset="learning", overrides={
        "curriculum": {"steps_per_action": STEPS}, **({"sim": sim} if sim else {})})


def session(world, cfg=None, seed=0, log_steps=True, **kwargs):
    """A session of a fresh network of ``seed`` whose records go to a Keep sink (every
    step's, with ``log_steps``; the trials' always)."""
    cfg = cfg or config()
    net = new_network(cfg, np.random.default_rng(seed))
    sink = Keep()
    recorder = StepRecorder(sink, time_step=cfg.sim.time_step, steps=log_steps)
    return Session(world, net, TINY, cfg, recorder, **kwargs), sink


def ctx(stage="BG", word="CLOSE_LEFT_ARM", epoch=2, trial=1):
    return TrialContext(stage, epoch, trial, word)


def python_loop(monkeypatch) -> None:
    """Every world's actions through pybullet's Python functions (sim/stepio/pyapi.py), where
    a patch reaches every step; the C API's loop gives the same data (tests/test_step_io.py)."""
    monkeypatch.setattr(CapiStepIO, "_steps", lambda self, *args: self._python._steps(*args))
