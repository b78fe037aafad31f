"""One replication as one side of a logging comparison, alone or side by side with others.

    python bench/log_sides.py SIDE [--epochs BG HG1 HG2]          # one replication
    python bench/log_sides.py SIDE SIDE ... [--epochs BG HG1 HG2]   # side by side

A side is ``off`` (``--log off``), ``null`` (every step's record made, into a NullSink: the
pose readout and the fills without a file) or ``mcap`` (the MCAP writer, as ``--log steps``).

Alone, it is a command for ``tools/sliced.py``, which times processes in turns, e.g.
``python tools/sliced.py -- python bench/log_sides.py off -- python bench/log_sides.py off``
for the place-in-the-turns effect (README, "Benchmarks"): each side's time includes its
start-up.

Given several sides, it runs them in one process, each with its own world and network, one
trial each in turn, and prints each side's thread time: a slow spell of the host or a process's
luck with its memory then meets every side.  The chunk thread of an ``mcap`` side runs beside
all of them, so its cost is shared out, not charged to its side: this measures the training
thread's own work, which bench_logged.py cannot resolve below a few per cent.
"""

from __future__ import annotations

import argparse
import contextlib
import tempfile
import time
from pathlib import Path

import numpy as np

from grounding.config.experiment import load_config
from grounding.learner.curriculum import learning_rate, trials
from grounding.learner.episode import Session
from grounding.learner.lexicon import Lexicon
from grounding.learner.replication import (
    new_network,
    open_world,
    replication_seed,
    run_replication,
)
from grounding.logging.sink import NullSink
from grounding.logging.step_records import StepRecorder
from grounding.logging.writer import McapLogWriter
from grounding.sim.urdf import robot_urdf

SIDES = ("off", "null", "mcap")


def add_epochs(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--epochs", type=int, nargs=3, default=[10, 20, 30],
                    metavar=("BG", "HG1", "HG2"), help="the curriculum's epochs per stage")


def epochs_config(epochs: list[int]):
    """The default config with the curriculum cut to ``epochs`` (BG, HG1, HG2)."""
    bg, hg1, hg2 = epochs
    return load_config(overrides={"curriculum": {"bg_epochs": bg, "hg1_epochs": hg1,
                                                 "hg2_epochs": hg2}})


def sink_of(side: str, folder: Path, k: int):
    """The side's sink and whether its steps are logged."""
    if side == "mcap":
        return McapLogWriter(folder / f"side-{k}.mcap", urdf=robot_urdf(), words=[],
                             metadata={}), True
    return NullSink(), side == "null"


def side_by_side(sides: list[str], config, lexicon, folder: Path) -> list[float]:
    """Thread seconds of each side's trials, the sides taking one trial each in turn."""
    seed, cur = replication_seed(config.seed, 0), config.curriculum
    with contextlib.ExitStack() as stack:  # on the way out: sessions, sinks, worlds
        runs = []
        for k, side in enumerate(sides):
            rng = np.random.default_rng(seed)
            network = new_network(config, rng)
            world = stack.enter_context(open_world(config))
            sink, logged = sink_of(side, folder, k)
            stack.enter_context(sink)
            session = stack.enter_context(
                Session(world, network, lexicon, config,
                        StepRecorder(sink, time_step=config.sim.time_step, steps=logged)))
            runs.append((session, iter(trials(lexicon, cur, rng))))
        spent = [0] * len(runs)
        ended = False
        while not ended:
            for k, (session, curriculum) in enumerate(runs):
                start = time.thread_time_ns()
                trial = next(curriculum, None)
                if trial is None:
                    ended = True
                    break
                session.trial(trial, learning_rate(trial, cur))
                spent[k] += time.thread_time_ns() - start
    return [ns / 1e9 for ns in spent]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("sides", nargs="+", choices=SIDES, metavar="SIDE",
                    help=f"one of {', '.join(SIDES)}")
    add_epochs(ap)
    args = ap.parse_args()
    config, lexicon = epochs_config(args.epochs), Lexicon.load()
    with tempfile.TemporaryDirectory() as tmp:
        if len(args.sides) == 1:
            sink, logged = sink_of(args.sides[0], Path(tmp), 0)
            with sink:
                run_replication(config, lexicon, 0,
                                StepRecorder(sink, time_step=config.sim.time_step, steps=logged))
            return
        spent = side_by_side(args.sides, config, lexicon, Path(tmp))
    epochs = "/".join(map(str, args.epochs))
    print(f"side by side at {epochs} epochs, thread time of each side's trials:")
    for side, s in zip(args.sides, spent, strict=True):
        print(f"  {side:5s} {s:8.3f} s   {s / spent[0]:.4f} x the first")


if __name__ == "__main__":
    main()
