"""Physics and control-loop throughput, measured in one run so the ratios mean something.

    python bench/bench_sim.py [--steps N] [--repeat R]

Prints, for the default world and the two departures measured both ways (the paper's cylinder
wheels; the former 10 solver iterations): bare stepping of the two-robot world with its
objects, stepping with the readout and motor commands of both robots (the demonstrator
performing its programs), and the imitator's control loop (physics, readout, network,
imitation, no step log) as a ratio of bare stepping of the same world: with the demonstrator
performing live in every trial against bare stepping of both robots, and replaying its
recordings (the default, sim.demonstrator_replay), whose world has the demonstrator asleep,
against bare stepping of that world.  Each figure is the best
of R repeats (the machine is shared and noisy)."""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from grounding.learner.config import ExperimentConfig
from grounding.learner.episode import Session, TrialContext
from grounding.learner.lexicon import Lexicon
from grounding.learner.network import Network
from grounding.logging.sink import NullSink
from grounding.sim.config import SimConfig
from grounding.sim.demonstrator import BASIC_PROGRAMS, combined_program
from grounding.sim.world import World

WORDS = list(BASIC_PROGRAMS)


def bare(world: World, steps: int, demonstrator_asleep: bool = False) -> float:
    world.reset()
    if demonstrator_asleep:  # the world a replaying loop steps (sim.demonstrator_replay)
        world.pause(0)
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


def control_loop(world: World, steps: int, replay: bool) -> float:
    """The BG imitation loop exactly as training runs it, with no step log; ``replay``: the
    demonstrator replays its recordings (the default) or performs live every trial."""
    cfg = ExperimentConfig(sim=dataclasses.replace(world.config, demonstrator_replay=replay))
    lexicon = Lexicon.load()
    net = Network.initial(np.random.default_rng(0))
    session = Session(world, net, lexicon, cfg, NullSink(), log_steps=False)
    for i, word in enumerate(WORDS):  # the recordings are made once, before the clock
        session.imitate(TrialContext("BG", 0, i, word), 0.05)
    n = 0
    t = time.perf_counter()
    while n < steps:
        for i, word in enumerate(WORDS):
            session.imitate(TrialContext("BG", 0, i, word), 0.05)
            n += cfg.curriculum.steps_per_action
    return n / (time.perf_counter() - t)


VARIANTS = {  # name: the world's config
    "sphere wheels, 4 iterations (default)": SimConfig(),
    "cylinder wheels, 4 iterations": SimConfig(wheel_collision="cylinder"),
    "sphere wheels, 10 iterations": SimConfig(solver_iterations=10),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    print(f"{'world':38s} {'bare':>7s} {'+ io':>7s} {'live':>7s} {'asleep':>7s} {'loop':>7s} "
          f"{'io/bare':>8s} {'live/bare':>10s} {'loop/asleep':>12s}   (steps/s)")
    for name, config in VARIANTS.items():
        with World(config) as world:
            bare(world, args.steps)  # warm-up: a process's first thousands of steps run slow
            b = max(bare(world, args.steps) for _ in range(args.repeat))
            io = max(with_io(world, args.steps) for _ in range(args.repeat))
            live = max(control_loop(world, args.steps, False) for _ in range(args.repeat))
            asleep = max(bare(world, args.steps, True) for _ in range(args.repeat))
            loop = max(control_loop(world, args.steps, True) for _ in range(args.repeat))
        print(f"{name:38s} {b:7.0f} {io:7.0f} {live:7.0f} {asleep:7.0f} {loop:7.0f} "
              f"{io / b:8.2f} {live / b:10.2f} {loop / asleep:12.2f}")
    print("bare: both robots awake and idle; + io: both read and commanded every step, the "
          "demonstrator running\nits programs; live: the imitation loop with the demonstrator "
          "performing live in every trial;\nasleep: bare stepping with the demonstrator asleep; "
          "loop: the imitation loop replaying the\ndemonstrator's recordings (the default, "
          "sim.demonstrator_replay), which steps that world")


if __name__ == "__main__":
    main()
