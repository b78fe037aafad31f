"""A 2-D picture of the hidden space: PCA of the hidden states, early vs late in training.

For each word, "early" is the first epoch it was trained in (BG epoch 0 for a basic word, the
first HG1 epoch for a first-order word, ...) and "late" the last; its states there are every
step it was the input (thinned to at most ``PER_WORD`` evenly spaced states each).  The PCA is
fitted per replication on early and late states together, so both panels share axes and
distances can be compared.  A network's axes are its own (units are not aligned across
replications), so the picture shows one replication; the spread over replications is in the
table: variance explained by the two components, and the separation ratio (mean distance
between word centroids / mean distance of states to their word's centroid) in the plane,
early and late.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import polars as pl

from grounding.core.names import level_name
from grounding.logging.schema import STAGE_CODE

from . import plots
from .hidden import H
from .meta import RunMeta
from .stats import spread

PER_WORD = 40
MARKERS = {0: "o", 1: "s", 2: "^", 3: "D"}


def early_late(steps: pl.DataFrame) -> pl.DataFrame:
    """Per replication: the thinned hidden states of each word's first and last training
    epoch, with ``when`` = "early" / "late"."""
    train = steps.filter(pl.col("stage") < STAGE_CODE["TEST"]).select(
        "replication", "global_epoch", "word", "word_name", "level",
        *[pl.col("hidden").arr.get(i).cast(pl.Float64).alias(h) for i, h in enumerate(H)])
    ge = pl.col("global_epoch")
    tagged = pl.concat([
        train.filter(ge == ge.min().over("word")).with_columns(when=pl.lit("early")),
        train.filter(ge == ge.max().over("word")).with_columns(when=pl.lit("late")),
    ])
    keys = ["word", "when"]
    every = (pl.len().over(keys) / PER_WORD).ceil().cast(pl.Int64)
    return tagged.filter(pl.int_range(pl.len()).over(keys) % every == 0)


def _separation(xy: np.ndarray, labels: np.ndarray) -> tuple[float, float]:
    words = np.unique(labels)
    cents = np.array([xy[labels == w].mean(0) for w in words])
    within = float(np.mean([np.linalg.norm(xy[labels == w] - c, axis=1).mean()
                            for w, c in zip(words, cents, strict=True)]))
    d = np.linalg.norm(cents[:, None] - cents[None], axis=-1)
    between = float(d[np.triu_indices(len(words), 1)].mean()) if len(words) > 1 else np.nan
    return within, between


def fit(states: pl.DataFrame) -> tuple[pl.DataFrame, dict]:
    """PCA of one replication's states: the states with ``pc1``, ``pc2``, and its numbers."""
    x = states.select(H).to_numpy()
    centred = x - x.mean(0)
    _, s, vt = np.linalg.svd(centred, full_matrices=False)
    xy = centred @ vt[:2].T
    var = s**2 / max(float((s**2).sum()), 1e-300)
    out = states.with_columns(pc1=pl.Series(xy[:, 0]), pc2=pl.Series(xy[:, 1]))
    numbers = {"replication": int(states["replication"][0]),
               "explained_pc1": float(var[0]), "explained_pc2": float(var[1])}
    when = states["when"].to_numpy()
    words = states["word"].to_numpy()
    for tag in ("early", "late"):
        sel = when == tag
        within, between = _separation(xy[sel], words[sel])
        numbers |= {f"within_{tag}": within, f"between_{tag}": between,
                    f"ratio_{tag}": between / within if within > 0 else np.nan}
    return out, numbers


def table(numbers: list[dict]) -> pl.DataFrame:
    per_rep = pl.DataFrame(numbers).fill_nan(None)
    keys = [k for k in per_rep.columns if k != "replication"]
    return spread(per_rep.with_columns(all=pl.lit(1)), ["all"], keys).drop("all")


def plot_projection(points: pl.DataFrame, meta: RunMeta, path: Path) -> Path:
    """Early | late panels of one replication's PCA plane, a colour per word, a marker per
    level, each word's name by its centroid (pushed apart where names would overlap)."""
    fig, axes = plots.figure(2, 1, height=5.3, sharex=True, sharey=True,
                             margins=plots.Margins(top=0.75, bottom=0.95, wgap=0.3))
    cmap = plots.plt.get_cmap("tab20")
    order = {w.name: i for i, w in enumerate(meta.words)}
    labels = []
    for ax, tag in zip(axes[0], ("early", "late"), strict=True):
        p = points.filter(pl.col("when") == tag)
        centroids = []
        for name in sorted(set(p["word_name"].cast(pl.String)), key=order.get):
            q = p.filter(pl.col("word_name") == name)
            w = meta.word(name)
            colour = cmap(order[name] % 20)
            ax.scatter(q["pc1"], q["pc2"], s=10, color=colour, marker=MARKERS.get(w.level, "o"),
                       alpha=0.7)
            centroids.append((float(q["pc1"].mean()), float(q["pc2"].mean()), name, colour))
        labels.append((ax, centroids))
        ax.set_title(f"{tag}: each word's {'first' if tag == 'early' else 'last'} training "
                     "epoch")
        ax.set_xlabel("PC 1")
        ax.grid(alpha=0.3)
        ax.margins(x=0.14, y=0.08)  # room for the names at the edges
    for ax, centroids in labels:  # after both panels' points: the shared limits are final
        xs, ys, names, colours = zip(*centroids, strict=True) if centroids else ((),) * 4
        plots.spread_labels(ax, xs, ys, names, colours=colours)
    axes[0][0].set_ylabel("PC 2")
    levels = sorted({w.level for w in meta.words})
    handles = [plots.plt.Line2D([], [], ls="", marker=MARKERS.get(lv, "o"), color="#555555",
                                label=f"{level_name(lv)} words")
               for lv in levels]
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), frameon=False,
               title="marker: the word's level", bbox_to_anchor=(0.5, 0.0))
    rep = int(points["replication"][0])
    plots.title(fig, f"Hidden states in the plane of their first two principal components "
                     f"(replication {rep}; a colour per word)")
    return plots.save(fig, path)

