"""A sweep folder as one polars table and a short report, read from the tasks' json files.

``grounding sweep`` (``grounding.experiment.sweep``) leaves ``sweep.json`` (the grid, the seeds,
one entry per task) and, per task, the runner's ``rep-XXX.json`` in its combination folder
(the file names are grounding.core.runfolder's).
This module reads only those files, never a learner object, and writes:

* ``results.parquet``: one row per task: ``combination``, one column per grid key (its
  resolved value; a grid over the config's own ``seed`` is the column ``run_seed``), ``seed``
  (the task's replication index s), ``replication_seed``, ``status`` (complete, failed,
  interrupted, not run), ``error``, ``steps``; per level L ``final_rms_L``, ``average_rms_L``
  and ``success_rate_L``; ``success_rate`` over all words; per word W ``final_rms_W`` and
  ``success_W`` (null where the task did not reach the test);
* ``report.md``: per combination and level the mean ± sd (over its complete seeds) of the final
  and average test RMS, the success rates, and the failed tasks with their errors.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import polars as pl

from grounding.core import shapes
from grounding.core.files import write_bytes
from grounding.core.names import LEVELS, PAPER_FINAL_RMS
from grounding.core.runfolder import (
    SWEEP,
    SWEEP_FORMAT,
    SWEEP_REPORT,
    SWEEP_RESULTS,
    RunFolderError,
    read_json,
    read_result,
    write_text,
)

from .errors import AnalysisError
from .output import parquet_bytes


def read_sweep(folder: str | Path) -> dict:
    """sweep.json, checked for shape (an AnalysisError naming the file and the key)."""
    path = Path(folder) / SWEEP
    try:
        meta = read_json(path, shapes.SWEEP)
    except RunFolderError as e:
        raise AnalysisError(str(e)) from None
    if meta["format"] != SWEEP_FORMAT:
        raise AnalysisError(f"{path}: not a {SWEEP_FORMAT} file")
    return meta


def _grid_column(key: str) -> str:
    return "run_seed" if key == "seed" else key


def _task_status(result: dict | None) -> str:
    if result is None:
        return "not run"
    if result.get("error"):
        return "failed"
    return "complete" if result.get("completed") else "interrupted"


def sweep_table(folder: str | Path) -> pl.DataFrame:
    """One row per task of the sweep in ``folder``."""
    folder = Path(folder)
    meta = read_sweep(folder)
    values = {c["name"]: c["values"] for c in meta.get("combinations", [])}
    keys = list(meta.get("grid", {}))
    results = [(t, read_result(folder / t["result"])) for t in meta.get("tasks", [])]
    levels = [lv for lv in LEVELS
              if any(lv in (r or {}).get("levels", {}) for _, r in results)]
    words: list[str] = []
    for _, r in results:
        for w in (r or {}).get("words", {}):
            if w not in words:
                words.append(w)
    rows = []
    for t, r in results:
        r = r or {}
        combo_values = values.get(t["combination"], {})
        row: dict[str, Any] = {"combination": t["combination"]}
        for k in keys:
            row[_grid_column(k)] = combo_values.get(k)
        row.update(seed=int(t["seed"]), replication_seed=r.get("seed"),
                   status=_task_status(r or None), error=r.get("error", "") or "",
                   steps=r.get("steps"))
        ws = r.get("words", {})
        for lv in levels:
            m = r.get("levels", {}).get(lv, {})
            row[f"final_rms_{lv}"] = m.get("final_rms")
            row[f"average_rms_{lv}"] = m.get("average_rms")
            at = [bool(w["success"]) for w in ws.values() if w.get("level") == lv]
            row[f"success_rate_{lv}"] = sum(at) / len(at) if at else None
        row["success_rate"] = (sum(bool(w["success"]) for w in ws.values()) / len(ws)
                               if ws else None)
        for w in words:
            row[f"final_rms_{w}"] = ws[w]["final_rms"] if w in ws else None
            row[f"success_{w}"] = bool(ws[w]["success"]) if w in ws else None
        rows.append(row)
    if not rows:
        raise AnalysisError(f"{folder / SWEEP}: the sweep has no tasks")
    schema_overrides = {c: pl.Float64 for c in rows[0]
                        if c.startswith(("final_rms_", "average_rms_", "success_rate"))}
    schema_overrides.update({f"success_{w}": pl.Boolean for w in words})
    schema_overrides.update({"replication_seed": pl.Int64, "steps": pl.Int64,
                             "seed": pl.Int64, "error": pl.String, "status": pl.String})
    return pl.DataFrame(rows, schema_overrides=schema_overrides, infer_schema_length=None)


def _fmt(mean: float | None, sd: float | None, n: int) -> str:
    if mean is None or (isinstance(mean, float) and math.isnan(mean)):
        return "–"
    if n < 2 or sd is None:
        return f"{mean:.3f}"
    return f"{mean:.3f} ± {sd:.3f}"


def _cell(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, list):
        return "[" + ", ".join(_cell(x) for x in v) + "]"
    return str(v)


def sweep_report(table: pl.DataFrame, meta: dict) -> str:
    """The sweep's short report (markdown)."""
    keys = [_grid_column(k) for k in meta.get("grid", {})]
    levels = [lv for lv in LEVELS if f"final_rms_{lv}" in table.columns]
    counts = table["status"].value_counts()
    count = dict(zip(counts["status"].to_list(), counts["count"].to_list(), strict=True))
    n_combos = table["combination"].n_unique()
    lines = [f"# Sweep: {n_combos} combination{'s' if n_combos != 1 else ''} × "
             f"{meta.get('seeds')} seed{'s' if meta.get('seeds') != 1 else ''}", ""]
    lines.append(f"{table.height} tasks: " + ", ".join(
        f"{count[s]} {s}" for s in ("complete", "failed", "interrupted", "not run")
        if count.get(s)) + ".")
    if meta.get("command"):
        lines.append(f"Command: `{meta['command']}`.")
    lines.append("Grid: " + "; ".join(f"`{k}` = {', '.join(_cell(v) for v in vs)}"
                                      for k, vs in meta.get("grid", {}).items()) + ".")
    lines.append("Seeds: task s of a combination is its replication s (seed "
                 "`SeedSequence([config.seed, s])`), as in `grounding run --replications N`.")
    lines.append(f"One row per task: `{SWEEP_RESULTS}`.")
    lines.append("")

    done = table.filter(pl.col("status") == "complete")
    aggs = [pl.len().alias("n")]
    for lv in levels:
        for m in ("final_rms", "average_rms"):
            aggs += [pl.col(f"{m}_{lv}").mean().alias(f"{m}_{lv}_mean"),
                     pl.col(f"{m}_{lv}").std().alias(f"{m}_{lv}_sd")]
        aggs.append(pl.col(f"success_rate_{lv}").mean().alias(f"success_{lv}"))
    aggs.append(pl.col("success_rate").mean().alias("success_all"))
    per = done.group_by("combination", maintain_order=True).agg(aggs)
    combos = table.unique("combination", maintain_order=True).select(["combination", *keys])
    per = combos.join(per, on="combination", how="left", maintain_order="left")

    lines.append("## Test RMS posture error per level (rad)")
    lines.append("")
    lines.append("Mean ± sd over the complete seeds of each combination; the paper's final "
                 "errors: " + ", ".join(f"{lv} {PAPER_FINAL_RMS[lv]:.2f}" for lv in levels) + ".")
    lines.append("")
    head = [*keys, "n"] + [f"{lv} {m}" for lv in levels for m in ("final", "average")]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "---|" * len(head))
    for row in per.iter_rows(named=True):
        n = int(row["n"] or 0)
        cells = [_cell(row[k]) for k in keys] + [str(n)]
        for lv in levels:
            for m in ("final_rms", "average_rms"):
                cells.append(_fmt(row.get(f"{m}_{lv}_mean"), row.get(f"{m}_{lv}_sd"), n))
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")

    lines.append("## Success rates")
    lines.append("")
    lines.append("Share of the words executed successfully at test (every driven joint within "
                 "the success tolerance of the demonstrator's at the last step), over the "
                 "complete seeds.")
    lines.append("")
    head = [*keys, "n", *levels, "all words"]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "---|" * len(head))
    for row in per.iter_rows(named=True):
        cells = [_cell(row[k]) for k in keys] + [str(int(row["n"] or 0))]
        for name in [*(f"success_{lv}" for lv in levels), "success_all"]:
            v = row.get(name)
            cells.append("–" if v is None else f"{100 * v:.0f} %")
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")

    failed = table.filter(pl.col("status") == "failed")
    if failed.height:
        lines.append("## Failed tasks")
        lines.append("")
        for row in failed.iter_rows(named=True):
            lines.append(f"- `{row['combination']}` seed {row['seed']}: {row['error']}")
        lines.append("")
    return "\n".join(lines)


def write_sweep_results(folder: str | Path) -> tuple[Path, Path]:
    """Write ``results.parquet`` and ``report.md`` into the sweep folder; returns both paths."""
    folder = Path(folder)
    meta = read_sweep(folder)
    table = sweep_table(folder)
    # the sweep's own state, rewritten whole on each resume
    write_bytes(folder / SWEEP_RESULTS, parquet_bytes(table), replace=True)
    write_text(folder / SWEEP_REPORT, sweep_report(table, meta), replace=True)
    return folder / SWEEP_RESULTS, folder / SWEEP_REPORT
