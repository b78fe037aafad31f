"""The paper experiment against its physics floor, in one run.

    python bench/bench_experiment.py [--replications 10] [--bare-steps N] [--repeat R] [--keep RUN]

The floor of an experiment is its physics (DESIGN.md, "Performance budget"): the number of
physics steps it takes times the bare step time of the world it steps, divided by the cores.
This script measures, one after the other on the same machine:

1. the bare step time: ``stepSimulation`` alone, in the world training steps (the demonstrator
   asleep and replayed, the imitator awake), best of R;
2. the physics steps of one replication of the config, counted by running it in this process
   with pybullet's ``stepSimulation`` wrapped (and no log), which also gives that
   replication's training rate in one process;
3. ``grounding run --replications N`` as a user runs it, in a subprocess: the training time
   (``summary.json``'s ``elapsed_s``) and the wall time of the whole command, report and replay
   included.

It prints the floor, the training time and their ratio (the budget: at most 1.4).  ``--keep RUN``
keeps the run of step 3 in a new folder RUN (for ``bench_scan.py --from RUN``, which then reads
a real 10-replication paper run rather than a fake one).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pybullet

from grounding.learner import kernels
from grounding.learner.config import load_config
from grounding.learner.curriculum import load_lexicon
from grounding.learner.replication import run_replication
from grounding.logging.sink import NullSink
from grounding.sim.world import World


def bare_step_time(config, steps: int, repeat: int, warm=None) -> float:
    """Seconds per ``stepSimulation`` of the world a training step steps.  ``warm()``, if
    given, is called once the process is warmed up, before the timed rounds (to start several
    processes' timings together)."""
    best = float("inf")
    with World(config.sim) as world:
        for k in range(repeat + 1):  # the first round warms the process up
            if k == 1 and warm is not None:
                warm()
            world.reset()
            if config.sim.demonstrator_replay:
                world.pause(0)
            t = time.perf_counter()
            for _ in range(steps):
                world.step()
            if k:
                best = min(best, (time.perf_counter() - t) / steps)
    return best


def physics_steps(config) -> tuple[int, int, float]:
    """(physics steps, logged control steps, seconds) of replication 0, counted in-process."""
    count = [0]
    real, real_loop = pybullet.stepSimulation, kernels.action_loop

    def counting(*args, **kwargs):
        count[0] += 1
        return real(*args, **kwargs)

    def counting_loop(*args):  # the compiled loop (sim/direct.py): a physics step per step
        done, code = real_loop(*args)
        count[0] += done
        return done, code

    pybullet.stepSimulation, kernels.action_loop = counting, counting_loop
    try:
        t = time.perf_counter()
        result, _ = run_replication(config, load_lexicon(config), 0, NullSink(),
                                    log_steps=False)
        seconds = time.perf_counter() - t
    finally:
        pybullet.stepSimulation, kernels.action_loop = real, real_loop
    return count[0], result.steps, seconds


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--replications", type=int, default=10)
    ap.add_argument("--bare-steps", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="config override for every part (e.g. sim.motor=torque)")
    ap.add_argument("--keep", type=Path, metavar="RUN",
                    help="keep the timed run in this new folder (default: a temporary one)")
    args = ap.parse_args()
    if args.keep and args.keep.exists():
        sys.exit(f"bench_experiment.py: {args.keep} exists; the run needs a new folder")
    from grounding.core.config import parse_overrides

    config = load_config(overrides=parse_overrides(args.set))
    cores = os.cpu_count() or 1
    step_time = bare_step_time(config, args.bare_steps, args.repeat)
    n_physics, n_logged, one_rep = physics_steps(config)
    with tempfile.TemporaryDirectory() as tmp:
        out = args.keep or Path(tmp) / "run"
        cmd = [sys.executable, "-m", "grounding.cli.main", "run", "--quiet",
               "--replications", str(args.replications), "--out", str(out)]
        for item in args.set:
            cmd += ["--set", item]
        t = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        wall = time.perf_counter() - t
        summary = json.loads((out / "summary.json").read_text())
    training = summary["elapsed_s"]
    floor = n_physics * args.replications * step_time / min(cores, args.replications)
    print(f"bare step of the world stepped : {step_time * 1e6:8.1f} us "
          f"({1 / step_time:,.0f} steps/s, best of {args.repeat})")
    print(f"physics steps per replication  : {n_physics:,} "
          f"({n_logged:,} logged control steps)")
    print(f"one replication in one process : {one_rep:8.1f} s "
          f"= {one_rep / (n_physics * step_time):.2f} x its floor")
    print(f"floor, {args.replications} replications on {cores} cores: {floor:8.1f} s")
    print(f"training (summary.json)        : {training:8.1f} s "
          f"= {training / floor:.2f} x the floor (budget <= 1.4)")
    alone = one_rep * args.replications / min(cores, args.replications)
    print(f"  against {args.replications} unlogged replications at the one-process rate: "
          f"{training / alone:.2f} x {alone:.1f} s (the log, {cores} loops sharing the machine, "
          f"worker start-up)")
    print(f"`grounding run --replications {args.replications}`, whole command: {wall:8.1f} s "
          f"(report and replay included)")


if __name__ == "__main__":
    main()
