"""The waits a user sees: ``grounding run --preset smoke`` end to end, and one paper
replication's report, each timed as the command a user types, and split into its phases.

1. Smoke: one warm-up run (it compiles the kernels if the cache is cold, and is not counted),
   then ``--repeat`` runs of ``grounding run --preset smoke``, each into a fresh folder, timed
   from the outside; the training's share is its ``summary.json`` ``elapsed_s``.  Then the
   same run's report and replay alone (``grounding analyze``, ``grounding replay``), so the
   total is split into what it costs.
2. One replication's report: ``grounding analyze`` of a one-replication paper run
   (``--from RUN``, or one made here with ``--no-report --no-replay``, about a minute), timed
   end to end, then in one process split into the imports, reading the logs (``collect``),
   drawing and saving the figures (``plots.save``, summed) and the rest (the tables and the
   sentences).
3. A 100-step episode of that run (GRAB at test) exported to ROS 2 MCAP, with its rerun view.

The budgets these answer to: the smoke command within 6 s warm on 2 idle cores, report and
replay included; one paper replication's report within 5 s; a 100-step episode's export
within 3 s.  Every figure is a wall time
on this machine, so the load average is printed before and after: on a shared machine the
times stretch with it, and the shares (report / total, figures / report) hold better.

    .venv/bin/python bench/bench_report.py [--from RUN] [--repeat 3] [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# the console script the install puts beside this interpreter: the command a user types (and
# its exit, cli.main.entry); `python -m grounding.cli.main` where there is none
_SCRIPT = Path(sys.executable).with_name("grounding")
GROUNDING = [str(_SCRIPT)] if _SCRIPT.exists() else [sys.executable, "-m", "grounding.cli.main"]


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def _timed(cmd: list[str]) -> float:
    start = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    elapsed = time.perf_counter() - start
    if done.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({done.returncode}): {done.stderr.strip()[-500:]}")
    return elapsed


def _stats(values: list[float]) -> str:
    return (f"min {min(values):.2f} s, median {statistics.median(values):.2f} s "
            f"({len(values)} runs)")


def smoke(tmp: Path, repeat: int) -> None:
    _timed([*GROUNDING, "run", "--preset", "smoke", "--quiet", "--out", str(tmp / "warm")])
    totals, training, reports, replays = [], [], [], []
    for k in range(repeat):
        out = tmp / f"smoke-{k}"
        totals.append(_timed([*GROUNDING, "run", "--preset", "smoke", "--quiet", "--out",
                              str(out)]))
        training.append(json.loads((out / "summary.json").read_text())["elapsed_s"])
        reports.append(_timed([*GROUNDING, "analyze", str(out), "--out", str(tmp / f"r-{k}")]))
        replays.append(_timed([*GROUNDING, "replay", str(out), "--out",
                               str(tmp / f"replay-{k}.rrd")]))
    print(f"smoke, whole command: {_stats(totals)}")
    print(f"  training (summary.json elapsed_s, workers started): {_stats(training)}")
    print(f"  the report alone (grounding analyze): {_stats(reports)}")
    print(f"  the replay alone (grounding replay): {_stats(replays)}")
    print(f"  report / whole command: {min(reports) / min(totals):.2f}")


def paper_run(tmp: Path, given: str | None) -> Path:
    if given:
        return Path(given)
    out = tmp / "paper"
    print("making a one-replication paper run (about a minute) ...", flush=True)
    _timed([*GROUNDING, "run", "--quiet", "--no-report", "--no-replay", "--out", str(out)])
    return out


def _split(run: Path, out: Path) -> None:
    """Child mode: one report in this process, split into its phases (JSON on stdout)."""
    started = time.perf_counter()
    from grounding.analysis import plots
    from grounding.analysis import report as report_module

    imported = time.perf_counter()
    spent = {"collect_s": 0.0, "figures_s": 0.0}
    collect, save = report_module.collect, plots.save

    def timed_collect(*args, **kwargs):
        t = time.perf_counter()
        try:
            return collect(*args, **kwargs)
        finally:
            spent["collect_s"] += time.perf_counter() - t

    def timed_save(fig, path):
        t = time.perf_counter()
        try:
            return save(fig, path)
        finally:
            spent["figures_s"] += time.perf_counter() - t

    report_module.collect, plots.save = timed_collect, timed_save
    report_module.write_report(run, out)
    total = time.perf_counter() - imported
    print(json.dumps({"import_s": imported - started, "report_s": total, **spent,
                      "figures": len(list(out.glob("*.png")))}))


def one_replication(tmp: Path, run: Path, repeat: int) -> None:
    ends = [_timed([*GROUNDING, "analyze", str(run), "--out", str(tmp / f"paper-r{k}")])
            for k in range(repeat)]
    print(f"one paper replication's report (grounding analyze, end to end): {_stats(ends)}")
    splits = []
    for k in range(repeat):
        done = subprocess.run([sys.executable, __file__, "--split", str(run),
                               str(tmp / f"paper-s{k}")], capture_output=True, text=True,
                              cwd=ROOT, check=True)
        splits.append(json.loads(done.stdout.strip().splitlines()[-1]))
    best = min(splits, key=lambda s: s["report_s"])
    rest = best["report_s"] - best["collect_s"] - best["figures_s"]
    print(f"  in one process (the fastest of {len(splits)}): imports {best['import_s']:.2f} s, "
          f"reading the logs {best['collect_s']:.2f} s, drawing {best['figures']} figures "
          f"{best['figures_s']:.2f} s, tables and text {rest:.2f} s "
          f"(figures / report {best['figures_s'] / best['report_s']:.2f})")


def ros2_export(tmp: Path, run: Path, repeat: int) -> None:
    """A 100-step episode (GRAB at test) exported to ROS 2 MCAP and its rerun view."""
    times = [_timed([*GROUNDING, "export", str(run), "--to", "ros2", "--word", "GRAB",
                     "--out", str(tmp / f"grab-{k}.mcap")]) for k in range(repeat)]
    print(f"a 100-step episode's ROS 2 export (grounding export --to ros2 --word GRAB): "
          f"{_stats(times)}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--from", dest="run", metavar="RUN",
                        help="a one-replication paper run folder (default: make one)")
    parser.add_argument("--repeat", type=int, default=3, help="timed runs of each (default 3)")
    parser.add_argument("--quick", action="store_true",
                        help="one run each, and the smoke run stands in for the paper run")
    parser.add_argument("--split", nargs=2, metavar=("RUN", "OUT"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.split:
        _split(Path(args.split[0]), Path(args.split[1]))
        return
    repeat = 1 if args.quick else args.repeat
    print(f"load average at the start: {_load()} (on {os.cpu_count()} cores)")
    tmp = Path(tempfile.mkdtemp(prefix="bench-report-"))
    try:
        smoke(tmp, repeat)
        run = tmp / "smoke-0" if args.quick and not args.run else paper_run(tmp, args.run)
        one_replication(tmp, run, repeat)
        ros2_export(tmp, run, repeat)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"load average at the end: {_load()}")


if __name__ == "__main__":
    main()
