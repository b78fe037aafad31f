"""`grounding sweep`: a grid of configurations x seeds on a local process pool or on Ray."""

from __future__ import annotations

import argparse
import shlex
import sys

from grounding.core.errors import UsageError
from grounding.core.names import ENGINES

from . import args as common


def add(parser: argparse.ArgumentParser) -> None:
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = """\
examples:
  grounding sweep --grid network.architecture=modular,full --seeds 10 --out runs/arch
  grounding sweep --preset smoke --grid imitation.alpha=0.4,0.5,0.6 --seeds 2 --out runs/a
  grounding sweep --grid curriculum.transfer=merge,sequential --engine ray --out runs/t
  grounding sweep ... --engine ray --address HEAD:6379      join a running Ray cluster

Every combination of the --grid values is run --seeds times: task (combination, s) is
replication s of that combination's config (seed SeedSequence([config.seed, s]), as in
`grounding run --replications N`), so its results are the same on any engine.  DIR holds
sweep.json, one run folder per combination (DIR/<key=value,...>/rep-XXX.mcap, rep-XXX.json),
results.parquet (one row per task), and report.html and report.md (the same, with a figure).
Running the same command again skips the finished tasks.  A failing task is reported with its
combination and the others go on."""
    common.add_config(parser)
    parser.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2,...",
                        help="a config key and the values to sweep, read as TOML "
                             "(repeatable: the grid is the product)")
    parser.add_argument("--seeds", type=int, metavar="N",
                        help="replications per combination, s = 0..N-1 "
                             "(default: the config's replications, 1)")
    parser.add_argument("--engine", choices=ENGINES, default="local",
                        help="local process pool (default) or Ray (the extra [ray]: "
                             "pip install -e '.[ray]')")
    parser.add_argument("--address", metavar="ADDR",
                        help="with --engine ray: a running cluster, HOST:PORT or "
                             "ray://HOST:PORT (default: start a local Ray instance)")
    common.add_run(parser, live=False)
    parser.add_argument("--out", metavar="DIR", required=True,
                        help="the sweep folder (created, or an earlier sweep's to resume)")


def run(args: argparse.Namespace) -> int:
    from grounding.analysis.sweep_table import write_sweep_results
    from grounding.experiment.grid import parse_grid
    from grounding.experiment.sweep import plan_sweep, run_sweep

    if args.address and args.engine != "ray":
        raise UsageError("--address needs --engine ray")
    plan = plan_sweep(parse_grid(args.grid), args.out, seeds=args.seeds,
                      config_path=args.config, preset=args.preset,
                      overrides=common.overrides(args))
    outcome = run_sweep(plan, engine=args.engine, address=args.address,
                        show_progress=not args.quiet,
                        command=shlex.join(["grounding", *sys.argv[1:]]))
    for line in outcome.errors:
        print(f"grounding sweep: error: {line}", file=sys.stderr)
    table, report = write_sweep_results(outcome.out)
    stopped = sum(t.status in ("interrupted", "not run") for t in outcome.tasks)
    print(f"sweep folder: {outcome.out} ({outcome.status}; {outcome.ran} task"
          f"{'s' if outcome.ran != 1 else ''} run, {outcome.skipped} already finished, "
          f"{len(outcome.errors)} failed" + (f", {stopped} left to resume" if stopped else "")
          + f"; {outcome.elapsed_s:.0f} s)")
    print(f"table: {table}")
    print(f"report: {report}  (and report.md)")
    if outcome.errors:
        return 1
    return 130 if outcome.status == "interrupted" else 0
