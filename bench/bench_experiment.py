"""The paper experiment against its physics floor, in one run.

    python bench/bench_experiment.py [--replications 10] [--bare-steps N] [--repeat R]
                                     [--turns A B] [--no-control] [--no-alone] [--keep RUN]

The floor of an experiment is its physics (docs/ARCHITECTURE.md, "Performance budget"): the number
of
physics steps it takes times the bare step time of the world it steps, divided by the cores.
This script measures, one after the other on the same machine:

1. the bare step time: ``stepSimulation`` alone, in the world training steps (the demonstrator
   asleep and replayed, the imitator awake), best of R;
2. the physics steps of one replication of the config, run in this process without a log: the
   world counts and times its own steps (sim/physics_clock.py), which also gives that
   replication's training rate in one process against its own physics;
3. ``grounding run --replications N`` as a user runs it, in a subprocess: the training time
   (``summary.json``'s ``elapsed_s``) and the wall time of the whole command, report and replay
   included.  It runs in turns (tools/sliced.py) with a process that does nothing but bare
   steps of that world: A seconds the run, B seconds bare physics (default 5 and 0.5), the
   other stopped.  That gives the bare step time *beside* the run, in the spells of the shared
   host it met: on this VM a core's speed moves by 10-20 % over minutes (step 1's best-of-R
   figure ran at 68-78 us across one day's runs, and once the bare turns beside a run came
   out at 82.5 us against 68.8 us just before it), more than the budget's margin.
   The run's own clocks count the bare turns too; the turns that fell within its training
   (from its config.toml to its summary.json) are taken off.
4. the control, unless ``--no-control``: the same run with ``--log off``, in the same turns
   (A seconds each), so the log's share of the training time is measured in the same spells;
5. unless ``--no-alone``, the run once more, alone (not in turns: a stopped process's clock
   runs on, so the physics it times would count the stops): its floor is its own physics, the
   seconds its workers' physics steps took where they ran, over the cores.  A training world's
   step costs more than an idle one's (its arms swing and press, bench_sim.py's in-loop
   column), so this is the floor of the world as it is stepped; and the two are measured in the
   same processes at the same moments, so the host's drift cancels out of their ratio.  (Two
   busy cores make each one's physics a few per cent slower than one busy core does:
   bench_scaling.py's machine ceiling; that is inside this floor.)

It prints the floor, the training time and their ratio (the budget: at most 1.4), with the
bare step beside the run and, for comparison, with step 1's; then the run alone against its
own physics.  (The run's log is written back
to disk by the kernel in the bare turns too: bench_logged.py measures the log's own cost.)
``--keep RUN`` keeps the run of step 3 in a new folder RUN (for ``bench_scan.py --from RUN``,
which then reads a real 10-replication paper run rather than a fake one).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pybullet

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))  # fakes, sliced
from sliced import last_json, run_sliced, stop_here  # noqa: E402

from grounding.config.experiment import load_config
from grounding.learner.curriculum import load_lexicon
from grounding.learner.replication import run_replication
from grounding.sim.world import World


def _as_training_starts(world, config) -> None:
    """The world as an action of training steps it: reset, the replayed demonstrator asleep."""
    world.reset()
    if config.sim.demonstrator_replay:
        world.pause(0)


def bare_steps(world, steps: int) -> None:
    """``steps`` calls of pybullet's stepSimulation and nothing else: not ``World.step``,
    which times each step for the run's physics clock (sim/physics_clock.py)."""
    step, client = pybullet.stepSimulation, world.client
    for _ in range(steps):
        step(physicsClientId=client)


def bare_step_time(config, steps: int, repeat: int, warm=None) -> float:
    """Seconds per ``stepSimulation`` of the world a training step steps.  ``warm()``, if
    given, is called once the process is warmed up, before the timed rounds (to start several
    processes' timings together)."""
    best = float("inf")
    with World(config.sim) as world:
        for k in range(repeat + 1):  # the first round warms the process up
            if k == 1 and warm is not None:
                warm()
            _as_training_starts(world, config)
            t = time.perf_counter()
            bare_steps(world, steps)
            if k:
                best = min(best, (time.perf_counter() - t) / steps)
    return best


def bare_stepping(config, steps: int) -> None:
    """The bare side of the turns: stopped, warmed up, until its first turn; then bare steps
    (a reset every ``steps``, as bare_step_time's rounds) until SIGTERM, and their number on
    stdout."""
    ended = []
    signal.signal(signal.SIGTERM, lambda *_: ended.append(True))
    done = 0
    with World(config.sim) as world:
        for k in range(-1, 1 << 62):
            _as_training_starts(world, config)
            if k < 0:  # the warm-up round
                bare_steps(world, steps)
                stop_here()
                continue
            step, client = pybullet.stepSimulation, world.client  # as bare_steps does
            for _ in range(steps):
                step(physicsClientId=client)
                done += 1
                if ended:
                    print(json.dumps({"steps": done}), flush=True)
                    return


def run_command(args, out: Path, *extra: str) -> list[str]:
    """``grounding run`` of the benchmark's experiment, as a user types it, into ``out``."""
    cmd = [sys.executable, "-m", "grounding.cli.main", "run", "--quiet",
           "--replications", str(args.replications), "--out", str(out), *extra]
    for item in args.set:
        cmd += ["--set", item]
    return cmd


def own_training(folder: Path, turns: dict, name: str) -> float:
    """A run's training time (its summary.json's, from its config.toml's writing to its
    summary's) less the other commands' turns that fell inside it."""
    summary = json.loads((folder / "summary.json").read_text())
    began, ended = ((folder / f).stat().st_mtime for f in ("config.toml", "summary.json"))
    return summary["elapsed_s"] - sum(t.within(began, ended) for other, t in turns.items()
                                      if other != name)


def physics_steps(config) -> tuple[int, int, float, float]:
    """(physics steps, logged control steps, seconds, seconds of physics) of replication 0 in
    this process, unlogged; the world counts and times its physics steps itself
    (sim/physics_clock.py)."""
    t = time.perf_counter()
    result, _ = run_replication(config, load_lexicon(config), 0)
    seconds = time.perf_counter() - t
    return result.physics_steps, result.steps, seconds, result.physics_s


def run_alone(args, out: Path) -> tuple[dict, float]:
    """The run once more, alone on the machine: its summary and the command's wall time."""
    t = time.perf_counter()
    subprocess.run(run_command(args, out), check=True, stdout=subprocess.DEVNULL)
    return json.loads((out / "summary.json").read_text()), time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--replications", type=int, default=10)
    ap.add_argument("--bare-steps", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="config override for every part (e.g. sim.motor=torque)")
    ap.add_argument("--turns", type=float, nargs=2, default=[5.0, 0.5], metavar=("A", "B"),
                    help="seconds of the run's turns and of the bare turns (default 5 0.5)")
    ap.add_argument("--no-control", dest="control", action="store_false",
                    help="skip the control: the same run with --log off, in the same turns")
    ap.add_argument("--no-alone", dest="alone", action="store_false",
                    help="skip the run alone, whose floor is its own physics timed in place")
    ap.add_argument("--bare-child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--keep", type=Path, metavar="RUN",
                    help="keep the timed run in this new folder (default: a temporary one)")
    args = ap.parse_args()
    if args.keep and args.keep.exists():
        sys.exit(f"bench_experiment.py: {args.keep} exists; the run needs a new folder")
    from grounding.core.config import parse_overrides

    config = load_config(overrides=parse_overrides(args.set))
    if args.bare_child:
        bare_stepping(config, args.bare_steps)
        return
    cores = os.cpu_count() or 1
    step_time = bare_step_time(config, args.bare_steps, args.repeat)
    n_physics, n_logged, one_rep, one_physics = physics_steps(config)
    with tempfile.TemporaryDirectory() as tmp:
        out, off = args.keep or Path(tmp) / "run", Path(tmp) / "off"
        bare = [sys.executable, __file__, "--bare-child", "--bare-steps", str(args.bare_steps)]
        for item in args.set:
            bare += ["--set", item]
        commands = {"run": run_command(args, out), "bare": bare}
        if args.control:
            commands["off"] = run_command(args, off, "--log", "off")
        run_turn, bare_turn = args.turns
        turns = run_sliced(commands, {"run": run_turn, "off": run_turn, "bare": bare_turn},
                           self_stopping=("bare",), open_ended=("bare",))
        training = own_training(out, turns, "run")
        training_off = own_training(off, turns, "off") if args.control else None
        lone = run_alone(args, Path(tmp) / "alone") if args.alone else None
    wall = turns["run"].seconds
    beside_steps = last_json(turns["bare"].stdout)["steps"]
    beside = turns["bare"].seconds / beside_steps
    per_core = n_physics * args.replications / min(cores, args.replications)
    floor = per_core * beside
    print(f"bare step of the world stepped : {beside * 1e6:8.1f} us "
          f"({1 / beside:,.0f} steps/s, beside the run: {beside_steps:,} steps in "
          f"{len(turns['bare'].spans)} turns)")
    print(f"  before the run, best of {args.repeat}   : {step_time * 1e6:8.1f} us")
    print(f"physics steps per replication  : {n_physics:,} "
          f"({n_logged:,} logged control steps)")
    print(f"one replication in one process : {one_rep:8.1f} s "
          f"= {one_rep / (n_physics * step_time):.2f} x its floor (with the bare step before it)")
    print(f"  its physics, timed in place  : {one_physics:8.1f} s "
          f"({one_physics / n_physics * 1e6:.1f} us a step); the replication "
          f"{one_rep / one_physics:.2f} x its own physics")
    print(f"floor, {args.replications} replications on {cores} cores: {floor:8.1f} s")
    print(f"training (summary.json)        : {training:8.1f} s "
          f"= {training / floor:.2f} x the floor (budget <= 1.4); "
          f"{training / (per_core * step_time):.2f} x with the bare step before the run")
    alone = one_rep * args.replications / min(cores, args.replications)
    print(f"  against {args.replications} unlogged replications at the one-process rate: "
          f"{training / alone:.2f} x {alone:.1f} s (the log, {cores} loops sharing the machine, "
          f"worker start-up)")
    print(f"`grounding run --replications {args.replications}`, whole command: {wall:8.1f} s "
          f"(report and replay included; its own turns)")
    if training_off is not None:
        print(f"control, the same run with --log off, in the same turns: {training_off:.1f} s "
              f"= {training_off / floor:.2f} x the floor; the log's share of training: "
              f"{training / training_off:.2f} x")
    if lone is not None:
        summary, lone_wall = lone
        physics, steps = summary["physics_s"], summary["physics_steps"]
        own_floor = physics / min(cores, args.replications)
        print("the same run alone, its own physics timed in place (sim/physics_clock.py):")
        print(f"  physics of its {steps:,} steps: {physics:8.1f} s "
              f"({physics / steps * 1e6:.1f} us a step, {physics / steps / beside:.2f} x the "
              "bare step beside the turns)")
        print(f"  floor, that over {cores} cores    : {own_floor:8.1f} s")
        print(f"  training (summary.json)      : {summary['elapsed_s']:8.1f} s "
              f"= {summary['elapsed_s'] / own_floor:.2f} x that floor (budget <= 1.4)")
        print(f"  whole command                : {lone_wall:8.1f} s (report and replay included)")


if __name__ == "__main__":
    main()
