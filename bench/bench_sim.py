"""Physics and control-loop throughput, measured in one run so the ratios mean something.

    python bench/bench_sim.py [--steps N] [--repeat R]

Prints, for both wheel contact shapes: bare stepping of the two-robot world with its objects,
stepping with the readout and motor commands of both robots (the demonstrator performing its
programs), and the imitator's control loop (physics, readout, network, imitation, no step log)
as a ratio of bare stepping.  Each figure is the best of R repeats (the machine is shared and
noisy).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from grounding.learner.config import ExperimentConfig
from grounding.learner.lexicon import Lexicon
from grounding.learner.network import Network
from grounding.learner.session import Session, TrialContext
from grounding.logging.sink import NullSink
from grounding.sim.config import SimConfig
from grounding.sim.demonstrator import BASIC_PROGRAMS, combined_program
from grounding.sim.world import World

WORDS = list(BASIC_PROGRAMS)


def bare(world: World, steps: int) -> float:
    world.reset()
    t = time.perf_counter()
    for _ in range(steps):
        world.step()
    return steps / (time.perf_counter() - t)


def with_io(world: World, steps: int) -> float:
    """Both robots read and commanded every step, the demonstrator running its programs."""
    programs = [combined_program([w]) for w in WORDS]
    n = 0
    t = time.perf_counter()
    while n < steps:
        for prog in programs:
            world.reset()
            for cmd in prog:
                world.angles_list(0)
                world.angles_list(1)
                world.command(0, cmd)
                world.command(1, -cmd)
                world.step()
            n += len(prog)
    return n / (time.perf_counter() - t)


def control_loop(world: World, steps: int) -> float:
    """The BG imitation loop exactly as training runs it, with no step log."""
    cfg = ExperimentConfig()
    lexicon = Lexicon.load()
    net = Network.initial(np.random.default_rng(0))
    session = Session(world, net, lexicon, cfg, NullSink(), log_steps=False)
    n = 0
    t = time.perf_counter()
    while n < steps:
        for i, word in enumerate(WORDS):
            session.imitate(TrialContext("BG", 0, i, word), 0.05)
            n += cfg.curriculum.steps_per_action
    return n / (time.perf_counter() - t)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    print(f"{'wheels':9s} {'bare steps/s':>13s} {'+ io steps/s':>13s} {'loop steps/s':>13s} "
          f"{'io/bare':>8s} {'loop/bare':>10s}")
    for shape in ("sphere", "cylinder"):
        with World(SimConfig(wheel_collision=shape)) as world:
            b = max(bare(world, args.steps) for _ in range(args.repeat))
            io = max(with_io(world, args.steps) for _ in range(args.repeat))
            loop = max(control_loop(world, args.steps) for _ in range(args.repeat))
        default = " (default)" if shape == SimConfig().wheel_collision else ""
        print(f"{shape:9s} {b:13.0f} {io:13.0f} {loop:13.0f} {io / b:8.2f} {loop / b:10.2f}"
              f"{default}")


if __name__ == "__main__":
    main()
