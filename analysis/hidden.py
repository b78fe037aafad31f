"""Hidden activations at test: each word's pattern over the 8 hidden units, grouped by module.

At test the weights are frozen and the input is the word alone, so a word's hidden (and
output) activations are the same at every step of its test action; ``test_states`` keeps their
mean per replication and word.  That frame is the input of the other test-time studies
(transfer signature, module activity), which compare words within a replication and so do not
depend on how a network labels its units.

The mean over replications does: the modular wiring fixes which *module* a unit belongs to,
but two networks can compute the same function with the two units of a module swapped, or
with a unit's sign flipped (the bipolar sigmoid is odd: negate the unit's incoming weights,
bias and outgoing weights and nothing else changes).  ``align_units`` picks, per replication
and module, the one of those 8 relabellings that brings its patterns closest to the first
replication's; only then are replications averaged.  The aligned units are what the heatmap
shows; the raw ones are in ``test_states``.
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


_RELABEL = [(perm, signs) for perm in ((0, 1), (1, 0))
            for signs in ((1, 1), (1, -1), (-1, 1), (-1, -1))]


def align_units(states: pl.DataFrame, meta: RunMeta) -> pl.DataFrame:
    """``states`` with each replication's hidden units relabelled, per module, by the swap and
    sign flips (which leave the network's function unchanged) that best match the first
    replication's patterns over the words both have.  Needs modules of two units."""
    if meta.module_size != 2 or not states.height:
        return states
    reference = states.filter(pl.col("replication") == states["replication"].min())
    ref = {w: row for w, row in zip(reference["word"], reference.select(H).to_numpy(),
                                    strict=True)}
    parts = []
    for _, group in states.group_by("replication", maintain_order=True):
        x = group.select(H).to_numpy().copy()
        common = [i for i, w in enumerate(group["word"]) if w in ref]
        r = np.array([ref[group["word"][i]] for i in common])
        for _, units in meta.modules:
            cols = np.array(units)
            mine, target = x[common][:, cols], r[:, cols]
            costs = [float(((mine[:, list(perm)] * signs - target) ** 2).sum())
                     for perm, signs in _RELABEL]
            perm, signs = _RELABEL[int(np.argmin(costs))]
            x[:, cols] = x[:, cols[list(perm)]] * signs
        parts.append(group.with_columns(*[pl.Series(h, x[:, i]) for i, h in enumerate(H)]))
    return pl.concat(parts)


def unit_module(meta: RunMeta) -> dict[int, str]:
    return {u: name for name, units in meta.modules for u in units}


def hidden_at_test(states: pl.DataFrame, meta: RunMeta) -> pl.DataFrame:
    """Table: word x unit, mean and sd over replications of the aligned units, with each
    unit's module."""
    long = align_units(states, meta).unpivot(index=WORD_KEYS, on=H, variable_name="unit",
                                             value_name="activation")
    long = long.with_columns(pl.col("unit").str.slice(1).cast(pl.Int8))
    table = spread(long, ["word", "word_name", "level", "unit"], ["activation"])
    return table.with_columns(module=pl.col("unit").replace_strict(unit_module(meta),
                                                                   return_dtype=pl.String))


def hidden_at_test_raw_sd(states: pl.DataFrame) -> float:
    """The mean sd over replications of a word's unit, without aligning the units."""
    sd = states.group_by("word").agg(*[pl.col(h).std(ddof=1) for h in H])
    return float(sd.select(pl.mean_horizontal(H)).to_series().mean())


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
    fig, axes = plots.figure(1, 1, width=8.6, height=0.38 * len(words) + 1.4,
                             margins=plots.Margins(left=1.85, right=1.0, top=0.75, bottom=0.4))
    ax = axes[0][0]
    im = ax.imshow(mean, cmap="RdBu_r", vmin=-1, vmax=1, aspect="auto")
    for i in range(len(words)):
        for j in range(n_units):
            if np.isfinite(mean[i, j]):
                text = f"{mean[i, j]:+.2f}" + (f"\n±{sd[i, j]:.2f}" if np.isfinite(sd[i, j])
                                               else "")
                ax.text(j, i, text, ha="center", va="center", fontsize=plots.SMALL,
                        color="white" if abs(mean[i, j]) > 0.6 else "black")
    ax.set_yticks(range(len(words)), [f"{w.name} ({w.level_name})" for w in words])
    ax.set_xticks(range(n_units), [f"h{u}" for u in range(n_units)])
    for _, units in meta.modules:
        if units[0] > 0:
            ax.axvline(units[0] - 0.5, color="black", lw=1.5)
    top = ax.secondary_xaxis("top")
    top.set_xticks([(u[0] + u[-1]) / 2 for _, u in meta.modules],
                   [name for name, _ in meta.modules])
    top.tick_params(length=0)
    previous = None
    for i, w in enumerate(words):
        if previous is not None and w.level != previous:
            ax.axhline(i - 0.5, color="black", lw=0.8, ls=":")
        previous = w.level
    plots.colorbar(fig, ax, im, "hidden activation (bipolar sigmoid)")
    plots.title(fig, f"Hidden activation of each word at test (units aligned; mean ± sd over "
                     f"{plots.over(table)})")
    return plots.save(fig, path)
