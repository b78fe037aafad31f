"""`grounding replay`: write a rerun .rrd replay of an episode of a run (and open it)."""

from __future__ import annotations

import argparse
from pathlib import Path

from . import args as common


def add(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run", metavar="RUN",
                        help="a run folder (with manifest.json) or one replication's .mcap log")
    parser.add_argument("--replication", type=int, default=0, metavar="I",
                        help="which replication of the run (default 0)")
    parser.add_argument("--stage", metavar="S",
                        help="BG, HG1, HG2, TEST or all (default TEST)")
    parser.add_argument("--epoch", metavar="E",
                        help="an epoch of the stage, or 'last' (default: all of its epochs)")
    parser.add_argument("--word", metavar="W", help="only the trials of this word, e.g. GRAB")
    parser.add_argument("--every", type=int, default=1, metavar="K",
                        help="keep one step in K (a whole replication is ~1 GB at K=1)")
    parser.add_argument("--out", metavar="FILE.rrd",
                        help="where to write (default: replay-<selection>.rrd beside the log)")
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
    start = time.perf_counter()
    written = write_replay(Path(args.run), args.out, replication=args.replication,
                           stage=args.stage, epoch=args.epoch, word=args.word, every=args.every,
                           verify=verify)
    size = written.stat().st_size / 1e6
    print(f"wrote {written} ({size:.1f} MB, {time.perf_counter() - start:.1f} s); "
          f"open it with: rerun {written}")
    if size > 300 and args.every == 1:
        print("that is a large file for the viewer: --every K keeps one step in K")
    if args.spawn:
        open_in_viewer(written)
    return 0
