"""`grounding analyze`: a run folder's report (figures, tables, report.md/html), from its logs."""

from __future__ import annotations

import argparse
import sys

from grounding.core.errors import UsageError

from . import args as common


def add(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run", metavar="RUN",
                        help="a run folder written by `grounding run`, or one of its .mcap logs")
    parser.add_argument("--out", metavar="DIR",
                        help="report folder (default: RUN/report, or LOG-report beside a log)")
    parser.add_argument("--jobs", type=int, default=None, metavar="J",
                        help="processes reading the logs and then drawing the report's parts "
                             "in parallel (default: up to 2, one per core; each reading process "
                             "holds one log in memory; 1: all in one process)")
    common.add_verify(parser)


def run(args: argparse.Namespace) -> int:
    from grounding.analysis.report import write_report
    from grounding.analysis.source import open_run

    if args.jobs is not None and args.jobs < 1:
        raise UsageError("--jobs must be >= 1")
    verify = common.verify(args, "analyze")
    run = open_run(args.run, verify=verify)  # bad input fails here, before any waiting
    if len(run.logs) > 1:
        print(f"analysing {len(run.logs)} logs of {run.path} (about a second each)...",
              file=sys.stderr)
    from grounding.experiment.progress import Phase

    with Phase("writing report", sys.stderr.isatty()) as phase:  # a bar on a terminal
        out = write_report(args.run, args.out, workers=args.jobs, verify=verify,
                           progress=phase.parts)
    print(f"report: {out / 'report.html'} (and report.md, figures and tables in {out})")
    return 0
