"""Analysis time and peak memory for one replication and for ten, in one run (issue 5).

Builds two run folders from one paper-sized replication log: ``one/`` with it, ``ten/`` with
ten hard links to it (identical logs read ten times, which costs what ten different ones do),
then times ``write_report`` on each in a fresh process and reports its peak memory.  The log
is a real one (``--from RUN_OR_LOG``, e.g. a ``grounding run`` folder of the paper's config)
or, by default, a fake paper-sized replication (``tools/fake_runs.py``: 50 + 100 +
150 epochs of 100-step actions, ~750k steps).  ``--distinct`` writes ten different fake logs
instead of links (slower to prepare).

Memory: with W worker processes the parent holds the reduced tables and draws the figures while
each worker decodes one log at a time, so the peak is at most parent + W x the largest worker
(each from getrusage's max RSS).

    .venv/bin/python bench/bench_analysis.py [--from RUN] [--workers 2] [--replications 10]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TOOLS = Path(__file__).resolve().parents[1] / "tools"  # the fakes
sys.path.insert(0, str(TOOLS))


def _measure(folder: str, workers: int) -> None:
    """Child mode: one report, timings and peak memory as JSON on stdout."""
    started = time.perf_counter()
    from grounding.analysis import collect as collect_module
    from grounding.analysis.report import write_report

    timings: dict[str, float] = {}
    original = collect_module.collect

    def timed_collect(*args, **kwargs):
        t = time.perf_counter()
        out = original(*args, **kwargs)
        timings["collect_s"] = time.perf_counter() - t
        timings["steps"] = out.n_steps
        return out

    import grounding.analysis.report as report_module

    report_module.collect = timed_collect
    imported = time.perf_counter()
    out = write_report(folder, workers=workers)
    done = time.perf_counter()
    print(json.dumps({
        "import_s": imported - started, "report_s": done - imported, **timings,
        "self_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "worker_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024,
        "out": str(out)}))


def _manifest(folder: Path, logs: list[str]) -> None:
    folder.joinpath("manifest.json").write_text(json.dumps(
        {"format": "grounding-run", "format_version": 1, "replications": len(logs),
         "seed": 0, "logs": logs, "status": "complete"}))


def _source_log(args, tmp: Path) -> Path:
    if args.source:
        src = Path(args.source)
        return src / "rep-000.mcap" if src.is_dir() else src
    t = time.perf_counter()
    path = tmp / "fake.mcap"
    # in a child process, for the reason given in main()
    code = ("import sys; sys.path.insert(0, sys.argv[2]); from pathlib import Path; "
                    "from fake_runs import "
            "FakeRun, write_fake_replication as w; "
            "w(Path(sys.argv[1]), FakeRun(50, 100, 150, 100, replications=1), 0)")
    subprocess.run([sys.executable, "-c", code, str(path), str(TOOLS)], check=True)
    print(f"wrote a fake paper-sized replication in {time.perf_counter() - t:.1f} s")
    return path


def _folder(tmp: Path, name: str, source: Path, n: int, distinct: bool) -> Path:
    folder = tmp / name
    folder.mkdir()
    logs = [f"rep-{i:03d}.mcap" for i in range(n)]
    for i, log in enumerate(logs):
        if distinct and i > 0:
            from fake_runs import FakeRun, write_fake_replication

            write_fake_replication(folder / log, FakeRun(50, 100, 150, 100, replications=n), i)
        else:
            try:
                os.link(source, folder / log)
            except OSError:
                shutil.copyfile(source, folder / log)
    _manifest(folder, logs)
    return folder


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--from", dest="source", metavar="RUN_OR_LOG",
                    help="a run folder (its rep-000.mcap is used) or one .mcap log")
    ap.add_argument("--replications", type=int, default=10, help="size of the big run (10)")
    ap.add_argument("--workers", type=int, default=2, help="write_report workers (default 2)")
    ap.add_argument("--distinct", action="store_true", help="ten different fake logs")
    ap.add_argument("--keep", action="store_true", help="keep the folders and reports")
    ap.add_argument("--measure", metavar="FOLDER", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.measure:
        _measure(args.measure, args.workers)
        return

    tmp = Path(tempfile.mkdtemp(prefix="bench_analysis_"))
    try:
        # this process never decodes a log: Linux carries a parent's peak RSS into the
        # children it starts, which would inflate the figures measured there
        source = _source_log(args, tmp)
        print(f"log: {source} ({source.stat().st_size / 1e6:.0f} MB); {os.cpu_count()} cores, "
              f"load {os.getloadavg()[0]:.1f}; workers {args.workers}")
        for name, n in (("one", 1), ("ten", args.replications)):
            folder = _folder(tmp, name, source, n, args.distinct)
            cmd = [sys.executable, __file__, "--measure", str(folder), "--workers",
                   str(args.workers)]
            t = time.perf_counter()
            done = subprocess.run(cmd, capture_output=True, text=True, check=False)
            wall = time.perf_counter() - t
            if done.returncode:
                sys.exit(f"{name}: report failed:\n{done.stderr}")
            r = json.loads(done.stdout.strip().splitlines()[-1])
            workers = min(args.workers, n)
            peak = r["self_mb"] + (workers * r["worker_mb"] if workers > 1 else 0)
            print(f"{n:>2} replication{'s' if n > 1 else ' '} ({r['steps'] / 1e6:.2f} M steps): "
                  f"{r['report_s']:.1f} s for write_report (of which reading and reducing the "
                  f"logs {r['collect_s']:.1f} s), {wall:.1f} s with start-up; peak memory "
                  f"{r['self_mb']:.0f} MB in the main process"
                  + (f", {r['worker_mb']:.0f} MB per worker, <= {peak:.0f} MB in all"
                     if workers > 1 else ""))
    finally:
        if args.keep:
            print(f"kept {tmp}")
        else:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
