"""Hidden activations at test: each word's pattern over the 8 hidden units, grouped by module.

At test the weights are frozen and the input is the word alone, so a word's hidden (and
output) activations are the same at every step of its test action; ``test_states`` keeps their
mean per replication and word.  That frame is the input of the other test-time studies
(transfer signature, module activity).

Caution when reading the mean over replications: units are not aligned across networks.  The
modular wiring fixes which *module* a unit belongs to, but within a module the two units may
swap roles or signs from one replication to the next, so a large sd can mean "different
networks found different codes", not noise.  The studies built on this frame compare words
within a replication first and only then average, which avoids the problem.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import polars as pl

from grounding.logging.schema import N_HIDDEN, N_JOINTS, STAGE_CODE

from . import plots
from .meta import RunMeta
from .stats import spread

H = [f"h{i}" for i in range(N_HIDDEN)]
OUTS = [f"o{i}" for i in range(N_JOINTS)]
WORD_KEYS = ["replication", "word", "word_name", "level"]


def test_states(steps: pl.DataFrame) -> pl.DataFrame:
    """Per replication and word: mean hidden ``h0..h7`` and output ``o0..o7`` at test."""
    test = steps.filter(pl.col("stage") == STAGE_CODE["TEST"])
    return (test.group_by(WORD_KEYS)
            .agg(*[pl.col("hidden").arr.get(i).cast(pl.Float64).mean().alias(h)
                   for i, h in enumerate(H)],
                 *[pl.col("output").arr.get(i).cast(pl.Float64).mean().alias(o)
                   for i, o in enumerate(OUTS)])
            .sort("replication", "word"))


def unit_module(meta: RunMeta) -> dict[int, str]:
    return {u: name for name, units in meta.modules for u in units}


def hidden_at_test(states: pl.DataFrame, meta: RunMeta) -> pl.DataFrame:
    """Table: word x unit, mean and sd over replications, with each unit's module."""
    long = states.unpivot(index=WORD_KEYS, on=H, variable_name="unit", value_name="activation")
    long = long.with_columns(pl.col("unit").str.slice(1).cast(pl.Int8))
    table = spread(long, ["word", "word_name", "level", "unit"], ["activation"])
    return table.with_columns(module=pl.col("unit").replace_strict(unit_module(meta),
                                                                   return_dtype=pl.String))


def plot_hidden_at_test(table: pl.DataFrame, meta: RunMeta, path: Path) -> Path:
    """Heatmap words x hidden units (mean over replications, sd in each cell), modules marked."""
    words = [w for w in meta.words if w.name in set(table["word_name"].cast(pl.String))]
    n_units = meta.n_hidden
    mean = np.full((len(words), n_units), np.nan)
    sd = np.full_like(mean, np.nan)
    index = {w.name: i for i, w in enumerate(words)}
    for r in table.iter_rows(named=True):
        i = index[r["word_name"]]
        mean[i, r["unit"]] = r["activation_mean"]
        sd[i, r["unit"]] = np.nan if r["activation_sd"] is None else r["activation_sd"]
    fig, axes = plots.figure(1, 1, width=7.5, height=0.36 * len(words) + 1.8)
    ax = axes[0][0]
    im = ax.imshow(mean, cmap="RdBu_r", vmin=-1, vmax=1, aspect="auto")
    for i in range(len(words)):
        for j in range(n_units):
            if np.isfinite(mean[i, j]):
                text = f"{mean[i, j]:+.2f}" + (f"\n±{sd[i, j]:.2f}" if np.isfinite(sd[i, j])
                                               else "")
                ax.text(j, i, text, ha="center", va="center", fontsize=6,
                        color="white" if abs(mean[i, j]) > 0.6 else "black")
    ax.set_yticks(range(len(words)), [f"{w.name} ({w.level_name})" for w in words], fontsize=7)
    ax.set_xticks(range(n_units), [f"h{u}" for u in range(n_units)], fontsize=8)
    for _, units in meta.modules:
        if units[0] > 0:
            ax.axvline(units[0] - 0.5, color="black", lw=1.5)
    top = ax.secondary_xaxis("top")
    top.set_xticks([(u[0] + u[-1]) / 2 for _, u in meta.modules],
                   [name for name, _ in meta.modules], fontsize=8)
    top.tick_params(length=0)
    previous = None
    for i, w in enumerate(words):
        if previous is not None and w.level != previous:
            ax.axhline(i - 0.5, color="black", lw=0.8, ls=":")
        previous = w.level
    fig.colorbar(im, ax=ax, label="hidden activation (bipolar sigmoid)", shrink=0.8)
    ax.set_title(f"Hidden activation of each word at test (mean ± sd over {plots.over(table)})",
                 fontsize=10, pad=8)
    return plots.save(fig, path)
