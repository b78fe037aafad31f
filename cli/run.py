"""`grounding run`: the paper's experiment (or any config), logged, reported and replayable."""

from __future__ import annotations

import argparse
import importlib
import shlex
import sys


def add(parser: argparse.ArgumentParser) -> None:
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = """\
examples:
  grounding run                          the paper's config, one replication (~1.5 min)
  grounding run --replications 10        the paper's experiment (10 replications)
  grounding run --preset smoke           a seconds-long run, for a first look
  grounding run --set curriculum.transfer=sequential --set network.architecture=full

The run folder holds config.toml, manifest.json, one MCAP log per replication (rep-000.mcap),
rep-000.json, summary.json, checkpoints/, report/ and replay.rrd.  It is never overwritten."""
    parser.add_argument("--config", metavar="FILE",
                        help="experiment config TOML (default: configs/paper.toml, the paper)")
    parser.add_argument("--preset", metavar="NAME",
                        help="a built-in preset applied before --config (e.g. smoke)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override one config value, e.g. curriculum.transfer=sequential "
                             "(repeatable)")
    parser.add_argument("--replications", type=int, metavar="N",
                        help="independent replications (paper: 10; default: config's, 1)")
    parser.add_argument("--jobs", type=int, default=0, metavar="J",
                        help="processes to run replications on (default: all cores)")
    parser.add_argument("--seed", type=int, metavar="S",
                        help="run seed; replication i uses a seed derived from (S, i)")
    parser.add_argument("--out", metavar="DIR",
                        help="run folder to create (default: runs/<date-time>)")
    parser.add_argument("--log", choices=("steps", "trials", "off"), default="steps",
                        help="what goes to MCAP: every step (default), trials only, nothing")
    parser.add_argument("--no-report", action="store_true", help="do not write report/")
    parser.add_argument("--no-replay", action="store_true", help="do not write replay.rrd")
    parser.add_argument("--rerun", metavar="MODE",
                        help="live view while training: spawn, connect[=URL] or save=FILE")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _config(args: argparse.Namespace):
    from grounding.learner.config import load_config, parse_overrides

    overrides = parse_overrides(args.set)
    if args.replications is not None:
        overrides["replications"] = args.replications
    if args.seed is not None:
        overrides["seed"] = args.seed
    return load_config(args.config, args.preset, overrides)


def _optional(module: str, function: str):
    """A later stage of the pipeline (report, replay) if this installation has it."""
    try:
        return getattr(importlib.import_module(module), function)
    except (ImportError, AttributeError):
        return None


def run(args: argparse.Namespace) -> int:
    from grounding.cli.main import UserError
    from grounding.experiment.runner import run_experiment

    if args.jobs < 0:
        raise UserError("--jobs must be >= 0")
    config = _config(args)
    outcome = run_experiment(config, args.out, jobs=args.jobs, log_level=args.log,
                             show_progress=not args.quiet,
                             command=shlex.join(["grounding", *sys.argv[1:]]),
                             rerun=args.rerun or "")
    run_dir = outcome.run_dir
    for line in outcome.errors:
        print(f"grounding run: error: {line}", file=sys.stderr)
    print(_levels_table(outcome.summary))
    print(f"run folder: {run_dir} ({outcome.status}; "
          f"{outcome.summary['elapsed_s']:.0f} s, {outcome.summary['steps_per_s']} steps/s)")
    if args.log == "steps" and outcome.summary["replications"]:
        if not args.no_report and (write_report := _optional("grounding.analysis.report",
                                                              "write_report")):
            _report(write_report, run_dir)
        if not args.no_replay and (write_replay := _optional("grounding.logging.rerun.export",
                                                              "write_replay")):
            _replay(write_replay, run_dir)
    if outcome.errors:
        return 1
    return 130 if outcome.status == "interrupted" else 0


def _report(write_report, run_dir) -> None:
    from grounding.analysis.errors import AnalysisError

    try:
        folder = write_report(run_dir)
    except AnalysisError as e:  # the run is done and kept; only its report failed
        print(f"report: skipped ({e}); try: grounding analyze {run_dir}")
        return
    print(f"report: {folder / 'report.html'}  (and report.md)")


def _replay(write_replay, run_dir) -> None:
    from grounding.logging.errors import LogError

    try:
        path = write_replay(run_dir, run_dir / "replay.rrd")
    except LogError as e:  # e.g. an interrupted run never reached the test
        print(f"replay: skipped ({e})")
        return
    print(f"replay: {path}  (open with: rerun {path})")


def _levels_table(summary: dict) -> str:
    levels = summary.get("levels", {})
    if not levels:
        return "no replication finished"
    rows = ["level  final RMS (rad)   average RMS (rad)   paper final"]
    paper = {"BG": 0.08, "HG1": 0.05, "HG2": 0.09}
    for name, m in levels.items():
        f, a = m["final_rms"], m["average_rms"]
        rows.append(f"{name:5s}  {f['mean']:.3f} ± {f['sd']:.3f}     "
                    f"{a['mean']:.3f} ± {a['sd']:.3f}       {paper.get(name, float('nan')):.2f}")
    words = summary.get("words", {})
    failed = [w for w, r in words.items() if r["success_rate"] < 1]
    rows.append(f"words executed successfully in every replication: "
                f"{len(words) - len(failed)}/{len(words)}"
                + (f" (not: {', '.join(failed)})" if failed else ""))
    return "\n".join(rows)
