"""Physics and control-loop throughput, measured in one run so the ratios mean something.

(The torque row is the paper's literal motor, measured for the issue on the model as printed.)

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
from bench_experiment import bare_steps

from grounding.config.experiment import ExperimentConfig
from grounding.config.sim import SimConfig
from grounding.learner.action import TrialContext
from grounding.learner.episode import Session
from grounding.learner.lexicon import Lexicon
from grounding.learner.network import Network
from grounding.sim import physics_clock
from grounding.sim.demonstrator import BASIC_PROGRAMS, combined_program
from grounding.sim.stepio.pyapi import PythonStepIO
from grounding.sim.world import World

WORDS = list(BASIC_PROGRAMS)


def bare(world: World, steps: int, demonstrator_asleep: bool = False) -> float:
    world.reset()
    if demonstrator_asleep:  # the world a replaying loop steps (sim.demonstrator_replay)
        world.pause(0)
    t = time.perf_counter()
    bare_steps(world, steps)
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


def control_loop(world: World, steps: int, replay: bool, physics: list | None = None,
                 python_io: bool = False) -> float:
    """The BG imitation loop exactly as training runs it, with no step log; ``replay``: the
    demonstrator replays its recordings (the default) or performs live every trial.  Given a
    list ``physics``, also appends the physics' steps/s in that same loop, from the world's
    own clock (sim/physics_clock.py: the loop's own physics, whose robot moves, so that a step
    costs more than an idle one).  ``python_io``: the loop through pybullet's Python
    functions (sim/stepio/pyapi.py), not the C API's compiled one (sim/stepio/capi.py); the
    physics is the same either way."""
    cfg = ExperimentConfig(sim=dataclasses.replace(world.config, demonstrator_replay=replay))
    lexicon = Lexicon.load()
    net = Network.initial(np.random.default_rng(0))
    session = Session(world, net, lexicon, cfg)
    io = world.step_io
    for i, word in enumerate(WORDS):  # the recordings are made once, before the clock
        session.imitate(TrialContext("BG", 0, i, word), 0.05)
    if python_io:
        world.step_io = PythonStepIO(world)
    try:
        n = 0
        clock = world.clock.copy()
        t = time.perf_counter()
        while n < steps:
            for i, word in enumerate(WORDS):
                session.imitate(TrialContext("BG", 0, i, word), 0.05)
                n += cfg.curriculum.steps_per_action
        rate = n / (time.perf_counter() - t)
        spent = world.clock - clock
    finally:
        world.step_io = io
    if physics is not None:
        physics.append(spent[physics_clock.STEPS] / (spent[physics_clock.TOTAL_NS] / 1e9))
    return rate


VARIANTS = {  # name: the world's config
    "servo, sphere wheels, 4 iterations (default)": SimConfig(),
    "servo, cylinder wheels, 4 iterations": SimConfig(wheel_collision="cylinder"),
    "servo, sphere wheels, 10 iterations": SimConfig(solver_iterations=10),
    "torque (the paper's force; 10 iterations)": SimConfig(motor="torque"),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    print(f"{'world':46s} {'bare':>7s} {'+ io':>7s} {'live':>7s} {'asleep':>7s} "
          f"{'in-loop':>8s} {'py-loop':>8s} {'loop':>7s} {'live/bare':>10s} "
          f"{'py-loop/asleep':>15s} {'loop/asleep':>12s} {'loop/in-loop':>13s}   (steps/s)")
    for name, config in VARIANTS.items():
        with World(config) as world:
            bare(world, args.steps)  # warm-up: a process's first thousands of steps run slow
            control_loop(world, args.steps, True)  # and the compiled kernels load
            b = max(bare(world, args.steps) for _ in range(args.repeat))
            io = max(with_io(world, args.steps) for _ in range(args.repeat))
            live = max(control_loop(world, args.steps, False) for _ in range(args.repeat))
            asleep = max(bare(world, args.steps, True) for _ in range(args.repeat))
            py_loop = max(control_loop(world, args.steps, True, python_io=True)
                          for _ in range(args.repeat))
            physics: list[float] = []
            rounds = [(control_loop(world, args.steps, True, physics), physics[-1])
                      for _ in range(args.repeat)]
            loop, in_loop = max(rounds)  # the fastest round, and its own physics
        print(f"{name:46s} {b:7.0f} {io:7.0f} {live:7.0f} {asleep:7.0f} {in_loop:8.0f} "
              f"{py_loop:8.0f} {loop:7.0f} {live / b:10.2f} {py_loop / asleep:15.2f} "
              f"{loop / asleep:12.2f} {loop / in_loop:13.2f}")
    print("bare: both robots awake and idle; + io: both read and commanded every step, the "
          "demonstrator running\nits programs; live: the imitation loop with the demonstrator "
          "performing live in every trial;\nasleep: bare stepping with the demonstrator asleep "
          "(the world a training step steps, idle);\nin-loop: the physics alone of that world "
          "as the loop steps it (its robot moving), timed in place by the world's clock in "
          "the loop's fastest round;\nloop: the imitation "
          "loop replaying the demonstrator's recordings (the default, sim.demonstrator_replay),"
          "\ncompiled with its I/O through pybullet's C API (sim/stepio/capi.py, the default); "
          "py-loop: the same loop\nthrough pybullet's Python functions (same data to the "
          "bit).\n"
          "loop/asleep is the control loop against bare stepping of the world it steps; "
          "loop/in-loop against the physics it cannot avoid.")


if __name__ == "__main__":
    main()
