"""The report's hidden-unit studies: what the hidden layer does with each word at test, the
signature of grounding transfer, categorical perception, the projection and the modules.

Like every section (sections.py), each saves its tables and figure and says in a sentence what
the numbers show, or that its data is missing.
"""

from __future__ import annotations

import numpy as np
import polars as pl

from grounding.core.names import level_name

from . import categorical, hidden, modules, projection, signature, trajectories
from .document import Block, Figure, Heading, Para, Table
from .sections import Context, and_list
from .stats import fmt, plural


def _test_states(ctx: Context) -> pl.DataFrame:
    return ctx.data.cat("test_states")


def _no_test(title: str) -> list[Block]:
    return [Heading(title, 3), Para("Not available: no replication with logged steps reached "
                                    "the test stage.")]


def hidden_at_test(ctx: Context) -> list[Block]:
    title = "Hidden activation of each word at test"
    states = _test_states(ctx)
    if not states.height:
        return _no_test(title)
    table = hidden.hidden_at_test(states, ctx.meta)
    ctx.table("hidden_at_test", table, "mean hidden activation per word and unit at test")
    path = hidden.plot_hidden_at_test(table, ctx.meta, ctx.figure(
        "hidden_at_test", "heatmap of hidden activations at test"))
    ctx.table("hidden_states_test", states, "per replication and word at test: raw hidden "
              "h0..h7 and output o0..o7 (units not aligned)")
    mean_abs = float(table["activation_mean"].abs().mean())
    sd = table["activation_sd"].mean()
    text = f"The mean |activation| over words and units is {mean_abs:.2f}"
    if sd is not None:
        raw = hidden.hidden_at_test_raw_sd(states)
        text += (f"; aligning the units brings a unit's sd across replications from "
                 f"{raw:.2f} to {sd:.2f} on average: what remains is how much the networks' "
                 "codes for the same word really differ")
    return [Heading(title, 3),
            Para("Which unit of a module carries a code, and with which sign, is arbitrary: "
                 "swapping the two units of a module or flipping a unit's sign (with its "
                 "weights) gives the same network. Each replication's units are relabelled in "
                 "that way to match the first replication's as closely as possible before "
                 "averaging."),
            Figure(path.name, "Mean hidden activation of every word at test; columns are the "
                              "8 hidden units grouped by module, cells give mean ± sd over "
                              "replications of the aligned units."),
            Para(text + ".")]


def transfer_signature(ctx: Context) -> list[Block]:
    title = "Grounding-transfer signature"
    states = _test_states(ctx)
    if not states.height:
        return _no_test(title)
    per_rep = signature.per_replication(states, ctx.meta)
    if not per_rep.height:
        return [Heading(title, 3), Para("No composite word reached the test.")]
    mods = signature.module_table(per_rep)
    scores = signature.score_table(per_rep)
    ctx.table("signature_modules", mods, "per composite word and module: driver, similarities")
    ctx.table("signature_words", scores, "per composite word: overall signature score")
    path = signature.plot_signature(mods, scores, ctx.meta, ctx.figure(
        "signature", "grounding-transfer signature"))
    rows = [[r["word_name"], level_name(r["level"]), fmt(r["score_mean"], r["score_sd"], 2),
             fmt(r["margin_mean"], r["margin_sd"], 2), f"{100 * r['nearest_mean']:.0f} %"]
            for r in scores.iter_rows(named=True)]
    driven = per_rep.filter(pl.col("driven"))
    base = driven if driven.height else per_rep
    words = signature.word_scores(per_rep)
    best = scores.sort("score_mean").row(-1, named=True)
    worst = scores.sort("score_mean").row(0, named=True)
    text = (f"On the modules a definition drives, a composite word's hidden pattern has "
            f"similarity {base['sim_driver'].mean():.2f} to its driver's, against "
            f"{base['sim_other'].mean():.2f} to the other defining word's and "
            f"{base['sim_baseline'].mean():.2f} to unrelated words' (margin "
            f"{words['margin'].mean():+.2f}); the driver is the nearest lower-level word on "
            f"{100 * float((base['driver_rank'] == 1).mean()):.0f} % of them. Strongest "
            f"signature: {best['word_name']} ({best['score_mean']:.2f}); weakest: "
            f"{worst['word_name']} ({worst['score_mean']:.2f}).")
    mixed = base.filter(pl.col("mixed"))
    if mixed.height:
        single = base.filter(~pl.col("mixed"))
        where = sorted({f"{r['word_name']}'s {r['module']}" for r in mixed.iter_rows(named=True)})
        text += (f" Where both defining words drive the same module, each on its own output "
                 f"({and_list(where)}), the word needs a code neither part has: similarity "
                 f"{mixed['sim_driver'].mean():.2f} there, against "
                 f"{single['sim_driver'].mean():.2f} on modules with one driver.")
    drivers = (mods.filter(pl.col("driven_share") >= 0.5)
               .group_by("word_name", maintain_order=True)
               .agg(pl.format("{} ← {}", "module", "driver").alias("d")))
    driver_text = "; ".join(f"{r['word_name']}: {', '.join(r['d'])}"
                            for r in drivers.iter_rows(named=True))
    return [Heading(title, 3),
            Para("For each composite word and module, the similarity (1 − distance / largest "
                 "possible distance) between the word's hidden pattern on the module and that "
                 "of the defining word that drives the module (judged from the agent's own "
                 "outputs at test, as the `merge` transfer judges it)."),
            Figure(path.name, "Left: similarity to the driver per module (mean ± sd over "
                              "replications; black tick: mean similarity to unrelated words; "
                              "pale: a module the definition leaves at rest; hatched: a module "
                              "both defining words drive). Right: the overall score over "
                              "driven modules and its margin over the baseline."),
            Table(["word", "level", "score", "margin over baseline", "driver nearest"], rows,
                  f"Drivers (module ← defining word, most replications): {driver_text}."),
            Para(text)]


def categorical_perception(ctx: Context) -> list[Block]:
    title = "Categorical perception over training"
    words = ctx.data.cat("word_epochs")
    if not words.height:
        return [Heading(title, 3), Para("Not available: the logs hold no training steps.")]
    epochs = categorical.per_epoch(words)
    table = categorical.epoch_table(epochs)
    stages = categorical.stage_table(epochs)
    ctx.table("categorical_epochs", table, "within/between distances per epoch")
    ctx.table("categorical_stages", stages, "within/between distances per stage, start vs end")
    path = categorical.plot_categorical(table, ctx.meta, ctx.figure(
        "categorical", "categorical-perception measures over training"))
    rows, phrases = [], []
    for r in stages.iter_rows(named=True):
        rows.append([r["stage_name"], fmt(r["within_mean"], r["within_sd"]),
                     fmt(r["within_end_mean"], r["within_end_sd"]),
                     fmt(r["between_mean"], r["between_sd"]),
                     fmt(r["between_end_mean"], r["between_end_sd"]),
                     fmt(r["compression_mean"], r["compression_sd"]),
                     fmt(r["separation_mean"], r["separation_sd"], 2)])
        if r["compression_mean"] is not None and r["separation_mean"] is not None:
            phrases.append(f"in {r['stage_name']} the within-word dispersion changes "
                           f"×{r['compression_mean']:.2g} and the between-word separation "
                           f"×{r['separation_mean']:.2f}")
    first = stages.row(0, named=True)
    cp = (first["compression_mean"] or np.inf) < 1 and (first["separation_mean"] or 0) > 1
    verdict = ("both halves of the categorical-perception effect (compression within, "
               "separation between)" if cp else "not the full categorical-perception effect "
               "(compression within and separation between)")
    text = (f"From the first to the last epoch of each stage, {'; '.join(phrases)}. Basic "
            f"grounding thus shows {verdict}.") if phrases else ""
    return [Heading(title, 3),
            Para("After Cangelosi, Greco & Harnad (2000). The network hears only the word, so "
                 "a word's exemplars in an epoch are the hidden states it evokes at every step "
                 "it is the input (they differ because the weights keep learning). Within: mean "
                 "distance of those states to the word's centroid; between: mean distance "
                 "between word centroids."),
            Figure(path.name, "Within-word dispersion, between-word separation and their "
                              "ratio per epoch (mean over replications, band: their "
                              "range)."),
            Table(["stage", "within, start", "within, end", "between, start", "between, end",
                   "compression (end/start)", "separation (end/start)"], rows,
                  "Start and end = the stage's first and last epoch; mean ± sd over "
                  "replications."),
            Para(text)]


def pca(ctx: Context) -> list[Block]:
    title = "Hidden space early vs late (PCA)"
    states = ctx.data.cat("early_late")
    if not states.height:
        return [Heading(title, 3), Para("Not available: the logs hold no training steps.")]
    numbers, shown = [], None
    for _, group in states.group_by("replication", maintain_order=True):
        points, n = projection.fit(group)
        numbers.append(n)
        shown = points if shown is None else shown
    table = projection.table(numbers)
    ctx.table("pca", table, "PCA explained variance and separation, early vs late")
    ctx.table("pca_points", shown, "PCA coordinates of the plotted replication's states")
    path = projection.plot_projection(shown, ctx.meta, ctx.figure("pca", "PCA early vs late"))
    r = table.row(0, named=True)
    explained = [n["explained_pc1"] + n["explained_pc2"] for n in numbers]
    ratio = (f"the separation ratio (between-centroid / within-word distance) in the plane "
             f"goes from {fmt(r['ratio_early_mean'], r['ratio_early_sd'], 2, 'g')} early to "
             f"{fmt(r['ratio_late_mean'], r['ratio_late_sd'], 2, 'g')} late")
    return [Heading(title, 3),
            Figure(path.name, f"Replication {int(shown['replication'][0])}: hidden states of "
                              "each word's first (left) and last (right) training epoch in the "
                              "plane of the first two principal components (one fit for both)."),
            Para(f"The first two components explain {100 * np.mean(explained):.0f} % of the "
                 f"variance{_range(explained, len(numbers))}; {ratio}"
                 f"{', mean ± sd over replications' if len(numbers) > 1 else ''}.")]


def _range(values: list[float], n: int) -> str:
    if n < 2:
        return " (one replication)"
    return (f" (range {100 * min(values):.0f}–{100 * max(values):.0f} % over "
            f"{plural(n, 'replication')})")


def module_activity(ctx: Context) -> list[Block]:
    title = "Module activity by level (synthetic brain imaging)"
    states = _test_states(ctx)
    if not states.height:
        return _no_test(title)
    words = modules.per_word(states, ctx.meta)
    table = modules.level_table(words)
    used = modules.modules_used(words)
    ctx.table("modules_words", words, "per replication, word and module: activity and drive")
    ctx.table("modules_levels", table, "per level and module: activity, drive, share used")
    ctx.table("modules_used", used, "per level: modules a word uses")
    path = modules.plot_modules(words, table, ctx.meta, ctx.figure(
        "modules", "module activity by level"))
    counts = [f"{r['level_name']} {fmt(r['n_used_mean'], r['n_used_sd'], 1)}"
              for r in used.iter_rows(named=True)]
    top = (table.sort("drive_mean", descending=True).group_by("level", maintain_order=True)
           .first().sort("level"))
    tops = [f"{r['level_name']}: {r['module']}" for r in top.iter_rows(named=True)]
    return [Heading(title, 3),
            Para("After Cangelosi & Parisi (2004): the activity of each module (hidden: mean "
                 "|h| of its units; motor: mean |output| of its outputs) while the network "
                 f"performs each word at test; a module is used when its drive is at least "
                 f"{signature.DRIVEN}."),
            Figure(path.name, "Left: motor drive of each module per word (mean over "
                              "replications). Middle and right: hidden activity and motor drive "
                              "per level (mean ± sd over replications)."),
            Para(f"A word uses on average {and_list(counts)} modules (mean ± sd over "
                 f"replications); the most driven module is {and_list(tops)}.")]


def hidden_trajectories(ctx: Context) -> list[Block]:
    """The recurrent network's studies (analysis/trajectories.py); none for a network whose
    test actions carry one hidden pattern each."""
    if ctx.meta.architecture != "recurrent":
        return []
    title = "Hidden trajectories at test (recurrent network)"
    states = trajectories.test_states(ctx.data.run)
    if not states.height:
        return _no_test(title)
    points, explained = trajectories.projected(states)
    nearest = trajectories.nearest_parts(states, ctx.meta)
    ctx.table("trajectory_points", points, "per replication, word and test step: the hidden "
              "state on the replication's first two principal components")
    blocks: list[Block] = [Heading(title, 3)]
    path = trajectories.plot_trajectories(points, nearest, ctx.meta, ctx.figure(
        "trajectories", "hidden trajectories at test, and each described word's nearest part"))
    share = explained["explained"].to_list()
    blocks += [Para("The recurrent network's output can change within an action, so each "
                    "word's test action is a trajectory of hidden states. Each replication's "
                    "states (every word, every step) are projected on their own first two "
                    "principal components; for a described word, every step's state is "
                    "compared with the nearest state of each defining word's test "
                    "trajectory."),
               Figure(path.name, "Left: test trajectories in the PCA plane. Right: for each "
                                 "described word, which defining word's trajectory passes "
                                 "nearest at every step."),
               Para(f"The two components explain {100 * np.mean(share):.0f} % of the test "
                    f"states' variance{_range(share, len(share))}.")]
    if nearest.height:
        table = trajectories.order_table(nearest, ctx.meta)
        ctx.table("trajectory_parts", nearest, "per replication, described word and step: "
                  "the distance to each part's nearest state, and the nearest part")
        ctx.table("trajectory_order", table, "per described word: the share of steps "
                  "nearest its first part, in order (sequences) and the mean distance")
        rows = [[r["word_name"], f"{r['part_1']} {'then' if r['sequence'] else 'and'} "
                 f"{r['part_2']}", f"{100 * r['near_1']:.0f} %",
                 "–" if r["in_order"] is None else f"{100 * r['in_order']:.0f} %",
                 f"{r['distance']:.3f}"] for r in table.iter_rows(named=True)]
        over = plural(int(table["n_replications"].max()), "replication")
        blocks.append(Table(["word", "definition", "steps nearest the first part",
                             "steps in order (sequences)", "mean distance to the nearer part"],
                            rows, f"Mean over {over}; a sequence is in order at a step of its "
                            "first part's action when that step lies nearest the first part, "
                            "and after it when nearest the second."))
    return blocks
