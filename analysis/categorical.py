"""Categorical-perception measures over training (after Cangelosi, Greco & Harnad 2000).

Categorical perception in a network is within-category compression and between-category
separation of its hidden representations as categories are learned.  Here a category is a
word.  The network hears only the word, so a word's "exemplars" in an epoch are the hidden
states it evokes at every step it is the input that epoch (its own trial and any recall of it
as a defining word); they differ only because the weights keep learning in between.  Per
replication and epoch:

- ``within``: mean over words of the mean Euclidean distance of the word's states to their
  centroid (compression = it falls);
- ``between``: mean pairwise distance between the words' centroids (separation = it rises);
- ``ratio`` = between / within.

Per stage, the first and last epochs are compared (``compression`` = within at the end /
within at the start, ``separation`` = between at the end / at the start), per replication and
then over replications.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import polars as pl

from grounding.logging.schema import STAGE_CODE, STAGES

from . import plots
from .hidden import H
from .meta import RunMeta
from .stats import spread

EPOCH_KEYS = ["replication", "stage", "global_epoch"]


def word_epochs(steps: pl.DataFrame) -> pl.DataFrame:
    """Per replication, epoch and word of training: the centroid ``h0..h7`` of its hidden
    states, ``within`` (mean distance to the centroid) and ``n`` states."""
    keys = [*EPOCH_KEYS, "word", "level"]
    train = steps.filter(pl.col("stage") < STAGE_CODE["TEST"]).select(
        *keys, *[pl.col("hidden").arr.get(i).cast(pl.Float64).alias(h) for i, h in enumerate(H)])
    # each state's distance to its group's centroid inside the group's aggregation: one
    # grouping serves the centroids and the distances (not a window, ``.over``, per unit)
    dist = pl.sum_horizontal([(pl.col(h) - pl.col(h).mean()) ** 2 for h in H]).sqrt()
    return (train.group_by(keys)
            .agg(*[pl.col(h).mean() for h in H], within=dist.mean(), n=pl.len())
            .sort(keys))


def per_epoch(words: pl.DataFrame) -> pl.DataFrame:
    """Per replication and epoch: ``within``, ``between``, ``ratio`` and ``n_words``."""
    rows = []
    for key, group in words.group_by(EPOCH_KEYS, maintain_order=True):
        c = group.select(H).to_numpy()
        k = len(c)
        if k > 1:
            d = np.sqrt(((c[:, None, :] - c[None, :, :]) ** 2).sum(-1))
            between = float(d[np.triu_indices(k, 1)].mean())
        else:
            between = float("nan")
        within = float(group["within"].mean())
        rows.append(dict(zip(EPOCH_KEYS, key, strict=True)) | {
            "within": within, "between": between,
            "ratio": between / within if within > 0 else float("nan"), "n_words": k})
    return pl.DataFrame(rows, schema_overrides={"replication": pl.Int16, "stage": pl.UInt8,
                                                "global_epoch": pl.Int32})


def epoch_table(epochs: pl.DataFrame) -> pl.DataFrame:
    return spread(epochs.fill_nan(None), ["stage", "global_epoch"], ["within", "between",
                                                                       "ratio"])


def stage_table(epochs: pl.DataFrame) -> pl.DataFrame:
    """Per stage: the measures at its first and last epoch, and their change."""
    ep = epochs.fill_nan(None)
    first = ep.filter(pl.col("global_epoch") == pl.col("global_epoch").min().over(
        "replication", "stage"))
    last = ep.filter(pl.col("global_epoch") == pl.col("global_epoch").max().over(
        "replication", "stage"))
    both = first.join(last, on=["replication", "stage"], suffix="_end").with_columns(
        compression=pl.col("within_end") / pl.col("within"),
        separation=pl.col("between_end") / pl.col("between"))
    out = spread(both, ["stage"], ["within", "within_end", "between", "between_end",
                                   "ratio", "ratio_end", "compression", "separation"])
    return out.with_columns(stage_name=pl.col("stage").replace_strict(
        dict(enumerate(STAGES)), return_dtype=pl.String))


def plot_categorical(table: pl.DataFrame, meta: RunMeta, path: Path) -> Path:
    """Three panels over the training epochs: within, between, ratio (mean ± sd, log y)."""
    fig, axes = plots.figure(3, 1, height=3.7, margins=plots.Margins(top=1.0, wgap=0.6))
    t = table.sort("global_epoch")
    for ax, key, title, colour in zip(
            axes[0], ("within", "between", "ratio"),
            ("within-word dispersion\n(compression: falls)",
             "between-word separation\n(rises)", "separation / dispersion"),
            ("#c44e52", "#4c72b0", "#55a868"), strict=True):
        plots.band(ax, t, "global_epoch", key, colour)
        plots.mark_stages(ax, meta)
        if key != "between":
            plots.log_axis(ax)
        ax.set_title(title, pad=14)
        ax.set_xlabel("epoch (all stages)")
        ax.grid(alpha=0.3, which="both")
    axes[0][0].set_ylabel("distance in hidden space")
    plots.title(fig, f"Categorical perception of words in the hidden layer "
                     f"({plots.over(table)})")
    return plots.save(fig, path)
