"""The report's sections: each computes its tables, saves them (parquet) and its figure (PNG),
and says in a sentence what the numbers show.

The sentences are built from the tables they sit under, never canned: a run that does not
reproduce the paper gets a report that says so.  A section whose data is missing (a killed run
that never reached the test, a log without steps) says that instead of drawing an empty plot.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import polars as pl

from grounding.core.names import level_name
from grounding.logging.schema import STAGE_CODE

from . import curves, fig4, model
from .collect import Collected
from .document import Badge, Badges, Block, Bullets, Columns, Figure, Heading, Para, Table
from .meta import RunMeta
from .output import parquet_bytes
from .stats import fmt, num

TEST = STAGE_CODE["TEST"]


@dataclass
class Context:
    data: Collected
    out: Path
    files: dict[str, str] = field(default_factory=dict)  # file name -> what it holds
    seconds: float = 0.0  # the report's time so far, for its provenance

    @property
    def meta(self) -> RunMeta:
        return self.data.run.meta

    def table(self, name: str, frame: pl.DataFrame, what: str) -> str:
        """Save ``frame`` as ``<name>.parquet``; returns the file name."""
        file = f"{name}.parquet"
        (self.out / file).write_bytes(parquet_bytes(frame))
        self.files[file] = what
        return file

    def figure(self, name: str, what: str) -> Path:
        self.files[f"{name}.png"] = what
        return self.out / f"{name}.png"


def levels_in(frame: pl.DataFrame) -> list[int]:
    return sorted(frame["level"].unique().to_list()) if frame.height else []


def row_where(frame: pl.DataFrame, **match) -> dict | None:
    for k, v in match.items():
        frame = frame.filter(pl.col(k) == v)
    return frame.row(0, named=True) if frame.height else None


def and_list(items: list[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


# ------------------------------------------------------------------------ Fig. 4 / the paper
@dataclass
class TestResults:
    """The test stage's errors, per level (with the paper's) and per word; None where no
    replication reached the test."""

    levels: pl.DataFrame  # fig4.level_table
    per_rep: pl.DataFrame  # fig4.test_levels
    words: pl.DataFrame  # fig4.word_table


PAPER_HEADING = "Against the paper: errors after training (Fig. 4)"


def test_results(ctx: Context) -> TestResults | None:
    scored = ctx.data.cat("scored")
    if not scored.height or not scored.filter(pl.col("stage") == TEST).height:
        return None
    levels = fig4.level_table(scored, ctx.data.run.summary)
    ctx.table("fig4_levels", levels, "Fig. 4 values per level (ours, the paper's, summary.json)")
    words = fig4.word_table(scored, ctx.meta)
    ctx.table("test_words", words, "per-word errors and success rate at test")
    return TestResults(levels, fig4.test_levels(scored), words)


def _learned(words: pl.DataFrame) -> pl.DataFrame:
    return words.filter(pl.col("success_mean") >= 1.0)


def verdict(ctx: Context, res: TestResults | None) -> list[Block]:
    """The first question a reader asks: did the robot learn its words?  Per level and per
    word, by the success rule (every driven joint within the tolerance at the last step)."""
    blocks: list[Block] = [Heading("Did the robot learn its words?")]
    if res is None:
        return blocks + [Para("No replication reached the test stage, so no word was tested.")]
    words = res.words
    n_reps = int(words["n_replications"].max() or 0)
    every = " in every replication" if n_reps > 1 else ""
    per_level = []
    for level in levels_in(words):
        at = words.filter(pl.col("level") == level)
        per_level.append(f"{level_name(level)} {_learned(at).height} of {at.height}")
    blocks.append(Para(
        f"**{_learned(words).height} of {words.height} words learned**{every}: "
        f"{and_list(per_level)}. A word is learned when every one of its "
        f"{len(ctx.meta.outputs.names)} driven joints ends within "
        f"{ctx.meta.success_tolerance} rad of the demonstrator's at the action's last "
        "step (the paper does not define success)."))
    badges = []
    for r in words.iter_rows(named=True):
        share = r["success_mean"]
        detail = f"{level_name(r['level'])} · {fmt(r['final_mean'], None)} rad"
        if share is not None and n_reps > 1 and 0 < share < 1:
            detail += f" · {100 * share:.0f} %"
        badges.append(Badge(r["word_name"], detail, None if share is None else share >= 1.0))
    blocks.append(Badges(badges))
    return blocks


def paper(ctx: Context, res: TestResults | None) -> list[Block]:
    """The levels' errors beside the paper's, Fig. 4 beside the table, and where the run
    departs from the paper and why (analysis/model.py)."""
    blocks: list[Block] = [Heading(PAPER_HEADING)]
    if res is None:
        return blocks + [Para("No replication reached the test stage, so there are no errors "
                              "after training to compare with the paper's.")]
    table = res.levels
    rows = []
    for r in table.iter_rows(named=True):
        rows.append([r["level_name"], fmt(r["final_mean"], r["final_sd"]),
                     "–" if r["paper_final"] is None else f"{r['paper_final']:.2f}",
                     fmt(r["average_mean"], r["average_sd"]), "not reported",
                     str(r["n_replications"])])
    level_table = Table(["level", "final RMS (rad), ours", "final, paper", "average RMS (rad), "
                         "ours", "average, paper", "replications"], rows,
                        "Test stage, mean ± sd over replications of the mean over the level's "
                        "words. The paper (section 3) gives the final errors in its text and "
                        "the average errors only as the bars of Fig. 4 (no numbers).")
    path = fig4.plot_fig4(table, res.per_rep, ctx.figure("fig4", "Fig. 4: errors after training"))
    figure = Figure(path.name, "Fig. 4 reproduced: average (left) and final (right) posture "
                               "error at test per level; bars mean ± sd, dots one replication "
                               "each, grey the paper's reported final values.")
    why = model.departures(ctx.meta.config, _outcome(table, res.words))
    left: list[Block] = [level_table]
    if why:
        left.append(Bullets(why, "**Where this run departs from the paper, and why:**"))
    blocks.append(Columns([left, [figure]], (5, 6)))
    blocks.append(Para(_paper_sentence(table)))
    return blocks


def _outcome(levels: pl.DataFrame, words: pl.DataFrame) -> model.Outcome:
    final = {r["level_name"]: r["final_mean"] for r in levels.iter_rows(named=True)
             if r["final_mean"] is not None}
    paper_final = {r["level_name"]: r["paper_final"] for r in levels.iter_rows(named=True)
                   if r["paper_final"] is not None}
    composite = words.filter(pl.col("level") > 0)
    return model.Outcome(final, paper_final, _learned(composite).height, composite.height)


def word_errors(ctx: Context, res: TestResults | None) -> list[Block]:
    """Each word at test, and the check against the runner's summary."""
    if res is None:
        return []
    blocks: list[Block] = [Heading("Each word at test")]
    words = res.words
    rows = [[r["word_name"], level_name(r["level"]), fmt(r["final_mean"], r["final_sd"]),
             fmt(r["average_mean"], r["average_sd"]),
             "–" if r["success_mean"] is None else f"{100 * r['success_mean']:.0f} %"]
            for r in words.iter_rows(named=True)]
    blocks.append(Table(["word", "level", "final RMS (rad)", "average RMS (rad)", "success"],
                        rows, f"Each word at test. Success: every joint within "
                              f"{ctx.meta.success_tolerance} rad of the demonstrator's at the "
                              "last step (not a paper measure), share of replications."))
    ok = _learned(words).height
    worst = words.sort("final_mean", descending=True).row(0, named=True)
    blocks.append(Para(f"{ok} of {words.height} words were executed successfully in every "
                       f"replication; the word with the largest final error is "
                       f"{worst['word_name']} ({fmt(worst['final_mean'], worst['final_sd'])} "
                       "rad)."))
    agreement = fig4.summary_agreement(res.levels)
    if agreement is not None:
        verdict_word = ("agree with" if agreement < 1e-5 else "DIFFER from")
        blocks.append(Para(f"The level values, computed here from the logged joint angles, "
                           f"{verdict_word} the runner's `summary.json` (largest difference "
                           f"{agreement:.1e} rad)."))
    return blocks


def _paper_sentence(table: pl.DataFrame) -> str:
    rows = list(table.iter_rows(named=True))
    parts = [f"{r['level_name']} {num(r['final_mean'])}" for r in rows]
    diffs = [f"{r['level_name']} {r['final_mean'] - r['paper_final']:+.3f}" for r in rows
             if r["paper_final"] is not None]
    text = f"Final error after training: {and_list(parts)} rad"
    if diffs:
        text += f"; ours minus the paper's: {and_list(diffs)}"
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
             f"(average − final: {and_list([f'{n} {g:+.3f}' for n, g in gaps])})")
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
    for level in levels_in(train):
        c = train.filter(pl.col("level") == level).sort("global_epoch")
        first, last = c.row(0, named=True), c.row(-1, named=True)
        text = (f"{level_name(level)} words go from {num(first['final_mean'])} rad final "
                f"error at their first epoch ({first['global_epoch']}) to "
                f"{num(last['final_mean'])} at epoch {last['global_epoch']}")
        test = row_where(levels, stage=TEST, level=level)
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
