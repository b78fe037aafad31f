"""The posture errors the report is built on (analysis/frames.py, curves.py, fig4.py, stats.py)
on a run whose every error is set by hand (tests/known_support.py ``known_act``).

Each action moves the imitator away from a still demonstrator along a fixed vector e, so its
final error is RMS(e), its largest joint error max |e| and its average RMS(e) (n + 1) / (2 n).
At test CLOSE_LEFT_ARM is off by 0.15 on one joint (RMS 0.053, within the tolerance: only the
joint rule fails it), MOVE_FORWARD by -0.2 on one (a signed maximum would call it 0).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import polars as pl
import pytest
from known_support import (
    REPLICATION_SCALE,
    TEST_ERRORS,
    Plan,
    known_act,
    known_meta,
    rms,
    write_known_run,
)
from polars.testing import assert_frame_equal

from grounding.analysis import curves, fig4, frames, stats
from grounding.analysis.collect import STEP_COLUMNS
from grounding.analysis.source import open_run
from grounding.logging import schema

PLAN = Plan(replications=2)
N = PLAN.steps
AVERAGE = (N + 1) / (2 * N)  # average RMS / final RMS of an action that grows linearly
LEVEL = {"CLOSE_LEFT_ARM": 0, "CLOSE_RIGHT_ARM": 0, "MOVE_FORWARD": 0, "GRAB": 1, "CARRY": 2}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return write_known_run(tmp_path_factory.mktemp("known") / "run", PLAN, known_act)


@pytest.fixture(scope="module")
def scored(run):
    opened = open_run(run)
    return pl.concat([curves.scored_actions(f.steps, opened.meta)
                      for f in frames.replication_frames(opened, STEP_COLUMNS)])


def _test_error(word: str, rep: int) -> np.ndarray:
    return TEST_ERRORS[word] * REPLICATION_SCALE[rep]


# ------------------------------------------------------------------ one step's errors
def test_a_steps_posture_rms_and_largest_joint_error_are_over_its_8_joints():
    """demonstrator - imitator = (3, -4, 0, ..., 0): RMS 5 / sqrt(8), largest |error| 4; and
    (-5, 1, 0, ...): largest 5, whatever its sign."""
    steps = schema.empty_steps(2)
    steps["demonstrator_angles"][0, :2] = (3.0, 0.0)
    steps["imitator_angles"][0, :2] = (0.0, 4.0)
    steps["demonstrator_angles"][1, :2] = (-5.0, 1.0)
    frame = frames.step_frame(SimpleNamespace(steps=steps), known_meta(), 0,
                              ["posture_rms", "max_joint_error"])
    assert frame["posture_rms"].to_list() == pytest.approx([5 / math.sqrt(8),
                                                            math.sqrt(26 / 8)])
    assert frame["max_joint_error"].to_list() == [4.0, 5.0]


def test_a_steps_context_is_its_replication_global_epoch_word_and_level():
    steps = schema.empty_steps(4)
    steps["stage"] = [0, 1, 2, 3]
    steps["epoch"] = [1, 0, 1, 0]
    steps["word"] = [0, 3, 4, 2]
    frame = frames.step_frame(SimpleNamespace(steps=steps), known_meta(), 7, ["hidden"])
    assert frame["global_epoch"].to_list() == [1, 2, 5, 6]  # BG 0-1, HG1 2-3, HG2 4-5
    assert frame["word_name"].cast(pl.String).to_list() == ["CLOSE_LEFT_ARM", "GRAB", "CARRY",
                                                            "MOVE_FORWARD"]
    assert frame["level"].to_list() == [0, 1, 2, 0]
    assert frame["replication"].to_list() == [7] * 4
    assert frame.schema["hidden"] == pl.Array(pl.Float32, 8)
    with pytest.raises(ValueError, match="unknown step columns"):
        frames.step_frame(SimpleNamespace(steps=steps), known_meta(), 0, ["nonsense"])


# ------------------------------------------------------------------ one action's scores
def test_each_test_word_scores_its_final_average_and_largest_joint_error(scored):
    test = scored.filter(pl.col("stage") == 3)
    assert test.height == 2 * 5
    for r in test.iter_rows(named=True):
        e = _test_error(r["word_name"], r["replication"])
        assert r["final"] == pytest.approx(rms(e), abs=1e-7), r["word_name"]
        assert r["average"] == pytest.approx(rms(e) * AVERAGE, abs=1e-7)
        assert r["final_max_joint_error"] == pytest.approx(np.abs(e).max(), abs=1e-7)
        assert r["level"] == LEVEL[r["word_name"]]


def test_a_transfer_trial_is_scored_on_its_transfer_never_its_recalls(scored):
    """The recalls stand at rest (error 0, NaN in the log): a composite word's training
    error is its transfer's, RMS(e) x (7 - epoch)."""
    grab = scored.filter(pl.col("word_name") == "GRAB", pl.col("replication") == 0,
                         pl.col("stage") < 3).sort("global_epoch")
    assert grab["global_epoch"].to_list() == [2, 3, 4, 5]
    assert grab["phase"].to_list() == [2] * 4
    assert grab["final"].to_list() == pytest.approx([rms(TEST_ERRORS["GRAB"]) * (7 - ge)
                                                     for ge in (2, 3, 4, 5)], abs=1e-6)


def test_a_sequential_transfer_is_scored_on_its_last_cycle(tmp_path):
    """Two transfer cycles, the first 10x off: the trial's score is the second's (HG1 epoch 0:
    e x 5)."""
    plan = Plan(transfer="sequential", epochs=(1, 1, 1))

    def act(a):
        demo, imit, h, o = known_act(a)
        return demo, imit * (10 if a.phase == "transfer" and a.cycle == 0 else 1), h, o

    opened = open_run(write_known_run(tmp_path / "run", plan, act))
    (rep,) = frames.replication_frames(opened, STEP_COLUMNS)
    got = curves.scored_actions(rep.steps, opened.meta)
    grab = got.filter(pl.col("word_name") == "GRAB", pl.col("stage") == 1).row(0, named=True)
    assert grab["final"] == pytest.approx(rms(TEST_ERRORS["GRAB"]) * 5, abs=1e-6)
    check = curves.check_trials(got, rep.trials)
    assert check["matched"] == check["scored"] == check["trials"] == rep.trials.height
    assert check["max_final_diff"] < 1e-6 and check["max_average_diff"] < 1e-6


def test_the_scores_from_the_angles_are_the_runners_trial_rows(run):
    opened = open_run(run)
    for f in frames.replication_frames(opened, STEP_COLUMNS):
        s = curves.scored_actions(f.steps, opened.meta)
        check = curves.check_trials(s, f.trials)
        # BG 2 epochs x 3 words, HG1 2 x 4, HG2 2 x 5, the test 5
        assert check == {"matched": 29, "scored": 29, "trials": 29,
                         "max_final_diff": pytest.approx(0, abs=1e-7),
                         "max_average_diff": pytest.approx(0, abs=1e-7)}


def test_a_disagreeing_trial_row_is_measured_not_hidden(run):
    opened = open_run(run)
    (f, _) = frames.replication_frames(opened, STEP_COLUMNS)
    s = curves.scored_actions(f.steps, opened.meta)
    trials = f.trials.with_columns(
        final_posture_error=pl.col("final_posture_error") + pl.when(
            pl.col("trial") == 1).then(0.25).otherwise(0.0),
        average_posture_error=pl.col("average_posture_error") - pl.when(
            pl.col("trial") == 2).then(0.125).otherwise(0.0))
    check = curves.check_trials(s, trials)
    assert check["max_final_diff"] == pytest.approx(0.25, abs=1e-6)
    assert check["max_average_diff"] == pytest.approx(0.125, abs=1e-6)


def test_an_action_cut_short_by_a_killed_run_is_not_scored(run):
    opened = open_run(run)
    (f, _) = frames.replication_frames(opened, STEP_COLUMNS)
    whole = curves.scored_actions(f.steps, opened.meta)
    cut = curves.scored_actions(f.steps.head(f.steps.height - 2), opened.meta)
    assert cut.height == whole.height - 1
    assert cut.equals(whole.head(whole.height - 1))


# ------------------------------------------------------------------ per level, per word
def test_the_per_level_error_is_the_mean_over_the_levels_words(scored):
    per = curves.per_level(scored.filter(pl.col("stage") == 3)).sort("replication", "level")
    bg = per.filter(pl.col("replication") == 1, pl.col("level") == 0).row(0, named=True)
    want = np.mean([rms(_test_error(w, 1)) for w in ("CLOSE_LEFT_ARM", "CLOSE_RIGHT_ARM",
                                                     "MOVE_FORWARD")])
    assert bg["final"] == pytest.approx(want, abs=1e-7)
    assert bg["average"] == pytest.approx(want * AVERAGE, abs=1e-7)
    assert bg["n_words"] == 3


def test_the_level_curves_follow_each_epoch_from_the_levels_first(scored):
    levels = curves.level_curves(scored)
    first = dict(levels.group_by("level").agg(pl.col("global_epoch").min()).iter_rows())
    assert first == {0: 0, 1: 2, 2: 4}
    hg2 = levels.filter(pl.col("level") == 2).sort("global_epoch")
    carry = [rms(TEST_ERRORS["CARRY"] * s) for s in REPLICATION_SCALE[:2]]
    assert hg2["final_mean"].to_list() == pytest.approx(
        [np.mean(carry) * (7 - ge) for ge in (4, 5)] + [np.mean(carry)], abs=1e-6)
    assert hg2["final_sd"][-1] == pytest.approx(np.std(carry, ddof=1), abs=1e-6)
    assert hg2["final_min"][-1] == pytest.approx(min(carry), abs=1e-6)
    assert hg2["final_max"][-1] == pytest.approx(max(carry), abs=1e-6)
    assert hg2["level_name"].to_list() == ["HG2"] * 3
    assert (levels["n_replications"] == 2).all()


def test_the_word_curves_spread_each_word_over_replications(scored):
    words = curves.word_curves(scored).filter(pl.col("stage") == 3)
    assert words.height == 5
    mf = words.filter(pl.col("word_name") == "MOVE_FORWARD").row(0, named=True)
    both = [rms(_test_error("MOVE_FORWARD", r)) for r in (0, 1)]
    assert mf["final_mean"] == pytest.approx(np.mean(both), abs=1e-7)
    assert mf["average_sd"] == pytest.approx(np.std(both, ddof=1) * AVERAGE, abs=1e-7)


# ------------------------------------------------------------------ Fig. 4 and the words
def test_fig4_is_the_mean_and_sd_over_replications_of_the_level_means(run, scored):
    summary = open_run(run).summary
    table = fig4.level_table(scored, summary).sort("level")
    assert table["level_name"].to_list() == ["BG", "HG1", "HG2"]
    assert table["paper_final"].to_list() == [0.08, 0.05, 0.09]
    for r in table.iter_rows(named=True):
        words = [w for w, lv in LEVEL.items() if lv == r["level"]]
        per_rep = [np.mean([rms(_test_error(w, rep)) for w in words]) for rep in (0, 1)]
        assert r["final_mean"] == pytest.approx(np.mean(per_rep), abs=1e-7)
        assert r["final_sd"] == pytest.approx(np.std(per_rep, ddof=1), abs=1e-7)
        assert r["average_mean"] == pytest.approx(np.mean(per_rep) * AVERAGE, abs=1e-7)
        assert r["n_replications"] == 2
        s = summary["levels"][r["level_name"]]
        assert r["summary_final_mean"] == s["final_rms"]["mean"]
        assert r["summary_final_sd"] == s["final_rms"]["sd"]
        assert r["summary_average_mean"] == s["average_rms"]["mean"]
        assert r["summary_average_sd"] == s["average_rms"]["sd"]
    assert fig4.summary_agreement(table) < 1e-6
    shifted = table.with_columns(summary_average_mean=pl.col("summary_average_mean") + 0.01)
    assert fig4.summary_agreement(shifted) == pytest.approx(0.01, abs=1e-6)
    shifted = table.with_columns(summary_final_mean=pl.col("summary_final_mean") - 0.02)
    assert fig4.summary_agreement(shifted) == pytest.approx(0.02, abs=1e-6)


def test_without_a_summary_there_is_nothing_to_agree_with(scored):
    table = fig4.level_table(scored, None)
    assert table["summary_final_mean"].is_null().all()
    assert fig4.summary_agreement(table) is None
    assert table["final_mean"].is_not_null().all()


def test_a_word_succeeds_only_when_every_joint_is_within_the_tolerance(run, scored):
    """CLOSE_LEFT_ARM: RMS 0.053 and 0.080, both within 0.1, one joint 0.15 and 0.225 off:
    0 %; CLOSE_RIGHT_ARM 0.05 and 0.075 on every joint: 100 %; MOVE_FORWARD -0.2 on one
    joint: 0 %; GRAB 0.06 and 0.09: 100 %; CARRY: 0 %."""
    words = fig4.word_table(scored, open_run(run).meta)
    got = dict(zip(words["word_name"].cast(pl.String), words["success_mean"], strict=True))
    assert got == {"CLOSE_LEFT_ARM": 0.0, "CLOSE_RIGHT_ARM": 1.0, "MOVE_FORWARD": 0.0,
                   "GRAB": 1.0, "CARRY": 0.0}
    summary = open_run(run).summary["words"]
    assert got == {w: s["success_rate"] for w, s in summary.items()}


def test_success_is_the_share_of_replications_and_takes_the_configs_tolerance(scored):
    """At a tolerance of 0.08: GRAB's 0.06 passes and its 0.09 fails (50 %), CLOSE_RIGHT_ARM
    passes in both (0.05, 0.075)."""
    meta = SimpleNamespace(success_tolerance=0.08)
    words = fig4.word_table(scored, meta)
    got = dict(zip(words["word_name"].cast(pl.String), words["success_mean"], strict=True))
    assert got["GRAB"] == 0.5 and got["CLOSE_RIGHT_ARM"] == 1.0
    grab = words.filter(pl.col("word_name") == "GRAB").row(0, named=True)
    assert grab["final_mean"] == pytest.approx(rms(TEST_ERRORS["GRAB"]) * 1.25, abs=1e-7)
    assert grab["n_replications"] == 2 and grab["level"] == 1


# ------------------------------------------------------------------ the spread and its text
def test_spread_is_mean_sample_sd_min_max_and_the_replications_counted():
    per_rep = pl.DataFrame({"replication": [0, 1, 2, 0, 0], "k": ["a", "a", "a", "b", "b"],
                            "v": [1, 2, 6, 5, 7]})
    out = stats.spread(per_rep, ["k"], ["v"])
    a, b = out.iter_rows(named=True)
    assert (a["v_mean"], a["v_sd"], a["v_min"], a["v_max"]) == (3.0, pytest.approx(
        math.sqrt(7)), 1.0, 6.0)
    assert a["n_replications"] == 3 and out.schema["n_replications"] == pl.Int32
    assert b["n_replications"] == 1 and b["v_mean"] == 6.0  # two rows, one replication
    single = stats.spread(per_rep.filter(pl.col("replication") == 2), ["k"], ["v"])
    assert single.row(0, named=True)["v_sd"] is None


def test_a_number_is_printed_to_its_digits_or_two_significant_below_001():
    assert stats.fmt(0.0814, 0.0123) == "0.081 ± 0.012"
    assert stats.fmt(0.00421, 0.00114) == "0.0042 ± 0.0011"
    assert stats.fmt(0.5, None) == "0.500" and stats.fmt(0.5, float("nan")) == "0.500"
    assert stats.fmt(None, 0.1) == "–" and stats.fmt(float("nan"), 0.1) == "–"
    assert stats.fmt(1234.5, 10.0, 2, "g") == "1.2e+03 ± 10"
    assert stats.fmt(0.12345, 0.0, 2, "f") == "0.12 ± 0.00"
    assert stats.fmt(0.0, 0.001) == "0.000 ± 0.001"
    assert stats.num(0.01) == "0.010" and stats.num(-0.004) == "-0.004"
    assert stats.num(0.0) == "0.000" and stats.num(None) == "–"
    assert stats.num(float("nan")) == "–" and stats.num(0.1234, 2) == "0.12"
    assert stats.plural(1, "replication") == "1 replication"
    assert stats.plural(0, "word") == "0 words" and stats.plural(3, "word") == "3 words"


def test_a_joint_exactly_at_the_tolerance_is_within_it():
    """0.0625 is exact in float32 and float64: at a tolerance of 0.0625 it succeeds."""
    scored = pl.DataFrame({"replication": [0, 0], "stage": [3, 3], "word": [0, 1],
                           "word_name": ["A", "B"], "level": [0, 0], "final": [0.02, 0.02],
                           "average": [0.01, 0.01],
                           "final_max_joint_error": [0.0625, 0.0625001]},
                          schema_overrides={"final_max_joint_error": pl.Float32})
    words = fig4.word_table(scored, SimpleNamespace(success_tolerance=0.0625))
    assert words["success_mean"].to_list() == [1.0, 0.0]


def test_the_test_levels_are_named_per_replication(scored):
    per_rep = fig4.test_levels(scored).sort("replication", "level")
    assert per_rep["level_name"].to_list() == ["BG", "HG1", "HG2"] * 2
    assert per_rep["replication"].to_list() == [0, 0, 0, 1, 1, 1]


def test_the_fig4_table_is_typed_even_where_nothing_is_known_beside_ours():
    """A level the paper does not have (HG3, a word taught at the prompt), and no summary."""
    scored = pl.DataFrame({"replication": [0], "stage": [3], "global_epoch": [9], "level": [3],
                           "word": [0], "final": [0.2], "average": [0.3]},
                          schema_overrides={"level": pl.Int8})
    table = fig4.level_table(scored, None)
    assert table["level_name"].to_list() == ["HG3"] and table["paper_final"].to_list() == [None]
    for column in ("paper_final", "summary_final_mean", "summary_final_sd",
                   "summary_average_mean", "summary_average_sd"):
        assert table.schema[column] == pl.Float64, column


def test_an_actions_final_error_is_its_last_steps_in_any_row_order(run):
    opened = open_run(run)
    (f, _) = frames.replication_frames(opened, STEP_COLUMNS)
    ordered = curves.scored_actions(f.steps, opened.meta)
    shuffled = curves.scored_actions(f.steps.sample(fraction=1.0, shuffle=True, seed=3),
                                     opened.meta)
    assert_frame_equal(shuffled, ordered, rel_tol=1e-12)  # the mean summed in another order
    assert ordered.columns == ["action", "replication", "stage", "epoch", "trial", "phase",
                               "word", "word_name", "level", "global_epoch", "final", "average",
                               "final_max_joint_error"]


def test_an_action_missing_its_first_step_is_not_scored(run):
    """Its last step is there, but not all its steps: no score (a filtered frame)."""
    opened = open_run(run)
    (f, _) = frames.replication_frames(opened, STEP_COLUMNS)
    first = f.steps.row(0, named=True)  # BG epoch 0, trial 0: one action of 4 steps
    cut = f.steps.filter(~(pl.col("step") == first["step"]))
    got = curves.scored_actions(cut, opened.meta)
    assert got.height == curves.scored_actions(f.steps, opened.meta).height - 1
    assert got.filter(pl.col("stage") == 0, pl.col("epoch") == 0,
                      pl.col("trial") == 0).height == 0


def test_scores_equal_to_the_runners_to_the_bit_differ_by_zero(run):
    opened = open_run(run)
    (f, _) = frames.replication_frames(opened, STEP_COLUMNS)
    s = curves.scored_actions(f.steps, opened.meta)
    same = s.select(*curves.TRIAL_KEYS, final_posture_error="final",
                    average_posture_error="average")
    check = curves.check_trials(s, same)
    assert (check["max_final_diff"], check["max_average_diff"]) == (0.0, 0.0)
    none = curves.check_trials(s, same.clear())
    assert none == {"matched": 0, "scored": s.height, "trials": 0, "max_final_diff": 0.0,
                    "max_average_diff": 0.0}


def test_a_log_of_trials_only_is_scored_from_the_runners_trial_rows(run):
    """The same trials, their scores from /trial instead of the angles: equal to the bit
    where the runner's float32 allows, no largest joint error, and a note."""
    from grounding.analysis import collect

    opened = open_run(run)
    (f, _) = frames.replication_frames(opened, STEP_COLUMNS)
    from_angles = curves.scored_actions(f.steps, opened.meta)
    from_trials = collect.scored_from_trials(f.trials)
    assert from_trials.columns == from_angles.columns
    assert from_trials.schema["final"] == pl.Float64
    assert from_trials.schema["final_max_joint_error"] == pl.Float32
    assert from_trials["final_max_joint_error"].is_null().all()
    # an action is named by its first step: the trial's, or (from the angles) its scored one's
    assert from_trials["action"].to_list() == f.trials["first_step"].cast(pl.Int64).to_list()
    assert_frame_equal(from_trials.drop("final_max_joint_error", "action"),
                       from_angles.drop("final_max_joint_error", "action"), check_dtypes=False,
                       abs_tol=1e-6)
    trials_only = frames.ReplicationFrames(0, f.steps.clear(), f.trials, True)
    partial = collect.reduce_replication(trials_only, opened)
    assert partial.notes == ["Replication 0 logged trials only (no steps): its curves use "
                             "the runner's /trial scores and it has no hidden states."]
    assert partial.check == {} and partial.n_steps == 0 and partial.test_states.height == 0
    assert partial.scored.height == from_angles.height
    nothing = frames.ReplicationFrames(0, f.steps.clear(), f.trials.clear(), False)
    assert collect.reduce_replication(nothing, opened).notes == []
