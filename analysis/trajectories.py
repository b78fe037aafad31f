"""The recurrent network's hidden trajectories at test: a word's hidden states over its
action's steps, and whether a described word's trajectory passes near its parts'.

The paper's network hears only the word, so a test action carries one hidden pattern; the
recurrent network's (network.architecture = "recurrent") changes from step to step, and a
word is a trajectory.  Two studies read the TEST actions lazily (analysis/scan.py: the hidden
units, the word and the step within the action of the test stage alone):

- ``projected``: per replication, every test state of every word projected on the first two
  principal components of them all (one fit per replication: a network's axes are its own);
- ``nearest_parts``: per described word and step, the distance from its hidden state to the
  nearest state of each defining word's test trajectory, and which part is nearest.  A
  sequence word's first steps should lie nearest its first part and its last nearest its
  second; an "and" word's the part whose module it drives.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import polars as pl

from grounding.logging.schema import PHASE_CODE, STAGE_CODE

from . import plots
from .meta import RunMeta
from .scan import scan_run
from .source import Run


def test_states(run: Run) -> pl.DataFrame:
    """Every test step's hidden state: replication, word, word_name, trial_step, hidden."""
    return (scan_run(run)
            .filter((pl.col("stage") == STAGE_CODE["TEST"])
                    & (pl.col("phase") == PHASE_CODE["test"]))
            .select("replication", "word", "word_name", "trial_step", "hidden")
            .collect()
            .sort("replication", "word", "trial_step"))


def _matrix(frame: pl.DataFrame) -> np.ndarray:
    return np.asarray(frame["hidden"].to_numpy(), dtype=np.float64)


def projected(states: pl.DataFrame) -> tuple[pl.DataFrame, pl.DataFrame]:
    """The states with ``pc1`` and ``pc2`` (per replication's own fit), and per replication
    the share of the variance the two explain."""
    parts, explained = [], []
    for (rep,), group in states.group_by("replication", maintain_order=True):
        h = _matrix(group)
        centred = h - h.mean(axis=0)
        _, s, vt = np.linalg.svd(centred, full_matrices=False)
        pcs = centred @ vt[:2].T if len(s) >= 2 else np.zeros((len(h), 2))
        var = s ** 2
        explained.append({"replication": rep,
                          "explained": float(var[:2].sum() / var.sum()) if var.sum() else 0.0})
        parts.append(group.drop("hidden").with_columns(pc1=pl.Series(pcs[:, 0]),
                                                       pc2=pl.Series(pcs[:, 1])))
    return pl.concat(parts), pl.DataFrame(explained)


def nearest_parts(states: pl.DataFrame, meta: RunMeta) -> pl.DataFrame:
    """Per replication, described word and step: the distance to each part's trajectory
    (``distance_1``, ``distance_2``: to its nearest state) and the nearest part (1 or 2)."""
    rows = []
    words = {w.name: w for w in meta.words}
    for (rep,), group in states.group_by("replication", maintain_order=True):
        traj = {name: _matrix(g) for (name,), g in
                group.group_by("word_name", maintain_order=True)}
        for name, h in traj.items():
            word = words.get(str(name))
            if word is None or not word.parts or any(p not in traj for p in word.parts):
                continue
            d = [np.linalg.norm(h[:, None, :] - traj[p][None, :, :], axis=-1).min(axis=1)
                 for p in word.parts]
            for t in range(len(h)):
                rows.append({"replication": rep, "word_name": word.name,
                             "sequence": word.sequence, "step": t,
                             "part_1": word.parts[0], "part_2": word.parts[1],
                             "distance_1": float(d[0][t]), "distance_2": float(d[1][t]),
                             "nearest": 1 if d[0][t] <= d[1][t] else 2})
    return pl.DataFrame(rows) if rows else pl.DataFrame()


def order_table(nearest: pl.DataFrame, meta: RunMeta) -> pl.DataFrame:
    """Per described word, mean over replications: the share of its steps nearest its first
    part, the mean distance to the nearer part, and for a sequence the share of steps in
    order (its first part's steps nearest the first part, the rest nearest the second)."""
    first = {w.name: meta.action_steps[meta.word(w.parts[0]).unit]
             for w in meta.words if w.sequence}
    ahead = pl.col("step") < pl.col("word_name").replace_strict(first, default=None,
                                                                 return_dtype=pl.Int64)
    in_order = pl.when(pl.col("sequence")).then(
        pl.when(ahead).then(pl.col("nearest") == 1).otherwise(pl.col("nearest") == 2))
    return (nearest.with_columns(in_order=in_order,
                                 distance=pl.min_horizontal("distance_1", "distance_2"))
            .group_by("replication", "word_name", "sequence", "part_1", "part_2")
            .agg(near_1=(pl.col("nearest") == 1).mean(), in_order=pl.col("in_order").mean(),
                 distance=pl.col("distance").mean())
            .group_by("word_name", "sequence", "part_1", "part_2")
            .agg(pl.col("near_1").mean(), pl.col("in_order").mean(),
                 pl.col("distance").mean(), n_replications=pl.len())
            .sort("word_name"))


def plot_trajectories(points: pl.DataFrame, nearest: pl.DataFrame, meta: RunMeta,
                      path: Path) -> Path:
    """Left: one replication's test trajectories in its PCA plane, a curve per word from a
    dot (its first step) to its name (its last).  Right: per described word, the nearest
    part at every step (the strip's colour) over its action."""
    rep = int(points["replication"][0])
    words = [w for w in meta.words if w.parts]
    fig, axes = plots.figure(2, 1, height=5.6, width_ratios=(1.1, 1),
                             margins=plots.Margins(top=0.75, bottom=0.7, wgap=2.5, left=0.7,
                                                   right=0.2))
    ax, strip = axes[0]
    cmap = plots.plt.get_cmap("tab20")
    order = {w.name: i for i, w in enumerate(meta.words)}
    mine = points.filter(pl.col("replication") == rep)
    ends = []
    for (name,), q in mine.group_by("word_name", maintain_order=True):
        colour = cmap(order[str(name)] % 20)
        ax.plot(q["pc1"], q["pc2"], color=colour, lw=1.2, alpha=0.9)
        ax.scatter(q["pc1"][:1], q["pc2"][:1], color=colour, s=14)
        ends.append((float(q["pc1"][-1]), float(q["pc2"][-1]), str(name), colour))
    if ends:
        xs, ys, names, colours = zip(*ends, strict=True)
        plots.spread_labels(ax, xs, ys, names, colours=colours)
    ax.set_xlabel("PC 1")
    ax.set_ylabel("PC 2")
    ax.set_title("each word's test action, first step (dot) to last (name)")
    ax.grid(alpha=0.3)
    if nearest.height:
        near = nearest.filter(pl.col("replication") == rep)
        names = [w.name for w in words if w.name in set(near["word_name"])]
        width = int(near["step"].max()) + 1
        grid = np.full((len(names), width), np.nan)
        for i, name in enumerate(names):
            row = near.filter(pl.col("word_name") == name)
            grid[i, row["step"].to_numpy()] = row["nearest"].to_numpy()
        colours = plots.matplotlib.colors.ListedColormap(["#4c72b0", "#dd8452"])
        strip.imshow(grid, aspect="auto", cmap=colours, vmin=1, vmax=2,
                     interpolation="nearest")
        for i, name in enumerate(names):  # where a sequence's second part's steps begin
            word = meta.word(name)
            if word.sequence:
                at = meta.action_steps[meta.word(word.parts[0]).unit] - 0.5
                strip.plot([at, at], [i - 0.5, i + 0.5], color="black", lw=2)
        strip.set_yticks(range(len(names)),
                         [f"{n}\n({meta.word(n).definition})" for n in names], fontsize=7)
        strip.set_xlabel("step of the action")
        strip.set_title("nearest part per step (black: second part begins)",
                        fontsize=9)
        strip.legend(handles=[plots.patch("#4c72b0", "first part"),
                              plots.patch("#dd8452", "second part")],
                     loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=2, frameon=False)
    else:
        strip.set_axis_off()
    plots.title(fig, f"Hidden trajectories at test (replication {rep}, recurrent network)")
    return plots.save(fig, path)
