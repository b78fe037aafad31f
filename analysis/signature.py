"""The grounding-transfer signature: does a composite word reuse its definition's hidden codes?

Grounding transfer (section 2.3.2) trains a new word on the outputs its defining words produce.
In the modular network each module's two hidden units feed only that module's two outputs, so
if the transfer worked, a composite word's hidden pattern *on each module* should be close to
that of the defining word that drives the module (GRAB's left-arm units like
CLOSE_LEFT_ARM's, its right-arm units like CLOSE_RIGHT_ARM's).  The driver is judged as the
``merge`` transfer judges it: from the agent's own outputs (the defining word with the larger
mean |output| on the module's outputs, at test), never from the demonstrator.

Per replication, composite word and module: ``driver``; ``sim_driver``, similarity of the
word's module pattern to the driver's, 1 - distance / largest possible distance (2 sqrt(k) for
k units in [-1, 1]), so 1 is identical; ``sim_other`` to the other defining word;
``sim_baseline``, the mean similarity to the words outside the definition; ``driver_rank``,
the driver's rank by similarity among all lower-level words (1 = the nearest); ``driven``,
whether the driver moves the module at all (mean |output| >= DRIVEN); ``mixed``, whether the
two defining words each drive a different output of the module (ARMS_UP's lifts: LIFT_LEFT_ARM
one joint, LIFT_RIGHT_ARM the other), where the word needs a code neither part has.  A word's
overall ``score`` is the mean ``sim_driver`` over its driven modules, ``margin`` the same
minus the baseline: a margin near 0 would mean the word's code is no closer to its
definition than to any word.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import polars as pl

from grounding.core.names import level_name

from . import plots
from .hidden import OUTS, H
from .meta import RunMeta
from .stats import spread

DRIVEN = 0.1  # mean |output| over a module's outputs below which a word leaves it at rest


def _similarity(a: np.ndarray, b: np.ndarray) -> float:
    return float(1.0 - np.linalg.norm(a - b) / (2.0 * np.sqrt(len(a))))


def per_replication(states: pl.DataFrame, meta: RunMeta) -> pl.DataFrame:
    """One row per replication, composite word and module (see the module docstring)."""
    rows = []
    for rep, group in states.group_by("replication", maintain_order=True):
        names = group["word_name"].cast(pl.String).to_list()
        hid = dict(zip(names, group.select(H).to_numpy(), strict=True))
        out = dict(zip(names, group.select(OUTS).to_numpy(), strict=True))
        for word in meta.composite:
            if word.name not in hid or any(p not in hid for p in word.parts):
                continue
            lower = [w.name for w in meta.words if w.level < word.level and w.name in hid]
            outside = [n for n in hid if n != word.name and n not in word.parts]
            for module, units in meta.modules:
                drive = {p: float(np.abs(out[p][units]).mean()) for p in word.parts}
                driver = max(word.parts, key=drive.get)
                # per output unit of the module, the part driving it (as merge picks it)
                by_unit = {max(word.parts, key=lambda p, u=u: abs(out[p][u])) for u in units
                           if max(abs(out[p][u]) for p in word.parts) >= DRIVEN}
                other = next(p for p in word.parts if p != driver)
                mine = hid[word.name][units]
                sims = {n: _similarity(mine, hid[n][units]) for n in hid if n != word.name}
                ranked = sorted(lower, key=lambda n: -sims[n])
                rows.append({
                    "replication": rep[0], "word_name": word.name, "level": word.level,
                    "module": module, "driver": driver, "other": other,
                    "drive": drive[driver], "driven": drive[driver] >= DRIVEN,
                    "mixed": len(by_unit) > 1,
                    "sim_driver": sims[driver], "sim_other": sims[other],
                    "sim_baseline": float(np.mean([sims[n] for n in outside])) if outside
                    else None,
                    "driver_rank": ranked.index(driver) + 1,
                })
    frame = pl.DataFrame(rows, schema_overrides={"level": pl.Int8, "replication": pl.Int16})
    if not frame.height:
        return frame
    words = pl.Enum([w.name for w in meta.words])
    modules = pl.Enum([m for m, _ in meta.modules])
    return frame.with_columns(pl.col("word_name").cast(words), pl.col("module").cast(modules))


def module_table(per_rep: pl.DataFrame) -> pl.DataFrame:
    """Per word and module, mean and sd over replications; the driver as most often found."""
    values = ["sim_driver", "sim_other", "sim_baseline", "drive", "driver_rank"]
    table = spread(per_rep, ["word_name", "level", "module"], values)
    # a tie (as many replications for two drivers) goes to the one first in the alphabet,
    # so that two reports of one run name the same driver
    mode = (per_rep.group_by("word_name", "module", "driver").len()
            .group_by("word_name", "module")
            .agg(pl.col("driver").sort_by("len", "driver", descending=[True, False]).first(),
                 driver_share=pl.col("len").max() / per_rep["replication"].n_unique()))
    driven = per_rep.group_by("word_name", "module").agg(
        driven_share=pl.col("driven").cast(pl.Float64).mean(),
        mixed_share=pl.col("mixed").cast(pl.Float64).mean())
    return (table.join(mode, on=["word_name", "module"])
            .join(driven, on=["word_name", "module"]).sort("word_name", "module"))


def word_scores(per_rep: pl.DataFrame) -> pl.DataFrame:
    """Per replication and word: mean similarity to the drivers over driven modules (all
    modules if none is driven), and the margin over the baseline."""
    key = ["replication", "word_name"]
    use = (per_rep.with_columns(any_driven=pl.col("driven").any().over(key))
           .filter(pl.col("driven") | ~pl.col("any_driven")))
    return (use.group_by(*key, "level")
            .agg(score=pl.col("sim_driver").mean(),
                 margin=(pl.col("sim_driver") - pl.col("sim_baseline")).mean(),
                 nearest=(pl.col("driver_rank") == 1).cast(pl.Float64).mean(),
                 modules=pl.col("module").n_unique()))


def score_table(per_rep: pl.DataFrame) -> pl.DataFrame:
    return spread(word_scores(per_rep), ["word_name", "level"],
                  ["score", "margin", "nearest"]).sort("word_name")


def plot_signature(modules: pl.DataFrame, scores: pl.DataFrame, meta: RunMeta,
                   path: Path) -> Path:
    """Left: per composite word, similarity of each module's pattern to its driver's (bars,
    ±sd), the baseline as a black tick; undriven modules pale.  Right: the overall score."""
    words = [w for w in meta.composite if w.name in set(modules["word_name"].to_list())]
    mods = [m for m, _ in meta.modules]
    fig, axes = plots.figure(2, 1, height=4.4, width_ratios=[2.3, 1],
                             margins=plots.Margins(top=0.75, bottom=0.95, wgap=0.45))
    ax, ax2 = axes[0]
    width = 0.8 / len(mods)
    for j, module in enumerate(mods):
        sub = {r["word_name"]: r for r in modules.filter(pl.col("module") == module)
               .iter_rows(named=True)}
        xs = np.arange(len(words)) + (j - (len(mods) - 1) / 2) * width
        for x, w in zip(xs, words, strict=True):
            r = sub.get(w.name)
            if r is None:
                continue
            pale = r["driven_share"] < 0.5
            ax.bar(x, r["sim_driver_mean"], width * 0.95, color=plots.MODULE_COLOURS[j],
                   alpha=0.35 if pale else 1.0, yerr=r["sim_driver_sd"] or 0, capsize=1.5,
                   error_kw={"lw": 0.7}, hatch="///" if r["mixed_share"] >= 0.5 else None,
                   edgecolor="white", lw=0)
            if r["sim_baseline_mean"] is not None:
                ax.plot([x - width / 2, x + width / 2], [r["sim_baseline_mean"]] * 2,
                        color="black", lw=1.2)
    ax.set_xticks(range(len(words)), [w.name for w in words], rotation=30, ha="right")
    ax.set_ylabel("similarity of module pattern to its driver's")
    ax.set_ylim(0, 1.05)
    ax.set_title("Per module (pale: at rest in the definition; hatched: both defining "
                 "words drive it;\nblack tick: baseline, unrelated words)", fontsize=9)
    ax.legend(handles=[plots.patch(plots.MODULE_COLOURS[j], m) for j, m in enumerate(mods)],
              ncol=4, loc="lower left", fontsize=plots.SMALL)
    ax.grid(axis="y", alpha=0.3)
    by = {r["word_name"]: r for r in scores.iter_rows(named=True)}
    x = np.arange(len(words))
    ax2.bar(x, [by[w.name]["score_mean"] for w in words], 0.6,
            yerr=[by[w.name]["score_sd"] or 0 for w in words], capsize=2,
            color=[plots.level_colour(w.level) for w in words])
    ax2.bar(x, [by[w.name]["margin_mean"] for w in words], 0.3, color="black", alpha=0.6)
    ax2.set_xticks(x, [w.name for w in words], rotation=30, ha="right")
    ax2.set_ylim(min(0, *[by[w.name]["margin_mean"] for w in words]) - 0.05, 1.32)
    ax2.set_title("Overall (driven modules)", fontsize=9)
    levels = sorted({w.level for w in words})
    ax2.legend(handles=[plots.patch(plots.level_colour(lv), f"score, {level_name(lv)}")
                        for lv in levels] + [plots.patch("#555555", "margin over baseline")],
               fontsize=plots.SMALL, loc="upper center", ncol=2, handlelength=1,
               columnspacing=0.6)
    ax2.grid(axis="y", alpha=0.3)
    plots.title(fig, f"Grounding-transfer signature at test ({plots.over(modules)})")
    return plots.save(fig, path)
