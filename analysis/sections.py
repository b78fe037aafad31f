"""The report's sections: each computes its tables, saves them (parquet) and its figure (PNG),
and says in a sentence what the numbers show.

The sentences are built from the tables they sit under, never canned: a run that does not
reproduce the paper gets a report that says so.  A section whose data is missing (a killed run
that never reached the test, a log without steps) says that instead of drawing an empty plot.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import polars as pl

from grounding.core.names import level_name
from grounding.logging.schema import STAGE_CODE

from . import categorical, curves, fig4, hidden, modules, projection, signature
from .collect import Collected
from .document import Block, Figure, Heading, Para, Table
from .meta import RunMeta
from .stats import fmt, num, plural

TEST = STAGE_CODE["TEST"]


@dataclass
class Context:
    data: Collected
    out: Path
    files: dict[str, str] = field(default_factory=dict)  # file name -> what it holds

    @property
    def meta(self) -> RunMeta:
        return self.data.run.meta

    def table(self, name: str, frame: pl.DataFrame, what: str) -> str:
        """Save ``frame`` as ``<name>.parquet``; returns the file name."""
        file = f"{name}.parquet"
        frame.write_parquet(self.out / file)
        self.files[file] = what
        return file

    def figure(self, name: str, what: str) -> Path:
        self.files[f"{name}.png"] = what
        return self.out / f"{name}.png"


def _levels(frame: pl.DataFrame) -> list[int]:
    return sorted(frame["level"].unique().to_list()) if frame.height else []


def _row(frame: pl.DataFrame, **match) -> dict | None:
    for k, v in match.items():
        frame = frame.filter(pl.col(k) == v)
    return frame.row(0, named=True) if frame.height else None


def _list(items: list[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


# ------------------------------------------------------------------------ Fig. 4 / the paper
def paper(ctx: Context) -> list[Block]:
    scored = ctx.data.cat("scored")
    blocks: list[Block] = [Heading("Against the paper: errors after training (Fig. 4)")]
    if not scored.height or not scored.filter(pl.col("stage") == TEST).height:
        return blocks + [Para("No replication reached the test stage, so there are no errors "
                              "after training to compare with the paper's.")]
    table = fig4.level_table(scored, ctx.data.run.summary)
    per_rep = fig4.test_levels(scored)
    ctx.table("fig4_levels", table, "Fig. 4 values per level (ours, the paper's, summary.json)")
    rows = []
    for r in table.iter_rows(named=True):
        rows.append([r["level_name"], fmt(r["final_mean"], r["final_sd"]),
                     "–" if r["paper_final"] is None else f"{r['paper_final']:.2f}",
                     fmt(r["average_mean"], r["average_sd"]), "not reported",
                     str(r["n_replications"])])
    blocks.append(Table(["level", "final RMS (rad), ours", "final, paper", "average RMS (rad), "
                         "ours", "average, paper", "replications"], rows,
                        "Test stage, mean ± sd over replications of the mean over the level's "
                        "words. The paper (section 3) gives the final errors in its text and the "
                        "average errors only as the bars of Fig. 4 (no numbers)."))
    blocks.append(Para(_paper_sentence(table)))
    agreement = fig4.summary_agreement(table)
    if agreement is not None:
        verdict = ("agree with" if agreement < 1e-5 else "DIFFER from")
        blocks.append(Para(f"These values, computed here from the logged joint angles, {verdict} "
                           f"the runner's `summary.json` (largest difference {agreement:.1e} "
                           "rad)."))
    path = fig4.plot_fig4(table, per_rep, ctx.figure("fig4", "Fig. 4: errors after training"))
    blocks.append(Figure(path.name, "Fig. 4 reproduced: average (left) and final (right) "
                                    "posture error at test per level; bars mean ± sd, dots one "
                                    "replication each, grey the paper's reported final values."))
    words = fig4.word_table(scored, ctx.meta)
    ctx.table("test_words", words, "per-word errors and success rate at test")
    rows = [[r["word_name"], level_name(r["level"]), fmt(r["final_mean"], r["final_sd"]),
             fmt(r["average_mean"], r["average_sd"]),
             "–" if r["success_mean"] is None else f"{100 * r['success_mean']:.0f} %"]
            for r in words.iter_rows(named=True)]
    blocks.append(Table(["word", "level", "final RMS (rad)", "average RMS (rad)", "success"],
                        rows, f"Each word at test. Success: every joint within "
                              f"{ctx.meta.success_tolerance} rad of the demonstrator's at the "
                              "last step (not a paper measure), share of replications."))
    ok = words.filter(pl.col("success_mean") >= 1.0).height
    worst = words.sort("final_mean", descending=True).row(0, named=True)
    blocks.append(Para(f"{ok} of {words.height} words were executed successfully in every "
                       f"replication; the word with the largest final error is "
                       f"{worst['word_name']} ({fmt(worst['final_mean'], worst['final_sd'])} "
                       "rad)."))
    return blocks


def _paper_sentence(table: pl.DataFrame) -> str:
    rows = list(table.iter_rows(named=True))
    parts = [f"{r['level_name']} {num(r['final_mean'])}" for r in rows]
    diffs = [f"{r['level_name']} {r['final_mean'] - r['paper_final']:+.3f}" for r in rows
             if r["paper_final"] is not None]
    text = f"Final error after training: {_list(parts)} rad"
    if diffs:
        text += f"; ours minus the paper's: {_list(diffs)}"
        paper_order = [r["level_name"] for r in sorted(
            (r for r in rows if r["paper_final"] is not None), key=lambda r: r["paper_final"])]
        our_order = [r["level_name"] for r in sorted(
            (r for r in rows if r["paper_final"] is not None), key=lambda r: r["final_mean"])]
        same = paper_order == our_order
        text += (f". The levels are ordered {' < '.join(our_order)}, "
                 f"{'as in' if same else 'unlike'} the paper ({' < '.join(paper_order)})")
    gaps = [(r["level_name"], r["average_mean"] - r["final_mean"]) for r in rows]
    above = [n for n, g in gaps if g > 0]
    text += (f". The average error is above the final at {len(above)} of {len(gaps)} levels "
             f"(average − final: {_list([f'{n} {g:+.3f}' for n, g in gaps])})")
    growing = all(b[1] > a[1] for a, b in zip(gaps, gaps[1:], strict=False))
    text += ("; the paper reports it above at every level and more so at higher levels, "
             f"and here the gap {'does' if growing and len(above) == len(gaps) else 'does not'}"
             " grow with the level.")
    return text


# ------------------------------------------------------------------------ curves
def training_curves(ctx: Context) -> list[Block]:
    scored = ctx.data.cat("scored")
    blocks: list[Block] = [Heading("Posture error over training")]
    if not scored.height:
        return blocks + [Para("The logs hold no scored trial, so there are no curves.")]
    levels = curves.level_curves(scored)
    words = curves.word_curves(scored)
    ctx.table("curves_levels", levels, "RMS per epoch and level, mean and sd over replications")
    ctx.table("curves_words", words, "RMS per epoch and word, mean and sd over replications")
    ctx.table("scored_trials", scored, "every scored trial of every replication, from angles")
    path = curves.plot_level_curves(levels, ctx.meta, ctx.figure(
        "curves_levels", "RMS curves per level over all epochs"))
    blocks.append(Figure(path.name, "Final (left) and average (right) RMS posture error per "
                                    "level at every epoch: mean over replications, the band "
                                    "their range (lowest to highest); dashed lines are the "
                                    "stage boundaries, the points at the right the test "
                                    "(mean ± sd)."))
    blocks.append(Para(_curve_sentence(levels, ctx.meta)))
    path = curves.plot_word_curves(words, ctx.meta, ctx.figure(
        "curves_words", "RMS curves per word"))
    blocks.append(Figure(path.name, "The same per word, one panel per level (mean over "
                                    "replications, band: their range)."))
    blocks.append(Para(_word_sentence(words, ctx.meta)))
    blocks.append(Para(_check_sentence(ctx.data)))
    return blocks


def _curve_sentence(levels: pl.DataFrame, meta: RunMeta) -> str:
    parts = []
    train = levels.filter(pl.col("stage") != TEST)
    for level in _levels(train):
        c = train.filter(pl.col("level") == level).sort("global_epoch")
        first, last = c.row(0, named=True), c.row(-1, named=True)
        text = (f"{level_name(level)} words go from {num(first['final_mean'])} rad final "
                f"error at their first epoch ({first['global_epoch']}) to "
                f"{num(last['final_mean'])} at epoch {last['global_epoch']}")
        test = _row(levels, stage=TEST, level=level)
        if test:
            text += f" and {num(test['final_mean'])} at test"
        parts.append(text)
    lasts = train.filter(pl.col("global_epoch") == pl.col("global_epoch").max())
    higher = lasts.filter(pl.col("average_mean") > pl.col("final_mean")).height
    return (f"{'; '.join(parts)}. At the last training epoch the average error is above the "
            f"final for {higher} of {lasts.height} levels.")


def _word_sentence(words: pl.DataFrame, meta: RunMeta) -> str:
    train = words.filter(pl.col("stage") != TEST)
    last = train.filter(pl.col("global_epoch") == pl.col("global_epoch").max()).sort(
        "final_mean")
    if not last.height:
        return ""
    best, worst = last.row(0, named=True), last.row(-1, named=True)
    return (f"At the last training epoch ({best['global_epoch']}) the best-imitated word is "
            f"{best['word_name']} ({num(best['final_mean'])} rad final) and the worst "
            f"{worst['word_name']} ({num(worst['final_mean'])}); the per-word spread at that "
            f"epoch spans a factor {worst['final_mean'] / max(best['final_mean'], 1e-12):.1f}.")


def _check_sentence(data: Collected) -> str:
    checks = [p.check for p in data.partials if p.check]
    if not checks:
        return ("These curves use the runner's /trial scores: the logs hold no steps to "
                "recompute them from.")
    matched = sum(c["matched"] for c in checks)
    scored = sum(c["scored"] for c in checks)
    trials = sum(c["trials"] for c in checks)
    worst = max(max(c["max_final_diff"], c["max_average_diff"]) for c in checks)
    text = (f"All values are computed from the logged joint angles (RMS over the 8 joints of "
            f"demonstrator − imitator at the scored action's last step, and its mean over the "
            f"action's steps). Of {scored} scored trials, {matched} have a /trial row from the "
            f"runner, and the two agree to within {worst:.1e} rad")
    if trials != matched or scored != matched:
        text += (f" ({trials - matched} /trial rows and {scored - matched} scored trials "
                 "unmatched, cut off by the end of an unfinished log)")
    return text + "."


# ------------------------------------------------------------------------ hidden studies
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
                 f"({_list(where)}), the word needs a code neither part has: similarity "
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
            Para(f"A word uses on average {_list(counts)} modules (mean ± sd over "
                 f"replications); the most driven module is {_list(tops)}.")]
