"""The columns a scan adds and the parquet export (analysis/columns.py, export.py) on the run of
known answers (tests/known_support.py): the joint error is -e (k + 1) / n at step k of n, NaN
on a recall; a filter on a name an Enum cannot hold is refused with the names it can; an
export holds the scans' rows, or the selection's, and the curriculum's counts."""

from __future__ import annotations

import numpy as np
import polars as pl
import pytest
from known_support import PAPER_WORDS, Plan, error_vector, known_act, write_known_run

from grounding.analysis import scan_run, scan_trials
from grounding.analysis.columns import _unknown, by_joint, check_enum_filters, joint_names
from grounding.analysis.errors import AnalysisError
from grounding.analysis.export import default_out, export_parquet
from grounding.analysis.source import open_run
from grounding.core.body import OUTPUT_NAMES

PLAN = Plan(replications=2)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return write_known_run(tmp_path_factory.mktemp("export") / "run", PLAN, known_act)


def test_the_joint_error_is_the_actions_vector_growing_step_by_step_and_nan_on_a_recall(run):
    from known_support import Action

    steps = scan_run(run).filter(pl.col("replication") == 1, pl.col("stage") == 3).select(
        "word_name", "trial_step", "joint_error").collect()
    for r in steps.iter_rows(named=True):
        a = Action(1, "TEST", 0, r["word_name"], "test", 0, r["word_name"])
        want = -error_vector(a) * (r["trial_step"] + 1) / PLAN.steps
        np.testing.assert_allclose(r["joint_error"], want, atol=1e-6)
    recall = scan_run(run).filter(pl.col("phase_name") == "recall").select(
        "joint_error").collect()
    # a replication's recalls: GRAB's 2 in each HG1 and HG2 epoch and CARRY's 2 in each HG2
    # epoch (2 + 2 + 4 + 4 actions of 4 steps): 48 steps, 96 in two replications
    assert recall.height == 96
    assert np.isnan(recall["joint_error"].to_numpy().astype(float)).all()


def test_each_8_vector_spreads_into_a_column_per_joint_named_from_the_log(run):
    opened = open_run(run)
    assert joint_names(opened) == joint_names(run) == OUTPUT_NAMES
    frame = scan_run(run).select(*by_joint("joint_error", run)).head(3).collect()
    assert frame.columns == [f"joint_error.{n}" for n in OUTPUT_NAMES]
    whole = scan_run(run).select("joint_error").head(3).collect()["joint_error"]
    assert np.array_equal(frame.to_numpy(), whole.to_numpy())


@pytest.mark.parametrize("where, message", [
    (pl.col("stage_name") == "TEXT", "stage_name holds no 'TEXT' (nearest: TEST), so a filter "
                                     "comparing with it selects all rows or none; its values "
                                     "are BG, HG1, HG2, TEST"),
    (pl.col("phase_name") != "imitation", "phase_name holds no 'imitation' (nearest: imitate)"),
    ((pl.col("epoch") > 0) & (pl.col("word_name") == "GRABB"), "word_name holds no 'GRABB' "
                                                               "(nearest: GRAB), so"),
    (pl.col("word_name").is_in(["GRAB", "WAVE"]).not_(), None),  # is_in: dropped by polars
])
def test_a_filter_on_a_name_an_enum_cannot_hold_is_refused_naming_the_names(run, where,
                                                                            message):
    if message is None:
        assert scan_run(run).filter(where).select(pl.len()).collect().item() > 0
        return
    with pytest.raises(AnalysisError) as caught:
        scan_run(run).filter(where).select("step").collect()
    assert message in str(caught.value)
    with pytest.raises(AnalysisError):
        scan_trials(run).filter(where).select("stage").collect()


def test_the_enum_check_looks_into_every_branch_and_leaves_other_columns_alone():
    enums = {"word_name": ["A", "B"], "stage_name": ["BG", "TEST"]}
    check_enum_filters(None, enums)
    check_enum_filters((pl.col("word_name") == "A") | (pl.col("stage_name") == "TEST"), enums)
    check_enum_filters(pl.col("other") == "Z", enums)  # not an Enum column
    check_enum_filters(pl.col("word_name") == pl.col("other"), enums)  # no literal
    check_enum_filters(pl.col("word_name").is_null(), enums)
    with pytest.raises(AnalysisError, match="word_name holds no 'C'"):
        check_enum_filters(((pl.col("epoch") > 1) | ~(pl.col("word_name") == "C")), enums)
    with pytest.raises(AnalysisError, match="stage_name holds no 'X', so a .*; its values are "
                                            "BG, TEST$"):
        check_enum_filters(pl.lit("X") == pl.col("stage_name"), enums)
    assert _unknown("w", "Q", ["A"]) == ("w holds no 'Q', so a filter comparing with it "
                                         "selects all rows or none; its values are A")


def test_an_export_holds_every_step_and_trial_of_the_scans(run, tmp_path):
    out = export_parquet(run, tmp_path / "parquet")
    assert out == tmp_path / "parquet"
    steps = pl.read_parquet(out / "steps.parquet")
    trials = pl.read_parquet(out / "trials.parquet")
    assert steps.height == 2 * 164 and trials.height == 2 * 29
    assert steps.equals(scan_run(run).collect())
    assert trials.equals(scan_trials(run).collect())
    with pytest.raises(Exception, match="exists"):
        export_parquet(run, out)


def test_an_export_of_a_selection_holds_only_its_rows(run, tmp_path):
    out = export_parquet(open_run(run), tmp_path / "sel", replications=[1],
                         stages=["TEST", "HG1"], words=["GRAB", "CARRY"])
    steps = pl.read_parquet(out / "steps.parquet")
    assert set(steps["replication"]) == {1}
    assert set(steps["stage_name"].cast(pl.String)) == {"TEST", "HG1"}
    assert set(steps["word_name"].cast(pl.String)) == {"GRAB", "CARRY"}
    assert steps.height == 2 * 4 * 1 + 2 * 4  # HG1: GRAB's transfer x 2 epochs; TEST: 2 words
    trials = pl.read_parquet(out / "trials.parquet")
    assert trials.height == 2 + 2
    with pytest.raises(AnalysisError, match="word_name holds no 'GRABB'"):
        export_parquet(run, tmp_path / "bad", words=["GRABB"])
    assert not (tmp_path / "bad").exists()


def test_an_export_goes_into_the_run_folder_or_beside_a_log(run):
    assert default_out(open_run(run)) == run / "parquet"
    assert default_out(open_run(run / "rep-001.mcap")) == run / "rep-001-parquet"
    assert list(PAPER_WORDS)  # the lexicon the counts above are of
