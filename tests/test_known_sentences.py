"""The report's sentences in the cases the run of known answers does not reach: levels in
another order than the paper's, a gap that grows, a summary that differs, trials cut off,
both halves of categorical perception, a module both defining words drive, a section whose
data is missing.  Each section is handed the tables it reads (a stand-in for the collected
run) and its figures are built but not drawn."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import polars as pl
import pytest
from known_support import H, Plan, known_meta, states
from report_support import undrawn_save

from grounding.analysis import excess, plots, sections, studies
from grounding.analysis.document import Para, Table
from grounding.analysis.sections import Context


@dataclass
class Collected:
    """What a section reads of a collected run: ``cat(name)`` and the run's meta and summary."""

    meta: object
    frames: dict[str, pl.DataFrame] = field(default_factory=dict)
    summary: dict | None = None
    checks: list[dict] = field(default_factory=list)

    @property
    def run(self):
        return self

    @property
    def partials(self):
        return [type("P", (), {"check": c})() for c in self.checks]

    def cat(self, name: str) -> pl.DataFrame:
        return self.frames.get(name, pl.DataFrame())


@pytest.fixture(autouse=True)
def undrawn(monkeypatch):
    monkeypatch.setattr(plots, "save", undrawn_save)


def _paras(blocks) -> list[str]:
    return [b.text for b in blocks if isinstance(b, Para)]


def _levels(rows) -> pl.DataFrame:
    return pl.DataFrame(rows, schema=["level_name", "final_mean", "average_mean", "paper_final"],
                        orient="row")


# ------------------------------------------------------------------ against the paper
def test_levels_out_of_the_papers_order_with_a_growing_gap_say_so():
    text = sections._paper_sentence(_levels([("BG", 0.1, 0.15, 0.08), ("HG1", 0.2, 0.3, 0.05),
                                             ("HG2", 0.3, 0.5, 0.09)]))
    assert text == (
        "Final error after training: BG 0.100, HG1 0.200 and HG2 0.300 rad; ours minus the "
        "paper's: BG +0.020, HG1 +0.150 and HG2 +0.210. The levels are ordered BG < HG1 < HG2, "
        "unlike the paper (HG1 < BG < HG2). The average error is above the final at 3 of 3 "
        "levels (average − final: BG +0.050, HG1 +0.100 and HG2 +0.200); the paper reports it "
        "above at every level and more so at higher levels, and here the gap does grow with the "
        "level.")


def test_a_gap_that_grows_but_is_not_above_everywhere_does_not_count():
    text = sections._paper_sentence(_levels([("BG", 0.2, 0.1, 0.08), ("HG1", 0.2, 0.3, 0.05),
                                             ("HG2", 0.2, 0.5, 0.09)]))
    assert "above the final at 2 of 3 levels (average − final: BG -0.100" in text
    assert text.endswith("and here the gap does not grow with the level.")


def test_a_level_without_a_paper_value_is_not_compared():
    text = sections._paper_sentence(_levels([("HG3", 0.004, 0.25, None)]))
    assert text == (
        "Final error after training: HG3 0.004 rad. The average error is above the final at 1 "
        "of 1 levels (average − final: HG3 +0.246); the paper reports it above at every level "
        "and more so at higher levels, and here the gap does grow with the level.")


def _scored(finals: dict[str, float], rep: int = 0, stage: int = 3) -> pl.DataFrame:
    meta = known_meta()
    rows = [{"replication": rep, "stage": stage, "epoch": 0, "trial": i, "global_epoch": 6,
             "word": w.unit, "word_name": w.name, "level": w.level, "phase": 3,
             "final": finals[w.name], "average": 2 * finals[w.name],
             "final_max_joint_error": finals[w.name]} for i, w in enumerate(meta.words)]
    return pl.DataFrame(rows, schema_overrides={"level": pl.Int8, "stage": pl.UInt8})


FINALS = {"CLOSE_LEFT_ARM": 0.02, "CLOSE_RIGHT_ARM": 0.04, "MOVE_FORWARD": 0.06, "GRAB": 0.05,
          "CARRY": 0.2}


def test_a_summary_that_differs_is_called_different(tmp_path):
    summary = {"levels": {lv: {"final_rms": {"mean": m, "sd": 0.0},
                               "average_rms": {"mean": 2 * m, "sd": 0.0}}
                          for lv, m in (("BG", 0.04), ("HG1", 0.05), ("HG2", 0.25))}}
    ctx = Context(Collected(known_meta(), {"scored": _scored(FINALS)}, summary), tmp_path)
    res = sections.test_results(ctx)
    paras = _paras(sections.word_errors(ctx, res))
    assert paras == [
        "4 of 5 words were executed successfully in every replication; the word with the "
        "largest final error is CARRY (0.200 rad).",
        "The level values, computed here from the logged joint angles, DIFFER from the runner's "
        "`summary.json` (largest difference 1.0e-01 rad)."]
    assert set(ctx.files) == {"fig4_levels.parquet", "test_words.parquet"}
    sections.paper(ctx, res)
    assert "fig4.png" in ctx.files


def test_without_a_summary_nothing_is_said_of_agreement(tmp_path):
    ctx = Context(Collected(known_meta(), {"scored": _scored(FINALS)}), tmp_path)
    paras = _paras(sections.word_errors(ctx, sections.test_results(ctx)))
    assert len(paras) == 1 and "summary.json" not in paras[0]


def test_without_the_test_the_sections_say_why(tmp_path):
    ctx = Context(Collected(known_meta(), {"scored": _scored(FINALS, stage=2)}), tmp_path)
    assert sections.test_results(ctx) is None and ctx.files == {}
    assert _paras(sections.paper(ctx, None)) == ["No replication reached the test stage, so "
                                                 "there are no errors after training to compare "
                                                 "with the paper's."]
    assert _paras(sections.verdict(ctx, None)) == ["No replication reached the test stage, so "
                                                   "no word was tested."]
    assert sections.word_errors(ctx, None) == []
    empty = Context(Collected(known_meta()), tmp_path)
    assert sections.test_results(empty) is None
    assert _paras(sections.training_curves(empty)) == [
        "The logs hold no scored trial, so there are no curves."]


# ------------------------------------------------------------------ the curves
def test_trials_cut_off_by_an_unfinished_log_are_counted():
    data = Collected(known_meta(), checks=[
        {"matched": 10, "scored": 11, "trials": 12, "max_final_diff": 1e-8,
         "max_average_diff": 2e-8},
        {"matched": 5, "scored": 5, "trials": 5, "max_final_diff": 3e-9,
         "max_average_diff": 0.0}])
    assert sections._check_sentence(data) == (
        "All values are computed from the logged joint angles (RMS over the 8 joints of "
        "demonstrator − imitator at the scored action's last step, and its mean over the "
        "action's steps). Of 16 scored trials, 15 have a /trial row from the runner, and the two "
        "agree to within 2.0e-08 rad (2 /trial rows and 1 scored trials unmatched, cut off by "
        "the end of an unfinished log).")
    assert sections._check_sentence(Collected(known_meta())) == (
        "These curves use the runner's /trial scores: the logs hold no steps to recompute "
        "them from.")


def test_a_curve_without_training_epochs_names_no_word():
    assert sections._word_sentence(pl.DataFrame({"stage": [3], "global_epoch": [6],
                                                 "final_mean": [0.1]}), known_meta()) == ""


def test_the_curve_sentence_of_a_level_never_tested_stops_at_training():
    levels = pl.DataFrame({"stage": [0, 0, 3], "level": [0, 0, 0], "global_epoch": [0, 1, 2],
                           "final_mean": [0.5, 0.25, 0.125], "average_mean": [0.6, 0.2, 0.1]})
    assert sections._curve_sentence(levels, known_meta()) == (
        "BG words go from 0.500 rad final error at their first epoch (0) to 0.250 at epoch 1 "
        "and 0.125 at test. At the last training epoch the average error is above the final "
        "for 0 of 1 levels.")
    train = levels.filter(pl.col("stage") == 0)
    assert sections._curve_sentence(train, known_meta()).startswith(
        "BG words go from 0.500 rad final error at their first epoch (0) to 0.250 at epoch 1. ")


def test_and_list_joins_with_commas_and_a_last_and():
    assert sections.and_list(["a"]) == "a"
    assert sections.and_list(["a", "b"]) == "a and b"
    assert sections.and_list(["a", "b", "c"]) == "a, b and c"


def test_row_where_is_the_first_matching_row_or_none():
    frame = pl.DataFrame({"a": [1, 1, 2], "b": [1, 2, 1], "c": ["x", "y", "z"]})
    assert sections.row_where(frame, a=1, b=2) == {"a": 1, "b": 2, "c": "y"}
    assert sections.row_where(frame, a=1)["c"] == "x"
    assert sections.row_where(frame, a=3) is None
    assert sections.levels_in(frame.rename({"a": "level"})) == [1, 2]
    assert sections.levels_in(pl.DataFrame()) == []


# ------------------------------------------------------------------ the hidden-unit studies
def _word_epochs(within: dict[int, float], between: dict[int, float]) -> pl.DataFrame:
    """Two words per BG epoch: their centroids ``between`` apart on unit 0, each spread
    ``within``."""
    rows = []
    for ge in within:
        for w, x in ((0, 0.0), (1, between[ge])):
            rows.append({"replication": 0, "stage": 0, "global_epoch": ge, "word": w,
                         "level": 0, **dict.fromkeys(H, 0.0), "h0": x, "within": within[ge],
                         "n": 4})
    return pl.DataFrame(rows, schema_overrides={"replication": pl.Int16, "stage": pl.UInt8,
                                                "global_epoch": pl.Int32, "word": pl.UInt8})


def test_compression_and_separation_together_are_both_halves_of_the_effect(tmp_path):
    ctx = Context(Collected(known_meta(), {"word_epochs": _word_epochs({0: 0.4, 1: 0.1},
                                                                       {0: 1.0, 1: 1.5})}),
                  tmp_path)
    blocks = studies.categorical_perception(ctx)
    assert _paras(blocks)[-1] == (
        "From the first to the last epoch of each stage, in BG the within-word dispersion "
        "changes ×0.25 and the between-word separation ×1.50. Basic grounding thus shows both "
        "halves of the categorical-perception effect (compression within, separation "
        "between).")
    (stage,) = [b for b in blocks if isinstance(b, Table)]
    assert stage.rows == [["BG", "0.400", "0.100", "1.000", "1.500", "0.250", "1.50"]]


def test_separation_without_compression_is_not_the_full_effect(tmp_path):
    ctx = Context(Collected(known_meta(), {"word_epochs": _word_epochs({0: 0.1, 1: 0.2},
                                                                       {0: 1.0, 1: 3.0})}),
                  tmp_path)
    assert _paras(studies.categorical_perception(ctx))[-1].endswith(
        "Basic grounding thus shows not the full categorical-perception effect (compression "
        "within and separation between).")


MIXED = Plan(words={"LIFT_LEFT_ARM": (), "LIFT_RIGHT_ARM": (), "MOVE_FORWARD": (),
                    "ARMS_UP": ("LIFT_LEFT_ARM", "LIFT_RIGHT_ARM"),
                    "PUSH": ("ARMS_UP", "MOVE_FORWARD")})
MIXED_HIDDEN = {"LIFT_LEFT_ARM": [0, 0, 0, 0, .5, 0, 0, 0],
                "LIFT_RIGHT_ARM": [0, 0, 0, 0, 0, .5, 0, 0],
                "MOVE_FORWARD": [0, 0, 0, 0, 0, 0, .5, .5],
                "ARMS_UP": [0, 0, 0, 0, .5, .5, 0, 0],
                "PUSH": [0, 0, 0, 0, .5, .5, .5, .5]}
MIXED_OUTPUT = {"LIFT_LEFT_ARM": [0, 0, 0, 0, .9, 0, 0, 0],
                "LIFT_RIGHT_ARM": [0, 0, 0, 0, 0, .7, 0, 0],
                "MOVE_FORWARD": [0, 0, 0, 0, 0, 0, .6, .6],
                "ARMS_UP": [0, 0, 0, 0, .9, .7, 0, 0],
                "PUSH": [0, 0, 0, 0, .9, .7, .6, .6]}


def test_a_module_both_defining_words_drive_is_named_with_its_similarity(tmp_path):
    """ARMS_UP's lifts: each lift word drives one of its outputs, and ARMS_UP's code (.5, .5)
    is 0.5 from each part's: similarity 1 - 0.5 / (2 sqrt 2).  PUSH's two modules have one
    driver each and PUSH has its drivers' codes: similarity 1."""
    frame = states({(0, w): (MIXED_HIDDEN[w], MIXED_OUTPUT[w]) for w in MIXED.words}, MIXED)
    ctx = Context(Collected(known_meta(MIXED), {"test_states": frame}), tmp_path)
    text = _paras(studies.transfer_signature(ctx))[-1]
    assert text.endswith(
        " Where both defining words drive the same module, each on its own output (ARMS_UP's "
        f"lifts), the word needs a code neither part has: similarity {1 - 0.5 / 8 ** 0.5:.2f} "
        "there, against 1.00 on modules with one driver.")
    assert "Strongest signature: PUSH (1.00); weakest: ARMS_UP (0.82)." in text


def test_the_studies_say_when_their_data_is_missing(tmp_path):
    ctx = Context(Collected(known_meta()), tmp_path)
    for study, title in ((studies.hidden_at_test, "Hidden activation of each word at test"),
                         (studies.transfer_signature, "Grounding-transfer signature"),
                         (studies.module_activity,
                          "Module activity by level (synthetic brain imaging)")):
        blocks = study(ctx)
        assert blocks[0].text == title and blocks[0].level == 3
        assert _paras(blocks) == ["Not available: no replication with logged steps reached "
                                  "the test stage."]
    for study in (studies.categorical_perception, studies.pca):
        assert _paras(study(ctx)) == ["Not available: the logs hold no training steps."]
    basic = states({(0, w): (np.zeros(8), np.zeros(8)) for w in list(Plan().words)[:3]})
    ctx = Context(Collected(known_meta(), {"test_states": basic}), tmp_path)
    assert _paras(studies.transfer_signature(ctx)) == ["No composite word reached the test."]
    assert excess.section(ctx)[-1].text == (
        "No composite word and its defining words were all tested in one replication, so "
        "there is no excess to compute.")


def test_the_pca_of_one_replication_says_so(tmp_path):
    rng = np.random.default_rng(2)
    names = list(Plan().words)
    rows = [{"replication": 3, "global_epoch": ge, "word": w, "word_name": names[w], "level": 0,
             "when": when, **dict(zip(H, rng.normal(size=8), strict=True))}
            for when, ge in (("early", 0), ("late", 5)) for w in range(3) for _ in range(4)]
    ctx = Context(Collected(known_meta(), {"early_late": pl.DataFrame(rows)}), tmp_path)
    (text,) = _paras(studies.pca(ctx))
    assert " of the variance (one replication); the separation ratio" in text
    assert text.endswith(" late.")
    assert studies._range([0.5, 0.75], 2) == " (range 50–75 % over 2 replications)"
    assert studies._range([0.5], 1) == " (one replication)"
