"""RMS curves are computed from the logged angles and agree with the runner's /trial scores."""

import polars as pl
import pytest
from fake_runs import FakeRun, write_fake_run

from grounding.analysis import curves, fig4, frames
from grounding.analysis.collect import STEP_COLUMNS
from grounding.analysis.source import open_run


@pytest.mark.parametrize("transfer", ["merge", "sequential"])
def test_scores_from_angles_match_trial_rows(tmp_path, transfer):
    fake = FakeRun(bg_epochs=2, hg1_epochs=2, hg2_epochs=2, steps_per_action=12,
                   transfer=transfer, replications=1)
    run = open_run(write_fake_run(tmp_path / "run", fake))
    (rep,) = list(frames.replication_frames(run, STEP_COLUMNS))
    scored = curves.scored_actions(rep.steps, run.meta)
    check = curves.check_trials(scored, rep.trials)
    assert check["matched"] == check["scored"] == check["trials"] == rep.trials.height
    assert check["max_final_diff"] < 1e-6 and check["max_average_diff"] < 1e-6
    # the scored action of a transfer trial is its last transfer cycle, never a recall
    assert set(scored.filter(pl.col("level") > 0, pl.col("stage") < 3)["phase"]) == {2}


def test_level_and_word_curves_spread_over_replications(tmp_path):
    fake = FakeRun(bg_epochs=2, hg1_epochs=2, hg2_epochs=2, steps_per_action=10,
                   replications=3)
    run = open_run(write_fake_run(tmp_path / "run", fake))
    scored = pl.concat([curves.scored_actions(f.steps, run.meta)
                        for f in frames.replication_frames(run, STEP_COLUMNS)])
    levels = curves.level_curves(scored)
    assert (levels["n_replications"] == 3).all()
    assert levels["final_sd"].is_not_null().all()
    # BG words in every epoch, HG1 from the first HG1 epoch, HG2 from the first HG2 epoch
    first = levels.group_by("level").agg(pl.col("global_epoch").min()).sort("level")
    assert first.rows() == [(0, 0), (1, 2), (2, 4)]
    words = curves.word_curves(scored)
    assert words.filter(pl.col("stage") == 3).height == 16
    # Fig. 4 values = mean over replications of the per-level means at test
    table = fig4.level_table(scored, None)
    per_rep = fig4.test_levels(scored).filter(pl.col("level") == 2)["final"]
    assert table.filter(pl.col("level") == 2)["final_mean"][0] == pytest.approx(per_rep.mean())
