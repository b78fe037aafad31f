"""RMS posture-error curves over training (section 3), computed from the logged joint angles.

The paper scores each action by the RMS over the 8 driven joints of demonstrator - imitator:
"final" at the action's last step, "average" over all its steps.  The runner writes its own
scores to /trial; here they are recomputed from the angles of /step, so that a curve is a
statement about what the robots did, and ``check_trials`` shows the two agree.

Which action of a trial is scored: an imitate or test trial has one action; a transfer trial
logs a recall per defining word (no movement, posture error NaN) and one (``merge``) or one per
defining word (``sequential``) transfer cycles; the last transfer cycle is scored.  Actions are
told apart by their first global step (``step - trial_step``), which is unique in a log.
"""

from __future__ import annotations

from pathlib import Path

import polars as pl

from grounding.core.names import level_name
from grounding.logging.schema import PHASE_CODE

from . import plots
from .meta import RunMeta, level_names
from .stats import spread

TRIAL_KEYS = ["replication", "stage", "epoch", "trial"]


def scored_actions(steps: pl.DataFrame, meta: RunMeta) -> pl.DataFrame:
    """One row per scored trial: ``final``, ``average`` (RMS, rad) and ``final_max_joint_error``
    from the angles.  Trials whose scored action was cut short (a killed run) are left out."""
    n = pl.col("word").replace_strict(meta.action_steps, default=meta.steps_per_action,
                                      return_dtype=pl.Int64)
    actions = (
        steps.filter(pl.col("phase") != PHASE_CODE["recall"])
        .with_columns(action=pl.col("step").cast(pl.Int64) - pl.col("trial_step"))
        .group_by("action")
        .agg(
            *[pl.col(c).first() for c in (*TRIAL_KEYS, "phase", "word", "word_name", "level",
                                          "global_epoch")],
            final=pl.col("posture_rms").sort_by("trial_step").last().cast(pl.Float64),
            average=pl.col("posture_rms").cast(pl.Float64).mean(),
            final_max_joint_error=pl.col("max_joint_error").sort_by("trial_step").last(),
            n_steps=pl.len(),
            last_step=pl.col("trial_step").max(),
        )
    )
    last = actions.filter(pl.col("action") == pl.col("action").max().over(TRIAL_KEYS))
    return (last.filter((pl.col("n_steps") == n) & (pl.col("last_step") == n - 1))
            .drop("n_steps", "last_step").sort(["replication", "action"]))


def check_trials(scored: pl.DataFrame, trials: pl.DataFrame) -> dict[str, float | int]:
    """How well the angle-based scores agree with the runner's /trial values."""
    joined = scored.join(
        trials.select(*TRIAL_KEYS, "final_posture_error", "average_posture_error"),
        on=TRIAL_KEYS, how="inner")
    diff = joined.select(
        final=(pl.col("final") - pl.col("final_posture_error")).abs().max(),
        average=(pl.col("average") - pl.col("average_posture_error")).abs().max())
    return {"matched": joined.height, "scored": scored.height, "trials": trials.height,
            "max_final_diff": float(diff["final"][0] or 0.0),
            "max_average_diff": float(diff["average"][0] or 0.0)}


def per_level(scored: pl.DataFrame) -> pl.DataFrame:
    """Per replication, epoch and level: the mean over the level's words (Fig. 4's unit), in
    that order (a group_by's rows come in any, and Fig. 4 draws its dots in row order)."""
    keys = ["replication", "stage", "global_epoch", "level"]
    return (scored.group_by(keys)
            .agg(pl.col("final").mean(), pl.col("average").mean(),
                 n_words=pl.col("word").n_unique()).sort(keys))


def level_curves(scored: pl.DataFrame) -> pl.DataFrame:
    """Mean and sd over replications of the per-level errors, per global epoch."""
    out = spread(per_level(scored), ["stage", "global_epoch", "level"], ["final", "average"])
    return out.with_columns(level_name=level_names(pl.col("level")))


def word_curves(scored: pl.DataFrame) -> pl.DataFrame:
    """Mean and sd over replications of each word's errors, per global epoch."""
    return spread(scored, ["stage", "global_epoch", "level", "word_name"], ["final", "average"])


def _test_x(meta: RunMeta) -> float:
    return meta.training_epochs + 0.5


def plot_level_curves(curves: pl.DataFrame, meta: RunMeta, path: Path) -> Path:
    """Two panels (final, average) of per-level RMS over the training epochs, log scale (band:
    range over replications), the test shown as a point with its sd at the right."""
    fig, axes = plots.figure(2, 1, height=3.9, margins=plots.Margins(top=0.75, wgap=0.75))
    test_code = 3
    for ax, key, title in zip(axes[0], ("final", "average"),
                              ("final posture error (last step)", "average posture error"),
                              strict=True):
        for level in sorted(curves["level"].unique().to_list()):
            c = curves.filter(pl.col("level") == level)
            train = c.filter(pl.col("stage") != test_code).sort("global_epoch")
            colour = plots.level_colour(level)
            plots.band(ax, train, "global_epoch", key, colour, label=level_name(level))
            test = c.filter(pl.col("stage") == test_code)
            if test.height:
                ax.errorbar([_test_x(meta)], test[f"{key}_mean"],
                            yerr=plots.nan_to_zero(test[f"{key}_sd"]), fmt="o", ms=4,
                            color=colour, capsize=2)
        plots.mark_stages(ax, meta)
        if curves.filter(pl.col("stage") == test_code).height:
            ax.text(_test_x(meta), 1.0, "test", transform=ax.get_xaxis_transform(),
                    ha="center", va="bottom", fontsize=plots.SMALL, color="#555555")
        plots.log_axis(ax)
        ax.set_xlabel("epoch (all stages)")
        ax.set_ylabel("RMS error, rad")
        ax.set_title(title, pad=14)
        ax.grid(alpha=0.3, which="both")
        ax.legend(title="words of level", loc="upper right")
    plots.title(fig, f"Posture error by level over training (mean and range over "
                     f"{plots.over(curves)})")
    return plots.save(fig, path)


def plot_word_curves(curves: pl.DataFrame, meta: RunMeta, path: Path) -> Path:
    """A grid: rows final / average, one column per level, a line per word (mean over
    replications; the band is their range), each column's words named below it."""
    levels = sorted(curves["level"].unique().to_list())
    most = max(sum(1 for w in meta.words if w.level == lv) for lv in levels)
    legend_h = 0.2 * ((most + 1) // 2) + 0.2
    fig, axes = plots.figure(len(levels), 2, height=5.6 + legend_h, sharey="row",
                             margins=plots.Margins(top=0.75, bottom=0.55 + legend_h,
                                                   wgap=0.3, hgap=0.35))
    cmap = plots.plt.get_cmap("tab10")
    for col, level in enumerate(levels):
        lc = curves.filter((pl.col("level") == level) & (pl.col("stage") != 3))
        names = [w.name for w in meta.words if w.level == level]
        for row, key in enumerate(("final", "average")):
            ax = axes[row][col]
            for i, name in enumerate(names):
                c = lc.filter(pl.col("word_name") == name).sort("global_epoch")
                if c.height:
                    plots.band(ax, c, "global_epoch", key, cmap(i % 10), label=name, lw=1.0,
                               alpha=0.1)
            plots.mark_stages(ax, meta, label=row == 0)
            plots.log_axis(ax)
            ax.grid(alpha=0.3, which="both")
            if row == 0:
                ax.set_title(f"{level_name(level)} words", pad=14)
                ax.tick_params(labelbottom=False)
            else:
                ax.set_xlabel("epoch (all stages)")
                ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2,
                          fontsize=plots.SMALL, frameon=False, handlelength=1.2,
                          columnspacing=0.8)
            if col == 0:
                ax.set_ylabel(f"{key} RMS, rad")
    plots.title(fig, "Posture error of each word over training (mean over replications)")
    return plots.save(fig, path)
