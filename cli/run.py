"""`grounding run`: the paper's experiment (or any config), logged, reported and replayable."""

from __future__ import annotations

import argparse
import shlex
import sys

from . import args as common


def add(parser: argparse.ArgumentParser) -> None:
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = """\
examples:
  grounding run                          the paper's config, one replication (about a minute)
  grounding run --replications 10        the paper's experiment (10 replications)
  grounding run --preset smoke           a seconds-long run, for a first look
  grounding run --set curriculum.transfer=sequential --set network.architecture=full

The run folder holds config.toml, manifest.json, one MCAP log per replication (rep-000.mcap),
rep-000.json, summary.json, checkpoints/, report/ and replay.rrd.  It is never overwritten.
How a run is carried out is the config's [run] table (jobs, log, live, report, replay); the
flags --jobs, --log, --rerun, --no-report and --no-replay above set it.

The first run after an install compiles the kernels (numba) before its first step, and says
so; the compiled code is cached, and later runs start at once."""
    common.add_config(parser)
    parser.add_argument("--replications", type=int, metavar="N",
                        help="independent replications (paper: 10; default: config's, 1)")
    common.add_run(parser)
    parser.add_argument("--out", metavar="DIR",
                        help="run folder to create (default: runs/<date-time>)")
    parser.add_argument("--no-report", action="store_true",
                        help="do not write report/ (run.report = false)")
    parser.add_argument("--no-replay", action="store_true",
                        help="do not write replay.rrd (run.replay = false)")


def run(args: argparse.Namespace) -> int:
    from grounding.experiment.outcome_text import outcome_lines
    from grounding.experiment.runner import run

    config = common.load(args, replications=args.replications,
                         **{"run.report": False if args.no_report else None,
                            "run.replay": False if args.no_replay else None})
    outcome = run(config, args.out, show_progress=not args.quiet,
                  command=shlex.join(["grounding", *sys.argv[1:]]))
    for line in outcome.errors:
        print(f"grounding run: error: {line}", file=sys.stderr)
    print("\n".join(outcome_lines(outcome)))
    if outcome.errors:
        return 1
    return 130 if outcome.status == "interrupted" else 0
