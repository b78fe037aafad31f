"""One episode out of a paper-sized log: ``grounding export --to ros2`` of a 100-step trial, timed
as a user runs it (target <= 3 s), and what its choice of the episode read of the log.

(a) the whole command, ``grounding export LOG --to ros2 --stage TEST --word GRAB``, in a
    process of its own (start-up, the choice, the ROS 2 file and its rerun view), best of
    ``--repeat``;
(b) the choice alone in this process (``logging.select.choose``): its wall time, best of
    ``--repeat``, and the chunks and bytes it read (``ScanStats``), with the CRC pass over the
    file (the default) and without it (``--no-verify``); beside it, the same choice from a
    whole read of the log (``read_log``), the way every choice was made before.

The log is ``--from RUN`` (a run folder of a paper replication, or one log), or by default a
fake paper-sized replication (``tools/fake_runs.py``, as bench_analysis.py writes it).
Files are read once first, so every figure is with the page cache warm.

    .venv/bin/python bench/bench_export.py [--from RUN] [--repeat 3] [--word GRAB]
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from grounding.logging import partial
from grounding.logging.chunks import LogChunks, ScanStats
from grounding.logging.reader import read_log
from grounding.logging.select import choose

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_analysis import _source_log  # noqa: E402  (the same fake replication)
from bench_scan import _best  # noqa: E402


def _counted(log: Path, verify: bool, choice: dict) -> tuple[ScanStats, int]:
    stats = ScanStats()
    real = partial.ScanStats
    partial.ScanStats = lambda: stats
    try:
        episode = choose(log, verify=verify, **choice)
    finally:
        partial.ScanStats = real
    return stats, len(episode.selected)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--from", dest="source", metavar="RUN",
                    help="a paper replication's run folder or log (default: a fake one)")
    ap.add_argument("--repeat", type=int, default=3, help="best of this many (3)")
    ap.add_argument("--stage", default="TEST")
    ap.add_argument("--word", default="GRAB")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench_export_"))
    try:
        log = _source_log(args, tmp)  # bench_analysis's: --from, or a fake paper replication
        size = log.stat().st_size
        print(f"log: {log} ({size / 1e6:.0f} MB)")
        log.read_bytes()  # the page cache warm
        choice = {"stage": args.stage, "word": args.word}

        grounding = Path(sys.executable).with_name("grounding")
        outs = iter(range(1 << 20))

        def command() -> str:
            out = tmp / f"episode-{next(outs)}.mcap"
            done = subprocess.run([str(grounding), "export", str(log), "--to", "ros2",
                                   "--stage", args.stage, "--word", args.word, "--out",
                                   str(out)], capture_output=True, text=True, check=False)
            if done.returncode:
                sys.exit(f"export failed:\n{done.stderr}")
            return done.stdout.strip()

        wall, said = _best(command, args.repeat)
        print(f"(a) grounding export --to ros2 --stage {args.stage} --word {args.word}: "
              f"{wall:.2f} s, whole command (target <= 3 s)\n    {said}")

        with LogChunks(log, ScanStats()) as chunks:
            step = chunks.channel("/step")
            n_step = sum(1 for c in chunks.chunks if c.channels == {step})
        whole, _ = _best(lambda: choose(read_log(log), **choice), args.repeat)
        for verify in (True, False):
            t, _ = _best(lambda v=verify: choose(log, verify=v, **choice), args.repeat)
            stats, steps = _counted(log, verify, choice)
            print(f"(b) choose, {'CRCs checked' if verify else '--no-verify '}: {t * 1e3:6.0f} ms"
                  f" for {steps} steps; {stats.chunks_read} chunks read, of them "
                  f"{stats.chunks_read - (stats.chunks_total - n_step) - 1} of {n_step} step "
                  f"chunks; {stats.bytes_read / 1e6:.2f} MB of {size / 1e6:.0f} MB read, "
                  f"{stats.bytes_checked / 1e6:.0f} MB CRC-checked; "
                  f"{whole / t:.0f}x faster than from a whole read ({whole * 1e3:.0f} ms)")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
