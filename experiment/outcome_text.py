"""What `grounding run` prints when a run ends: a reader sees the result beside the paper's
and which model produced it before opening any file."""

from __future__ import annotations

import tomllib
from pathlib import Path

from grounding.analysis.model import model
from grounding.core import runfolder
from grounding.core.names import PAPER_FINAL_RMS

from .runner import RunOutcome


def model_line(config_file: Path) -> str:
    """``model: a velocity servo (a departure), sequential grounding transfer (the paper's),
    ...``: each model choice of the run's config, and whether it is the paper's."""
    try:
        config = tomllib.loads(config_file.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError):
        return "model: unknown (the run folder has no readable config.toml)"
    return "model: " + ", ".join(f"{r.name} ({r.tag})" for r in model(config))


def outcome_lines(outcome: RunOutcome) -> list[str]:
    """What `grounding run` prints of a run: the errors per level beside the paper's, which
    model ran (the choices that decide whether it is the paper's), where the run folder is,
    and the report and replay."""
    s = outcome.summary
    lines = [levels_table(s), model_line(outcome.run_dir / runfolder.CONFIG),
             f"run folder: {outcome.run_dir} ({outcome.status}; {s['elapsed_s']:.0f} s, "
             f"{s['steps_per_s']} steps/s)"]
    if outcome.report is not None:
        lines.append(f"report: {outcome.report / 'report.html'}  (and report.md)")
    if "report" in outcome.skipped:
        lines.append(f"report: skipped ({outcome.skipped['report']}); try: grounding analyze "
                     f"{outcome.run_dir}")
    if outcome.replay is not None:
        lines.append(f"replay: {outcome.replay}  (open with: rerun {outcome.replay})")
    if "replay" in outcome.skipped:
        lines.append(f"replay: skipped ({outcome.skipped['replay']})")
    return lines


def levels_table(summary: dict) -> str:
    levels = summary.get("levels", {})
    if not levels:
        return "no replication finished"
    one = summary.get("replications_completed", 2) == 1  # no spread to show
    rows = ["level  final RMS (rad)   average RMS (rad)   paper final"]
    for name, m in levels.items():
        f, a = m["final_rms"], m["average_rms"]
        paper = PAPER_FINAL_RMS.get(name, float("nan"))
        cells = [f"{v['mean']:.3f}" if one else f"{v['mean']:.3f} ± {v['sd']:.3f}"
                 for v in (f, a)]
        rows.append(f"{name:5s}  {cells[0]:16s}  {cells[1]:18s}  {paper:.2f}")
    words = summary.get("words", {})
    failed = [w for w, r in words.items() if r["success_rate"] < 1]
    rows.append(f"words executed successfully in every replication: "
                f"{len(words) - len(failed)}/{len(words)}"
                + (f" (not: {', '.join(failed)})" if failed else ""))
    return "\n".join(rows)
