"""A recurrent replication against a feed-forward one, in one run: the recurrent network's
cost (network.architecture = "recurrent", docs/RECURRENT.md).

    python bench/bench_recurrent.py [--set KEY=VALUE ...] [--turn S] [--proprioception]

Two processes, each one replication of the same config (the paper's curriculum by default,
``--set`` to change it) as the runner runs it in a worker (``experiment.runner.replicate``:
the world, the network, every step logged to MCAP, the checkpoints), one with the paper's
modular network and one with the recurrent one, take turns of S seconds on the host
(tools/sliced.py): each process's time is the sum of its turns, so a slow spell of the shared
host is shared between the two, and their ratio comes from one run.  Each stops itself after
its imports and a warm-up action (the kernels compiled and cached) and before its replication.
The target is a ratio of at most 1.5.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))  # sliced
from sliced import last_json, run_sliced, stop_here  # noqa: E402

TARGET = 1.5


def worker(architecture: str, proprioception: bool, sets: list[str], out: str) -> None:
    from grounding.config.experiment import load_config, parse_overrides, to_toml
    from grounding.experiment.runner import Job, replicate
    from grounding.learner.curriculum import load_lexicon

    overrides = parse_overrides(sets)
    network = overrides.setdefault("network", {})
    network["architecture"] = architecture
    if architecture == "recurrent":
        network["proprioception"] = proprioception
    config = load_config(overrides=overrides)
    lexicon = load_lexicon(config).to_toml()
    warm = load_config(preset="smoke", overrides={"network": dict(network)})
    folder = Path(out)
    for name in ("warm", "run"):
        (folder / name).mkdir(parents=True)
    replicate(Job(warm, load_lexicon(warm).to_toml(), 0, str(folder / "warm"), "steps"))
    stop_here()
    result = replicate(Job(config, lexicon, 0, str(folder / "run"), "steps"))
    (folder / "run" / "config.toml").write_text(to_toml(config))
    print(json.dumps({"steps": result["steps"], "completed": result["completed"]}))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a config override for both replications (e.g. sim.motor=torque)")
    ap.add_argument("--turn", type=float, default=2.0, metavar="S", help="seconds a turn")
    ap.add_argument("--proprioception", action="store_true",
                    help="the recurrent network with network.proprioception = true")
    ap.add_argument("--worker", nargs=2, metavar=("ARCHITECTURE", "OUT"),
                    help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker(args.worker[0], args.proprioception, args.set, args.worker[1])
        return
    extra = [f"--set={s}" for s in args.set] + (["--proprioception"] if args.proprioception
                                                 else [])
    with tempfile.TemporaryDirectory(prefix="bench-recurrent-") as tmp:
        commands = {arch: [sys.executable, __file__, "--worker", arch, str(Path(tmp) / arch),
                           *extra] for arch in ("modular", "recurrent")}
        got = run_sliced(commands, args.turn, self_stopping=tuple(commands))
    results = {arch: last_json(t.stdout) for arch, t in got.items()}
    assert all(r["completed"] for r in results.values()), results
    ff, rec = got["modular"].seconds, got["recurrent"].seconds
    ratio = rec / ff
    print(f"feed-forward (modular) replication: {ff:8.1f} s  ({results['modular']['steps']:,} "
          "steps, logged)")
    print(f"recurrent replication             : {rec:8.1f} s  "
          f"({results['recurrent']['steps']:,} steps, logged"
          f"{', proprioception' if args.proprioception else ''})")
    print(f"ratio recurrent / feed-forward    : {ratio:8.3f}  (target <= {TARGET}: "
          f"{'met' if ratio <= TARGET else 'NOT met'})")


if __name__ == "__main__":
    main()
