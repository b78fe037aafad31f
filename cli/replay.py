"""`grounding replay`: write a rerun .rrd replay of an episode of a run (and open it)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import args as common
from .args import add_selection, say_written


def add(parser: argparse.ArgumentParser) -> None:
    add_selection(parser, out_metavar="FILE.rrd",
                  out_help="where to write (default: replay-<selection>.rrd beside the log; "
                           "a whole replication is ~1 GB at --every 1)")
    parser.add_argument("--spawn", action="store_true",
                        help="open the replay in the rerun viewer (needs a display)")
    common.add_verify(parser)


def run(args: argparse.Namespace) -> int:
    import time

    from grounding.logging.rerun.export import write_replay
    from grounding.logging.rerun.viewer import find_viewer, open_in_viewer

    if args.spawn:
        find_viewer()  # fail before the work, not after it
    verify = common.verify(args, "replay")
    from grounding.experiment.progress import Phase

    start = time.perf_counter()
    with Phase("writing replay", sys.stderr.isatty(), unit="step") as phase:
        written = write_replay(Path(args.run), args.out, replication=args.replication,
                               stage=args.stage, epoch=args.epoch, word=args.word,
                               every=args.every, verify=verify, progress=phase.parts)
    size = say_written(written, time.perf_counter() - start)
    if size > 300 and args.every == 1:
        print("that is a large file for the viewer: --every K keeps one step in K")
    if args.spawn:
        open_in_viewer(written)
    return 0
