"""Scaling of independent replications: 1 process, 2 processes, Ray workers, in one run.

    python bench/bench_scaling.py [--replications 4] [--bg-epochs 50] [--hg-epochs 25]
                                  [--steps-per-action 100] [--repeat 3] [--bare-steps N]
                                  [--no-ray] [--quick]

The same replications (the paper's config with its BG stage whole and HG1 and HG2 cut to 25
epochs: 179k steps, a quarter of a paper replication's; every step logged, as a sweep runs
them) go through the sweep's engines: the local spawn pool with 1 and with 2 workers, and a
local Ray instance with num_cpus=2; and, as the control that tells the log's share of a lost
speed-up from the machine's (two physics loops sharing a memory system), the local pool again
with ``--log off``; and, as the machine's own ceiling, bare stepping of the world a training
step steps (bench_experiment's floor) in one process and in two at once, timed inside each
(no start-up): what two physics loops sharing these cores and this memory system give, before
any of the project's code runs.  Each wall time counts everything a sweep pays per task
(worker start-up and imports included); Ray's own start-up (``ray.init``) is printed apart.
Each figure is the best of ``--repeat`` rounds that alternate the settings.
Speed-ups are against the 1-process time of this same run (the control's against its own),
and the results of every logged engine are checked to be identical (2 cores give
~1.95x).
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

from grounding.config.experiment import load_config
from grounding.core.errors import GroundingError
from grounding.core.runfolder import seeded
from grounding.experiment.engines import connect_ray, ray_module, run_local, run_ray
from grounding.experiment.runner import Job
from grounding.experiment.runner import replicate as run_task
from grounding.learner.curriculum import load_lexicon

# (row name, log level, workers), run in this order in every round
LOCAL = (("local pool", "steps", 1), ("local pool", "steps", 2),
         ("local pool, --log off", "off", 1), ("local pool, --log off", "off", 2))


def jobs_for(config, n: int, folder: Path, log: str = "steps") -> list[tuple[int, Job]]:
    lexicon = load_lexicon(config).to_toml()
    return [(i, Job(config, lexicon, i, str(folder), log)) for i in range(n)]


def timed(engine, items, width) -> tuple[float, dict[int, dict]]:
    results: dict[int, dict] = {}

    def keep(key, job, result):
        results[key] = result

    t = time.perf_counter()
    (run_ray if engine == "ray" else run_local)(items, width if engine != "ray" else 0, keep,
                                                 run_task)
    return time.perf_counter() - t, results


def start_up() -> float:
    """A worker's one-time cost, as a spawned process pays it: the interpreter, the imports
    of a replication and a world built (best of 3)."""
    code = ("from grounding.experiment.runner import replicate\n"
            "from grounding.sim.world import World\nWorld().close()")
    best = float("inf")
    for _ in range(3):
        t = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)
        best = min(best, time.perf_counter() - t)
    return best


def bare_rates(workers: int, steps: int) -> list[float]:
    """Bare physics steps/s of each of ``workers`` processes stepping at once: the floor's
    world and step (bench_experiment.bare_step_time), each timed inside itself, so start-up
    and imports are not counted, and all timed together (each waits, warmed up, for the
    others), so that no process times its steps while another is still starting."""
    code = ("import sys; sys.path.insert(0, sys.argv[1]); from bench_experiment import "
            "bare_step_time; from grounding.config.experiment import load_config\n"
            "def warm(): print('ready', flush=True); sys.stdin.readline()\n"
            "print(1 / bare_step_time(load_config(), int(sys.argv[2]), 1, warm), flush=True)")
    here = str(Path(__file__).resolve().parent)
    procs = [subprocess.Popen([sys.executable, "-c", code, here, str(steps)],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
             for _ in range(workers)]
    for p in procs:  # every one warmed up ...
        if p.stdout.readline().strip() != "ready":
            raise SystemExit(f"a bare-physics process failed (exit {p.wait()})")
    for p in procs:  # ... then all go
        p.stdin.write("go\n")
        p.stdin.flush()
    return [float(p.communicate()[0]) for p in procs]


def machine_ceiling(steps: int, repeat: int) -> tuple[float, float, float]:
    """(1-process steps/s, 2-process total steps/s, ratio), each the best of ``repeat``
    alternating rounds."""
    one = two = 0.0
    for _ in range(repeat):
        one = max(one, bare_rates(1, steps)[0])
        two = max(two, sum(bare_rates(2, steps)))
    return one, two, two / one


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--replications", type=int, default=4)
    # Tasks a quarter of a paper replication: a worker's start-up (~1 s) then weighs in a task
    # about twice as much as in a sweep of paper-sized replications (37 s each), not ten times
    # (the 2.8 s tasks of before, when it alone bounded two workers at 1.86x).
    ap.add_argument("--bg-epochs", type=int, default=50)
    ap.add_argument("--hg-epochs", type=int, default=25, help="HG1 and HG2 epochs")
    ap.add_argument("--steps-per-action", type=int, default=100)
    ap.add_argument("--repeat", type=int, default=3,
                    help="rounds; each figure is its best round (the machine is shared)")
    ap.add_argument("--bare-steps", type=int, default=100_000,
                    help="steps of each bare-physics process (the machine's ceiling)")
    ap.add_argument("--no-ray", action="store_true", help="skip the Ray measurement")
    ap.add_argument("--quick", action="store_true", help="tiny sizes: checks that it runs")
    args = ap.parse_args()
    if args.quick:
        args.replications, args.bg_epochs, args.hg_epochs, args.steps_per_action = 2, 1, 1, 10
        args.repeat, args.bare_steps = 1, 2_000
    config = load_config(overrides={"curriculum": {
        "bg_epochs": args.bg_epochs, "hg1_epochs": args.hg_epochs, "hg2_epochs": args.hg_epochs,
        "steps_per_action": args.steps_per_action}})
    n = args.replications
    rows, results = [], {}
    best: dict[tuple[str, int], float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        # rounds alternate the settings, so a slow spell of the shared machine falls on all
        for k in range(args.repeat):
            for name, log, width in LOCAL:  # the --log off rows: the control, nothing logged
                folder = Path(tmp) / f"{log}-{width}-{k}"
                folder.mkdir()
                wall, res = timed("local", jobs_for(config, n, folder, log), width)
                best[(name, width)] = min(wall, best.get((name, width), float("inf")))
                if log == "steps":
                    results[("local", width)] = res
        rows += [(name, width, best[(name, width)], "") for name, _, width in LOCAL]
        if not args.no_ray:
            try:
                t = time.perf_counter()
                connect_ray(None, 2)
                init = time.perf_counter() - t
            except GroundingError as e:  # no Ray here (the extra [ray]), or it will not start
                rows.append(("Ray, local instance", 2, float("nan"), str(e)))
            else:
                try:
                    walls = []
                    for k in range(args.repeat):
                        folder = Path(tmp) / f"ray-2-{k}"
                        folder.mkdir()
                        wall, res = timed("ray", jobs_for(config, n, folder), 2)
                        walls.append(wall)
                    rows.append(("Ray, local instance", 2, min(walls),
                                 f"ray.init {init:.1f} s not counted"))
                    results[("ray", 2)] = res
                finally:
                    ray_module().shutdown()
    one, two, ceiling = machine_ceiling(args.bare_steps, args.repeat)
    steps = results[("local", 1)][0]["steps"]
    base = rows[0][2]
    print(f"{n} replications of {steps} steps each (logged); cores: {os.cpu_count()}; "
          f"best of {args.repeat}")
    print(f"{'engine':22s} {'workers':>7s} {'wall s':>8s} {'reps/min':>9s} {'speed-up':>9s}"
          f"  note")
    for name, width, wall, note in rows:
        if wall != wall:  # nan
            print(f"{name:22s} {width:7d} {'-':>8s} {'-':>9s} {'-':>9s}  {note}")
            continue
        ref = base if "off" not in name else next(r[2] for r in rows if r[0] == name)
        print(f"{name:22s} {width:7d} {wall:8.2f} {60 * n / wall:9.1f} {ref / wall:8.2f}x"
              f"  {note}")
    print(f"the machine's ceiling, bare physics of the floor's world ({args.bare_steps:,} steps "
          f"a process, start-up not counted): 1 process {one:,.0f} steps/s, 2 at once "
          f"{two:,.0f} steps/s in all = {ceiling:.2f}x")
    once = start_up()
    task = (base - once) / n
    print(f"a worker's start-up (interpreter, imports, a world): {once:.2f} s, paid once per "
          f"worker; with {n} tasks of ~{task:.1f} s it alone bounds 2 workers at "
          f"{(once + n * task) / (once + n * task / 2):.2f}x")

    def fixed(res: dict) -> str:  # the results less their measured times (physics_s)
        return json.dumps({key: seeded(r) for key, r in res.items()}, sort_keys=True)

    ref = fixed(results[("local", 1)])
    same = all(fixed(r) == ref for r in results.values())
    print(f"identical results on every engine: {'yes' if same else 'NO'}")
    for res in results.values():
        for r in res.values():
            if r.get("error"):
                print(f"error: replication {r['index']}: {r['error']}")


if __name__ == "__main__":
    main()
