"""Run every benchmark and rewrite bench/RESULTS.md with their figures and the machine.

    python tools/run_all.py [--quick] [--only NAME ...] [--paper-run RUN] [--output FILE]
                            [--timeout S]

Runs each ``bench/bench_*.py`` (bare physics and the control loop, logged vs unlogged, MCAP
writing and reading against ``iter_messages``, analysis, the lazy scans against the eager
reader, replay, and ``bench_scaling.py``: 1 vs 2 processes and Ray workers on this machine)
one after the other, each in its own process with its default sizes, so each script's ratios
are measured within one run.  Each script
prints its own figures; this collects them under the machine they ran on (CPU model, cores,
memory, Python; and for each script, when and at which commit it ran and the load average
at its start) into ``bench/RESULTS.md``.  With ``--only``, the other sections of an existing
file are kept as they were, so one benchmark can be refreshed alone.

``--quick`` gives every script tiny sizes (a script's ``--quick`` flag if its ``--help`` shows
one, else the small flags below) and only checks that the suite runs: its figures mean nothing,
and it writes to ``--output`` (default: a temporary file, never RESULTS.md unless asked).
The machine should be quiet: a busy one shows in the load average and in every figure.
``--paper-run RUN`` keeps bench_experiment.py's 10-replication paper run in the new folder RUN
and hands it to bench_export.py and bench_scan.py (which run after it), so the export's and the
scan's figures are a real paper run's, not a fake one's; with RUN already there,
bench_experiment makes its own run as usual and they read RUN.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BENCH = Path(__file__).resolve().parents[1] / "bench"
RESULTS = BENCH / "RESULTS.md"
NOTES = "Notes"  # a hand-written section every rewrite keeps, at the end
# small sizes for the scripts that have no --quick flag of their own
QUICK_ARGS = {
    "bench_sim.py": ["--steps", "300", "--repeat", "1"],
    "bench_logged.py": ["--repeat", "1", "--epochs", "1", "1", "1"],
    "bench_experiment.py": ["--replications", "2", "--bare-steps", "500", "--repeat", "1",
                            "--set", "curriculum.bg_epochs=1", "--set", "curriculum.hg1_epochs=1",
                            "--set", "curriculum.hg2_epochs=1"],
    "bench_live.py": ["--repeat", "1", "--bg-epochs", "1"],
    "bench_analysis.py": ["--replications", "2"],
    "bench_scan.py": ["--replications", "2", "--repeat", "1"],
    "bench_logging.py": ["--trials", "50", "--repeat", "1"],
    "bench_export.py": ["--repeat", "1"],
    "bench_recurrent.py": ["--set", "curriculum.bg_epochs=5", "--set", "curriculum.hg1_epochs=5",
                           "--set", "curriculum.hg2_epochs=5"],
}


def paper_run_args(script: Path, run: Path, quick: bool, extra: list[str]) -> list[str]:
    """--paper-run: the experiment keeps its run (unless RUN is there already), the scan reads
    it (after the experiment: the scripts run in name order)."""
    if script.name == "bench_experiment.py" and not run.exists():
        return [*extra, "--keep", str(run)]
    if script.name in ("bench_scan.py", "bench_export.py"):
        return ["--from", str(run)] + (["--repeat", "1"] if quick else [])
    return extra


def scripts(only: list[str]) -> list[Path]:
    found = sorted(BENCH.glob("bench_*.py"))
    if only:
        wanted = {n if n.endswith(".py") else f"{n}.py" for n in only}
        wanted |= {f"bench_{n}" for n in list(wanted) if not n.startswith("bench_")}
        found = [p for p in found if p.name in wanted]
    return found


def quick_args(script: Path) -> list[str]:
    try:
        helptext = subprocess.run([sys.executable, str(script), "--help"], capture_output=True,
                                  text=True, timeout=120).stdout
    except subprocess.TimeoutExpired:
        helptext = ""
    if "--quick" in helptext:
        return ["--quick"]
    return QUICK_ARGS.get(script.name, [])


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith(("model name", "hardware", "cpu model")):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def memory() -> str:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal:"):
                return f"{int(line.split()[1]) / 2**20:.0f} GiB"
    except (OSError, ValueError):
        pass
    return "unknown"


def commit() -> str:
    """The checkout's commit, marked when its files differ from it: what the figures are of."""
    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", str(BENCH.parent), *args], capture_output=True,
                              text=True).stdout.strip()

    head = git("rev-parse", "--short", "HEAD") or "unknown"
    return head + (" (with uncommitted changes)" if git("status", "--porcelain", "-uno") else "")


def machine() -> list[tuple[str, str]]:
    try:
        affinity = len(os.sched_getaffinity(0))
    except AttributeError:
        affinity = os.cpu_count() or 0
    return [
        ("cpu", cpu_model()),
        ("cores", f"{os.cpu_count()} ({affinity} usable by this process)"),
        ("memory", memory()),
        ("python", f"{platform.python_version()} ({platform.python_implementation()})"),
        ("system", f"{platform.system()} {platform.release()} {platform.machine()}"),
    ]


def run_script(script: Path, args: list[str], timeout: float) -> tuple[str, int, float]:
    t = time.perf_counter()
    try:
        p = subprocess.run([sys.executable, str(script), *args], capture_output=True, text=True,
                           timeout=timeout, cwd=BENCH.parent)
        out, rc = p.stdout, p.returncode
        if rc:
            out += "\n" + "\n".join(p.stderr.strip().splitlines()[-15:])
    except subprocess.TimeoutExpired as e:
        out = (e.stdout.decode() if isinstance(e.stdout, bytes) else e.stdout or "")
        out += f"\n(timed out after {timeout:.0f} s)"
        rc = -1
    return out.rstrip(), rc, time.perf_counter() - t


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="tiny sizes: check the suite runs (figures mean nothing)")
    ap.add_argument("--only", nargs="+", default=[], metavar="NAME",
                    help="run only these scripts (e.g. sim scaling)")
    ap.add_argument("--output", type=Path,
                    help="where to write (default: bench/RESULTS.md; with --quick a temp file)")
    ap.add_argument("--timeout", type=float, default=3600, help="seconds per script")
    ap.add_argument("--paper-run", type=Path, metavar="RUN",
                    help="keep bench_experiment's 10-replication run here (a new folder) and "
                         "scan it in bench_scan")
    args = ap.parse_args()
    output = args.output or (Path(tempfile.gettempdir()) / "RESULTS-quick.md" if args.quick
                             else RESULTS)
    found = scripts(args.only)
    if not found:
        print("no bench/bench_*.py script matches", file=sys.stderr)
        return 2
    stamp = dt.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    # --only refreshes those sections of the file and keeps the others, each with its stamp
    kept = (sections(output.read_text()) if args.only and not args.quick and output.exists()
            else {})
    failed, done = [], {}
    started = time.perf_counter()
    for script in found:
        extra = quick_args(script) if args.quick else []
        if args.paper_run:
            extra = paper_run_args(script, args.paper_run, args.quick, extra)
        cmd = " ".join(["python", f"bench/{script.name}", *extra])
        print(f"== {cmd}", file=sys.stderr, flush=True)
        # The page cache holds written data up to vm.dirty_expire_centisecs (600 s here) before
        # writing it back; a 10-replication run leaves 1.3 GB of it.  Written back now, it
        # cannot land in the middle of a later script's timings.
        os.sync()
        load, when, at = (_load1(), dt.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z"),
                          commit())  # the checkout the script runs, taken as it starts
        out, rc, wall = run_script(script, extra, args.timeout)
        print(out, file=sys.stderr, flush=True)
        doc = _first_line(script)
        body = [doc, ""] if doc else []
        body += [f"`{cmd}`: {wall:.0f} s; run {when} at {at}, load average {load} at "
                 f"its start" + ("" if rc == 0 else f", FAILED (exit {rc})"),
                 "", "```", out, "```"]
        done[script.name] = body
        if rc:
            failed.append(script.name)
    lines = ["# Benchmark results", ""]
    lines.append("Written by `python tools/run_all.py`" + (" --quick" if args.quick else "")
                 + "; run it again to refresh this file (`--only NAME` refreshes one section). "
                 "Each section is one script's own output, with when and at which commit it "
                 "ran; the ratios inside a section were measured in the same run.")
    if args.quick:
        lines += ["", "**QUICK RUN: tiny sizes, the figures below mean nothing.**"]
    lines += ["", "## Machine", "", "| | |", "|---|---|"]
    lines += [f"| {k} | {v} |" for k, v in machine()]
    lines += ["", f"Last written {stamp}: {', '.join(done)} in "
                  f"{time.perf_counter() - started:.0f} s."]
    kept.pop(NOTES, None)
    for name in sorted({**kept, **done}):
        lines += ["", f"## {name}", "", *(done[name] if name in done else kept[name])]
    # the hand-written notes (figures quoted in other pages, with their commits) stay
    notes = sections(output.read_text()).get(NOTES) if output.exists() else None
    if notes:
        lines += ["", f"## {NOTES}", "", *notes]
    output.parent.mkdir(parents=True, exist_ok=True)
    partial = output.with_name(f".{output.name}.partial")  # a whole file, or the old one
    partial.write_text("\n".join(lines) + "\n")
    partial.replace(output)
    print(f"wrote {output}" + (f"; failed: {', '.join(failed)}" if failed else ""),
          file=sys.stderr)
    return 1 if failed else 0


def sections(text: str) -> dict[str, list[str]]:
    """An earlier RESULTS.md's script sections (``## bench_x.py``), each its lines after the
    heading, blank lines at its ends trimmed."""
    found: dict[str, list[str]] = {}
    body: list[str] | None = None
    fenced = False  # inside a script's output (```), where "## " is the output's
    for line in text.splitlines():
        if line.startswith("```"):
            fenced = not fenced
        if line.startswith("## ") and not fenced:
            name = line[3:].strip()
            body = found[name] = [] if name.startswith("bench_") or name == NOTES else None
        elif body is not None:
            body.append(line)
    for lines in (v for v in found.values() if v is not None):
        while lines and not lines[-1].strip():
            lines.pop()
        while lines and not lines[0].strip():
            lines.pop(0)
    return {k: v for k, v in found.items() if v is not None}


def _load1() -> str:
    try:
        return f"{os.getloadavg()[0]:.2f}"
    except OSError:
        return "unknown"


def _first_line(script: Path) -> str:
    """The first line of a script's docstring: what it measures."""
    import ast

    try:
        doc = ast.get_docstring(ast.parse(script.read_text())) or ""
    except (OSError, SyntaxError):
        return ""
    return doc.split("\n\n")[0].replace("\n", " ").strip()


if __name__ == "__main__":
    sys.exit(main())
