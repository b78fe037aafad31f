"""The lazy scans against the eager reader on a 10-replication run (issue 17): a TEST-only
query's bytes and time, and a full-column scan's rate.

(a) ``scan_run(run).filter(pl.col("stage") == TEST).select("hidden").collect()``: the bytes it
    reads from the logs (counted by the reader: head, summary, probes and chunks) as a share
    of the logs' bytes (target < 5 %), and its wall time (target < 2 s on 2 cores), beside
    ``frames.steps(run, ["hidden"])`` filtered the same way, which decodes every log whole.
(b) ``scan_run(run).collect()``, every column of every step, in steps/s (target >= 1 M/s),
    beside ``frames.steps(run, <every field>)`` and ``read_log`` over the same logs.

The run is ``--from RUN`` (a run folder of ``grounding run --replications 10``), or by default
a fake paper-sized replication (``tools/fake_runs.py``) linked ``--replications``
times, as bench_analysis.py builds it (fake logs compress better than real ones, so their
bytes share and rates are not a real run's).  Files are read once first, so every figure is
with the page cache warm; times are the best of ``--repeat`` runs.

    .venv/bin/python bench/bench_scan.py [--from RUN] [--replications 10] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_analysis import _folder, _source_log  # noqa: E402  (the same fake run)


def _best(fn, repeat: int) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def measure(run: Path, repeat: int) -> None:
    import polars as pl

    from grounding.analysis import ScanStats, frames, scan_run
    from grounding.analysis.source import open_run
    from grounding.logging import schema
    from grounding.logging.reader import read_log

    test = schema.STAGE_CODE["TEST"]
    logs = [ref.path for ref in open_run(run).logs]
    total = sum(p.stat().st_size for p in logs)
    for p in logs:  # warm the page cache: every figure below reads from memory
        with open(p, "rb") as f:
            while f.read(1 << 24):
                pass
    print(f"run: {run} ({len(logs)} logs, {total / 1e6:.0f} MB); {os.cpu_count()} cores, "
          f"load {os.getloadavg()[0]:.1f}; best of {repeat}")

    stats = ScanStats()
    lazy_s, hidden = _best(lambda: scan_run(run, stats=stats).filter(
        pl.col("stage") == test).select("hidden").collect(), repeat)
    per = ScanStats()
    scan_run(run, stats=per).filter(pl.col("stage") == test).select("hidden").collect()
    eager_s, eager = _best(lambda: frames.steps(run, ["hidden"]).filter(
        pl.col("stage") == test).select("hidden"), 1)
    assert hidden.equals(eager), "the scan and the eager path disagree"
    share = per.bytes_read / total
    print(f"(a) TEST hidden, {hidden.height:,} rows: scan reads {per.bytes_read / 1e6:.1f} MB = "
          f"{100 * share:.2f} % of the logs' bytes (target < 5 %; {per.chunks_read} of "
          f"{per.chunks_total} chunks read, {per.chunks_probed} probed) in {lazy_s:.2f} s "
          f"(target < 2 s); eager frames.steps reads 100 % in {eager_s:.1f} s: "
          f"{eager_s / lazy_s:.0f}x the time, {1 / share:.0f}x the bytes")
    del eager, hidden

    full_s, full = _best(lambda: scan_run(run).collect(), repeat)
    n = full.height
    del full
    fields = [f.name for f in schema.STEP_FIELDS]
    frames_s, eager = _best(lambda: frames.steps(run, fields), 1)
    del eager
    read_s, _ = _best(lambda: [len(read_log(p).steps) for p in logs], 1)
    print(f"(b) full-column scan, {n:,} steps x 27 columns: {n / full_s / 1e6:.2f} M steps/s "
          f"(target >= 1 M/s; {full_s:.1f} s); eager frames.steps {n / frames_s / 1e6:.2f} "
          f"M steps/s ({frames_s:.1f} s, scan {frames_s / full_s:.1f}x faster); read_log to "
          f"numpy alone {n / read_s / 1e6:.2f} M steps/s ({read_s:.1f} s)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--from", dest="source", metavar="RUN",
                    help="a run folder with step logs (default: a fake run, see above)")
    ap.add_argument("--replications", type=int, default=10,
                    help="replications of the fake run (10; ignored with --from)")
    ap.add_argument("--repeat", type=int, default=3, help="best of this many scans (3)")
    args = ap.parse_args()
    if args.source and Path(args.source).is_dir():
        measure(Path(args.source), args.repeat)
        return
    tmp = Path(tempfile.mkdtemp(prefix="bench_scan_"))
    try:
        args.distinct = False
        source = _source_log(args, tmp)
        measure(_folder(tmp, "run", source, args.replications, False), args.repeat)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
