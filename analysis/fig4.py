"""Fig. 4 of the paper: average and final posture error after training, per level.

"After training" is the test stage: every word once by name alone, no teacher.  A level's value
in a replication is the mean over its words (as the runner's summary computes it), then mean
and sd over replications.  The paper reports the final errors in the text (section 3: BG 0.08,
HG1 0.05, HG2 0.09, "averaged over the 10 replications"); for the average errors it gives only
the bars of Fig. 4's left graph, no numbers, and says average > final, more so at higher
levels.  ``level_table`` also carries the runner's ``summary.json`` values, so the report can
show that the two computations agree.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import polars as pl

from grounding.core.names import PAPER_FINAL_RMS, level_name
from grounding.logging.schema import STAGE_CODE

from . import plots
from .curves import per_level
from .meta import RunMeta, level_names
from .stats import num, spread

TEST = STAGE_CODE["TEST"]


def test_levels(scored: pl.DataFrame) -> pl.DataFrame:
    """Per replication and level, the test errors (mean over the level's words)."""
    return per_level(scored.filter(pl.col("stage") == TEST)).with_columns(
        level_name=level_names(pl.col("level")))


def level_table(scored: pl.DataFrame, summary: dict | None) -> pl.DataFrame:
    """Per level: ours (mean, sd, n), the paper's final value, and summary.json's values."""
    table = spread(test_levels(scored), ["level"], ["final", "average"]).with_columns(
        level_name=level_names(pl.col("level")))
    levels = (summary or {}).get("levels", {})

    def from_summary(key: str, stat: str) -> list[float | None]:
        return [levels.get(n, {}).get(key, {}).get(stat) for n in table["level_name"]]

    return table.with_columns(
        paper_final=pl.Series([PAPER_FINAL_RMS.get(n) for n in table["level_name"]],
                              dtype=pl.Float64),
        summary_final_mean=pl.Series(from_summary("final_rms", "mean"), dtype=pl.Float64),
        summary_final_sd=pl.Series(from_summary("final_rms", "sd"), dtype=pl.Float64),
        summary_average_mean=pl.Series(from_summary("average_rms", "mean"),
                                       dtype=pl.Float64),
        summary_average_sd=pl.Series(from_summary("average_rms", "sd"), dtype=pl.Float64),
    )


def word_table(scored: pl.DataFrame, meta: RunMeta) -> pl.DataFrame:
    """Per word at test: errors over replications and the share of replications in which all
    joints ended within the config's success tolerance."""
    test = scored.filter(pl.col("stage") == TEST).with_columns(
        success=(pl.col("final_max_joint_error") <= meta.success_tolerance).cast(pl.Float64))
    return spread(test, ["word", "word_name", "level"], ["final", "average", "success"])


def summary_agreement(table: pl.DataFrame) -> float | None:
    """Largest |ours - summary.json| over the level means, or None without a summary."""
    diffs = table.select(
        (pl.col("final_mean") - pl.col("summary_final_mean")).abs().max().alias("f"),
        (pl.col("average_mean") - pl.col("summary_average_mean")).abs().max().alias("a"))
    values = [v for v in diffs.row(0) if v is not None]
    return max(values) if values else None


def plot_fig4(table: pl.DataFrame, per_rep: pl.DataFrame, path: Path) -> Path:
    """The paper's two panels: average (left) and final (right) error at test per level, ours
    as bars (mean ± sd, a dot per replication), the paper's reported final values beside."""
    fig, axes = plots.figure(2, 1, width=6.4, height=3.4, sharey=True,
                             margins=plots.Margins(left=0.7, right=0.15, bottom=0.62, top=0.62,
                                                   wgap=0.25))
    levels = table["level"].to_list()
    x = np.arange(len(levels))
    for ax, key, title in zip(axes[0], ("average", "final"),
                              ("Average posture error", "Final posture error"), strict=True):
        width = 0.38 if key == "final" else 0.55
        shift = -width / 2 if key == "final" else 0.0
        ax.bar(x + shift, table[f"{key}_mean"], width,
               yerr=plots.nan_to_zero(table[f"{key}_sd"]), capsize=3,
               color=[plots.level_colour(lv) for lv in levels], label="this run")
        tops = table[f"{key}_mean"].to_numpy() + plots.nan_to_zero(table[f"{key}_sd"])
        for xi, mean, y in zip(x, table[f"{key}_mean"], tops, strict=True):
            ax.text(xi + shift, y, num(mean), ha="center", va="bottom", fontsize=plots.SMALL)
        for i, lv in enumerate(levels):
            pts = per_rep.filter(pl.col("level") == lv)[key].to_numpy()
            jitter = np.linspace(-0.08, 0.08, len(pts)) if len(pts) > 1 else np.zeros(1)
            ax.scatter(i + shift + jitter[: len(pts)], pts, s=7, color="black", zorder=3)
        if key == "final":
            paper = [PAPER_FINAL_RMS.get(level_name(lv), np.nan) for lv in levels]
            ax.bar(x + width / 2, paper, width, color=plots.PAPER_COLOUR, alpha=0.7,
                   label="paper (section 3)")
            for xi, p in zip(x, paper, strict=True):
                if np.isfinite(p):
                    ax.text(xi + width / 2, p, f"{p:.2f}", ha="center", va="bottom",
                            fontsize=plots.SMALL)
            ax.legend(loc="upper left")
        else:
            ax.set_xlabel("(the paper gives this panel no numbers)", fontsize=plots.SMALL,
                          color="#555555")
        ax.set_xticks(x, [level_name(lv) for lv in levels])
        ax.set_title(title)
        ax.grid(axis="y", alpha=0.3)
        ax.margins(y=0.3)
    axes[0][0].set_ylabel("RMS posture error at test, rad")
    plots.title(fig, f"Fig. 4: errors after training per level (mean ± sd over "
                     f"{plots.over(table)})")
    return plots.save(fig, path)
