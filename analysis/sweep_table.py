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
* ``report.md`` and ``report.html`` (the same blocks, analysis/document.py): per combination
  and level the mean ± sd (over its complete seeds) of the final and average test RMS, beside
  a figure of them (``errors.png``), the success rates, and the failed tasks with their errors.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import polars as pl

from grounding.core import shapes
from grounding.core.files import write_bytes
from grounding.core.names import LEVELS, PAPER_FINAL_RMS
from grounding.core.runfolder import (
    SWEEP,
    SWEEP_FIGURE,
    SWEEP_FORMAT,
    SWEEP_REPORT,
    SWEEP_REPORT_HTML,
    SWEEP_RESULTS,
    RunFolderError,
    read_json,
    read_result,
    write_text,
)

from .document import Block, Bullets, Figure, Heading, Para, Table, to_html, to_markdown
from .errors import AnalysisError
from .output import parquet_bytes, png_bytes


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


def _per_combination(table: pl.DataFrame, keys: list[str], levels: list[str]) -> pl.DataFrame:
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
    return combos.join(per, on="combination", how="left", maintain_order="left")


def sweep_blocks(table: pl.DataFrame, meta: dict, figure: str | None = None) -> list[Block]:
    """The sweep's report as blocks (analysis/document.py): rendered as ``report.md`` and
    ``report.html``; ``figure`` names the errors figure beside it, if one was drawn."""
    keys = [_grid_column(k) for k in meta.get("grid", {})]
    levels = [lv for lv in LEVELS if f"final_rms_{lv}" in table.columns]
    counts = table["status"].value_counts()
    count = dict(zip(counts["status"].to_list(), counts["count"].to_list(), strict=True))
    n_combos = table["combination"].n_unique()
    blocks: list[Block] = [Heading(
        f"Sweep: {n_combos} combination{'s' if n_combos != 1 else ''} × {meta.get('seeds')} "
        f"seed{'s' if meta.get('seeds') != 1 else ''}", 1)]
    lead = [f"{table.height} tasks: " + ", ".join(
        f"{count[s]} {s}" for s in ("complete", "failed", "interrupted", "not run")
        if count.get(s)) + "."]
    if meta.get("command"):
        lead.append(f"Command: `{meta['command']}`.")
    lead.append("Grid: " + "; ".join(f"`{k}` = {', '.join(_cell(v) for v in vs)}"
                                     for k, vs in meta.get("grid", {}).items()) + ".")
    lead.append("Seeds: task s of a combination is its replication s (seed "
                "`SeedSequence([config.seed, s])`), as in `grounding run --replications N`.")
    lead.append(f"One row per task: `{SWEEP_RESULTS}`.")
    blocks += [Para(line) for line in lead]
    per = _per_combination(table, keys, levels)

    blocks.append(Heading("Test RMS posture error per level (rad)"))
    head = [*keys, "n"] + [f"{lv} {m}" for lv in levels for m in ("final", "average")]
    rows = []
    for row in per.iter_rows(named=True):
        n = int(row["n"] or 0)
        cells = [_cell(row[k]) for k in keys] + [str(n)]
        for lv in levels:
            for m in ("final_rms", "average_rms"):
                cells.append(_fmt(row.get(f"{m}_{lv}_mean"), row.get(f"{m}_{lv}_sd"), n))
        rows.append(cells)
    blocks.append(Para("Mean ± sd over the complete seeds of each combination; the paper's "
                       "final errors: " + ", ".join(f"{lv} {PAPER_FINAL_RMS[lv]:.2f}"
                                                    for lv in levels) + "."))
    blocks.append(Table(head, rows))
    if figure is not None:
        blocks.append(Figure(figure, "Final (left) and average (right) test RMS per level "
                                     "and combination: bars the mean over complete seeds, dots "
                                     "one seed each, grey ticks the paper's final values."))

    blocks.append(Heading("Success rates"))
    blocks.append(Para("Share of the words executed successfully at test (every driven joint "
                       "within the success tolerance of the demonstrator's at the last step), "
                       "over the complete seeds."))
    rows = []
    for row in per.iter_rows(named=True):
        cells = [_cell(row[k]) for k in keys] + [str(int(row["n"] or 0))]
        for name in [*(f"success_{lv}" for lv in levels), "success_all"]:
            v = row.get(name)
            cells.append("–" if v is None else f"{100 * v:.0f} %")
        rows.append(cells)
    blocks.append(Table([*keys, "n", *levels, "all words"], rows))

    failed = table.filter(pl.col("status") == "failed")
    if failed.height:
        blocks.append(Heading("Failed tasks"))
        blocks.append(Bullets([f"`{row['combination']}` seed {row['seed']}: {row['error']}"
                               for row in failed.iter_rows(named=True)]))
    return blocks


def sweep_report(table: pl.DataFrame, meta: dict) -> str:
    """The sweep's short report (markdown)."""
    return to_markdown(sweep_blocks(table, meta))


def plot_sweep(table: pl.DataFrame, levels: list[str]):
    """Per level, the combinations' final and average test errors (bars: mean over complete
    seeds; dots: the seeds), the paper's final values as grey ticks."""
    from . import plots

    done = table.filter(pl.col("status") == "complete")
    combos = table["combination"].unique(maintain_order=True).to_list()
    legend_h = 0.22 * ((len(combos) + 2) // 2)
    fig, axes = plots.figure(2, 1, height=3.4 + legend_h,
                             margins=plots.Margins(top=0.3, bottom=0.45 + legend_h, left=0.8,
                                                   wgap=0.7))
    width = 0.8 / max(1, len(combos))
    cmap = plots.plt.get_cmap("tab10")
    for ax, m in zip(axes[0], ("final_rms", "average_rms"), strict=True):
        for c, combo in enumerate(combos):
            rows = done.filter(pl.col("combination") == combo)
            xs = [i + (c - (len(combos) - 1) / 2) * width for i in range(len(levels))]
            means = [rows[f"{m}_{lv}"].mean() if rows.height else None for lv in levels]
            ax.bar(xs, [np.nan if v is None else v for v in means], width * 0.92,
                   color=cmap(c % 10), label=combo)
            for x, lv in zip(xs, levels, strict=True):
                pts = rows[f"{m}_{lv}"].drop_nulls().to_numpy()
                ax.scatter(np.full(len(pts), x), pts, s=8, color="black", zorder=3)
        if m == "final_rms":
            for i, lv in enumerate(levels):
                ax.plot([i - 0.45, i + 0.45], [PAPER_FINAL_RMS[lv]] * 2,
                        color=plots.PAPER_COLOUR, lw=2, label="paper" if i == 0 else None)
        ax.set_xticks(range(len(levels)), levels)
        ax.set_ylabel(f"{m.split('_')[0]} RMS at test, rad")
        ax.grid(axis="y", alpha=0.3)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=2, frameon=False,
               fontsize=plots.SMALL)
    return fig


def write_sweep_results(folder: str | Path) -> tuple[Path, Path]:
    """Write ``results.parquet``, ``report.md``, ``report.html`` and its figure into the sweep
    folder (each rewritten whole on a resume); returns the table's and the report's paths."""
    folder = Path(folder)
    meta = read_sweep(folder)
    table = sweep_table(folder)
    # the sweep's own state, rewritten whole on each resume
    write_bytes(folder / SWEEP_RESULTS, parquet_bytes(table), replace=True)
    levels = [lv for lv in LEVELS if f"final_rms_{lv}" in table.columns]
    figure = None
    if levels and table.filter(pl.col("status") == "complete").height:
        write_bytes(folder / SWEEP_FIGURE, png_bytes(plot_sweep(table, levels)), replace=True)
        figure = SWEEP_FIGURE
    blocks = sweep_blocks(table, meta, figure)
    write_text(folder / SWEEP_REPORT, to_markdown(blocks), replace=True)
    write_text(folder / SWEEP_REPORT_HTML, to_html(blocks, f"Sweep: {folder.name}", folder),
               replace=True)
    return folder / SWEEP_RESULTS, folder / SWEEP_REPORT_HTML
