"""Transfer excess: a composite word's error against what its defining words predict.

The paper reads the growing gap between average and final error at higher levels as an effect of
grounding depth (section 3: "the level of grounding transfer of a word has a clear effect on the
behavior it generates").  But a composite word moves more joints than each of its defining words,
and the network, which hears only the word, answers with a steady command that cannot follow the
demonstrator's trajectory; so a composite's RMS error grows with its joint count alone.  Every
composite in the paper's lexicon is made of words that drive disjoint joints, so the error to
expect if transfer added nothing is the quadrature sum of its defining words' errors (RMS over
the same 8 joints): ``sqrt(e_a^2 + e_b^2)``.  Only the excess, observed minus that, speaks of
transfer; the claim about depth holds only if the excess grows with the level.

Errors are the test stage's, per replication; the prediction uses the defining words' own test
errors in the same replication.
"""

from __future__ import annotations

import polars as pl

from grounding.logging.schema import STAGE_CODE

from . import plots
from .document import Block, Figure, Heading, Para, Table
from .meta import RunMeta, level_names
from .stats import REP, fmt, spread

TEST = STAGE_CODE["TEST"]
MEASURES = ("final", "average")


def excess_per_replication(scored: pl.DataFrame, meta: RunMeta) -> pl.DataFrame:
    """One row per replication and composite word: observed, predicted and excess errors."""
    test = scored.filter(pl.col("stage") == TEST).select(
        REP, "word_name", "level", *MEASURES)
    rows = []
    for word in meta.composite:
        observed = test.filter(pl.col("word_name") == word.name)
        parts = [test.filter(pl.col("word_name") == p).select(
            REP, *(pl.col(m).alias(f"{m}_{i}") for m in MEASURES))
            for i, p in enumerate(word.parts)]
        frame = observed
        for part in parts:
            frame = frame.join(part, on=REP, how="inner")
        if not frame.height:
            continue
        predicted = [(sum(pl.col(f"{m}_{i}") ** 2 for i in range(len(parts)))).sqrt()
                     .alias(f"{m}_predicted") for m in MEASURES]
        frame = frame.with_columns(predicted, definition=pl.lit(word.definition))
        frame = frame.with_columns(*(
            (pl.col(m) - pl.col(f"{m}_predicted")).alias(f"{m}_excess") for m in MEASURES))
        rows.append(frame.select(REP, "word_name", "level", "definition",
                                 *(c for m in MEASURES
                                   for c in (m, f"{m}_predicted", f"{m}_excess"))))
    return pl.concat(rows) if rows else pl.DataFrame()


def _values() -> list[str]:
    return [c for m in MEASURES for c in (m, f"{m}_predicted", f"{m}_excess")]


def word_excess(per_rep: pl.DataFrame) -> pl.DataFrame:
    return spread(per_rep, ["word_name", "level", "definition"], _values()).sort(
        "level", "word_name")


def level_excess(per_rep: pl.DataFrame) -> pl.DataFrame:
    """Per level: the mean over its composite words in each replication, then over them."""
    per_level = per_rep.group_by(REP, "level").agg(pl.col(c).mean() for c in _values())
    return spread(per_level, ["level"], _values()).with_columns(
        level_name=level_names(pl.col("level")))


def sentence(levels: pl.DataFrame) -> str:
    rows = list(levels.sort("level").iter_rows(named=True))
    parts = [f"{r['level_name']} final {r['final_excess_mean']:+.3f} rad, average "
             f"{r['average_excess_mean']:+.3f}" for r in rows]
    text = ("Observed minus predicted error, mean over each level's composite words: "
            + "; ".join(parts) + ".")
    if len(rows) < 2:
        return text + " With one composite level there is no trend to judge."
    verdicts = []
    for m in MEASURES:
        values = [r[f"{m}_excess_mean"] for r in rows]
        grows = all(b > a for a, b in zip(values, values[1:], strict=False))
        verdicts.append(f"the {m} excess {'grows' if grows else 'does not grow'} with the level")
    supported = all("does not" not in v for v in verdicts)
    top = rows[-1]
    if top["average_mean"]:
        text += (f" At {top['level_name']} the average excess is "
                 f"{100 * top['average_excess_mean'] / top['average_mean']:.0f} % of the "
                 f"observed average error; the rest is what the defining words predict.")
    return (text + " " + verdicts[0].capitalize() + " and " + verdicts[1] + ", so this run "
            + ("supports" if supported else "does not support")
            + " the claim that a less directly grounded word is executed less well beyond what "
              "its joint count alone predicts.")


def plot(words: pl.DataFrame, path) -> object:
    fig, axes = plots.figure(ncols=2, width=min(plots.PAGE_WIDTH, 1.1 * words.height + 3.0),
                             height=3.9, margins=plots.Margins(top=0.4, bottom=1.05,
                                                               wgap=0.75))
    names = words["word_name"].to_list()
    xs = list(range(len(names)))
    for ax, m in zip(axes[0], ("average", "final"), strict=True):
        colours = [plots.level_colour(level) for level in words["level"]]
        ax.bar([x - 0.2 for x in xs], plots.nan_to_zero(words[f"{m}_mean"]), width=0.4,
               yerr=plots.nan_to_zero(words[f"{m}_sd"]), color=colours, label="observed")
        ax.bar([x + 0.2 for x in xs], plots.nan_to_zero(words[f"{m}_predicted_mean"]),
               width=0.4, color="white", edgecolor=colours, hatch="//",
               label="predicted: √(Σ defining²)")
        ax.set_xticks(xs, names, rotation=35, ha="right")
        ax.set_ylabel(f"{m} RMS error at test (rad)")
        ax.set_title(f"{m.capitalize()} error: composite vs its defining words")
        ax.legend(loc="upper left", fontsize=plots.SMALL)
        ax.margins(y=0.25)
    return plots.save(fig, path)


def section(ctx) -> list[Block]:
    blocks: list[Block] = [Heading("Transfer excess: composite words against their defining "
                                   "words")]
    per_rep = excess_per_replication(ctx.data.cat("scored"), ctx.meta) \
        if ctx.data.cat("scored").height else pl.DataFrame()
    if not per_rep.height:
        return blocks + [Para("No composite word and its defining words were all tested in one "
                              "replication, so there is no excess to compute.")]
    words, levels = word_excess(per_rep), level_excess(per_rep)
    ctx.table("transfer_excess_words", words, "per composite word: observed, predicted "
              "(quadrature sum of its defining words) and excess test errors")
    ctx.table("transfer_excess_levels", levels, "per level: the same, averaged over the "
              "level's composite words")
    rows = [[r["word_name"], r["definition"], fmt(r["final_mean"], r["final_sd"]),
             fmt(r["final_predicted_mean"], r["final_predicted_sd"]),
             fmt(r["final_excess_mean"], r["final_excess_sd"]),
             fmt(r["average_mean"], r["average_sd"]),
             fmt(r["average_predicted_mean"], r["average_predicted_sd"]),
             fmt(r["average_excess_mean"], r["average_excess_sd"])]
            for r in words.iter_rows(named=True)]
    blocks.append(Para(
        "A composite word moves the joints of all its defining words, and a steady command "
        "cannot follow the demonstrator's trajectory on any of them, so its error grows with "
        "its joint count alone. Its defining words drive disjoint joints, so the error to "
        "expect if transfer added nothing is the quadrature sum of theirs; only the excess "
        "speaks of transfer."))
    blocks.append(Table(["word", "definition", "final", "final predicted", "final excess",
                         "average", "average predicted", "average excess"], rows,
                        "Test stage, rad, mean ± sd over replications."))
    level_rows = [[r["level_name"], fmt(r["final_excess_mean"], r["final_excess_sd"]),
                   fmt(r["average_excess_mean"], r["average_excess_sd"])]
                  for r in levels.sort("level").iter_rows(named=True)]
    blocks.append(Table(["level", "final excess (rad)", "average excess (rad)"], level_rows,
                        "Mean over the level's composite words, then ± sd over replications."))
    blocks.append(Para(sentence(levels)))
    path = plot(words, ctx.figure("transfer_excess", "composite words against the quadrature "
                                  "sum of their defining words' errors"))
    blocks.append(Figure(path.name, "Each composite word's test error (filled, ± sd) beside "
                                    "the error its defining words predict (hatched), coloured "
                                    "by level."))
    return blocks
