"""Module activity by level: which parts of the network a word uses (synthetic brain imaging).

Cangelosi & Parisi (2004) imaged their agents' networks by averaging the activity of each
layer for each word class.  Here the "regions" are the four modules (left arm, right arm,
lifts, wheels), and two measures are taken per word at test: the hidden activity of the
module (mean |h| over its units) and its motor drive (mean |output| over its outputs; the
module is *used* by the word when the drive is at least ``signature.DRIVEN``).  Per level they
are averaged over the level's words within a replication, then over replications.  If the
composite words are built from their definitions, HG1 words should use about two modules
where a basic word uses one, and HG2 words two or three.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import polars as pl

from . import plots
from .hidden import WORD_KEYS
from .meta import RunMeta, level_names
from .signature import DRIVEN
from .stats import spread


def per_word(states: pl.DataFrame, meta: RunMeta) -> pl.DataFrame:
    """Per replication, word and module: ``activity``, ``drive`` and ``used``."""
    parts = []
    for module, units in meta.modules:
        parts.append(states.select(
            *WORD_KEYS, pl.lit(module).alias("module"),
            activity=pl.mean_horizontal([pl.col(f"h{u}").abs() for u in units]),
            drive=pl.mean_horizontal([pl.col(f"o{u}").abs() for u in units])))
    out = pl.concat(parts).with_columns(used=pl.col("drive") >= DRIVEN)
    return out.with_columns(pl.col("module").cast(pl.Enum([m for m, _ in meta.modules])))


def level_table(words: pl.DataFrame) -> pl.DataFrame:
    """Per level and module: activity, drive and share of the level's words using it."""
    per_rep = (words.group_by("replication", "level", "module")
               .agg(pl.col("activity").mean(), pl.col("drive").mean(),
                    used=pl.col("used").cast(pl.Float64).mean()))
    return spread(per_rep, ["level", "module"], ["activity", "drive", "used"]).with_columns(
        level_name=level_names(pl.col("level")))


def modules_used(words: pl.DataFrame) -> pl.DataFrame:
    """Per level: how many modules a word of the level uses (mean over words, then reps)."""
    per_word_count = words.group_by("replication", "word", "level").agg(
        n_used=pl.col("used").sum())
    per_rep = per_word_count.group_by("replication", "level").agg(pl.col("n_used").mean())
    return spread(per_rep, ["level"], ["n_used"]).with_columns(
        level_name=level_names(pl.col("level")))


def plot_modules(words: pl.DataFrame, table: pl.DataFrame, meta: RunMeta, path: Path) -> Path:
    """Left: words x modules, motor drive (mean over replications).  Right: hidden activity
    and drive per level and module (±sd)."""
    mods = [m for m, _ in meta.modules]
    names = [w for w in meta.words if w.name in set(words["word_name"].cast(pl.String))]
    mean = (words.group_by("word_name", "module").agg(pl.col("drive").mean()))
    grid = np.full((len(names), len(mods)), np.nan)
    row = {w.name: i for i, w in enumerate(names)}
    for r in mean.iter_rows(named=True):
        grid[row[r["word_name"]], mods.index(r["module"])] = r["drive"]
    fig, axes = plots.figure(3, 1, height=0.3 * len(names) + 1.9, width_ratios=[1.3, 1, 1],
                             margins=plots.Margins(left=1.85, top=0.75, bottom=0.85, wgap=1.05))
    ax = axes[0][0]
    im = ax.imshow(grid, cmap="viridis", vmin=0, vmax=max(1e-6, float(np.nanmax(grid))),
                   aspect="auto")
    for i in range(len(names)):
        for j in range(len(mods)):
            if np.isfinite(grid[i, j]):
                ax.text(j, i, f"{grid[i, j]:.2f}", ha="center", va="center",
                        fontsize=plots.SMALL,
                        color="white" if grid[i, j] < 0.6 * np.nanmax(grid) else "black")
    ax.set_yticks(range(len(names)), [f"{w.name} ({w.level_name})" for w in names])
    ax.set_xticks(range(len(mods)), mods, rotation=30, ha="right")
    ax.set_title("motor drive per word (mean |output|)")
    plots.colorbar(fig, ax, im)
    levels = sorted(table["level"].unique().to_list())
    width = 0.8 / len(levels)
    for ax, key, title in ((axes[0][1], "activity", "hidden: mean |h|"),
                           (axes[0][2], "drive", "motor: mean |output|")):
        for k, level in enumerate(levels):
            sub = {r["module"]: r for r in table.filter(pl.col("level") == level)
                   .iter_rows(named=True)}
            xs = np.arange(len(mods)) + (k - (len(levels) - 1) / 2) * width
            ax.bar(xs, [sub[m][f"{key}_mean"] if m in sub else np.nan for m in mods],
                   width * 0.95, yerr=[(sub[m][f"{key}_sd"] or 0) if m in sub else 0
                                       for m in mods],
                   capsize=2, color=plots.level_colour(level),
                   label=next(iter(sub.values()))["level_name"] if sub else None)
        ax.set_xticks(range(len(mods)), mods, rotation=30, ha="right")
        ax.set_title(f"{title} by level")
        ax.legend(loc="upper left")
        ax.grid(axis="y", alpha=0.3)
    plots.title(fig, f"Module activity at test by word level ({plots.over(table)})")
    return plots.save(fig, path)
