"""A run whose lexicon holds sequence words (configs/lexicons/sequences.toml): an action
longer than 100 steps flows through the log, the analysis, the replay and the export."""

import json

import numpy as np
import polars as pl
import pytest
from replay_support import Rrd

from grounding.analysis.export import export_parquet
from grounding.config.experiment import load_config
from grounding.experiment.runner import run
from grounding.logging.reader import read_log

STEPS = 60  # a sequence of two: 120 steps an action


def test_a_sequence_words_long_action_flows_through_log_analysis_replay_and_export(tmp_path):
    config = load_config(overrides={
        "lexicon": "sequences", "network": {"architecture": "recurrent",
                                            "proprioception": True},
        "curriculum": {"steps_per_action": STEPS, "bg_epochs": 1, "hg1_epochs": 1,
                       "hg2_epochs": 1},
        "run": {"jobs": 1}})
    outcome = run(config, tmp_path / "run", show_progress=False)
    assert outcome.status == "complete" and outcome.report and outcome.replay
    folder = outcome.run_dir
    log = read_log(folder / "rep-000.mcap")
    unit = log.words.index("REACH_AND_TAKE")
    tests = log.trials[(log.trials["word"] == unit) & (log.trials["phase"] == 3)]
    assert tests["n_steps"].tolist() == [2 * STEPS]
    action = log.steps[log.steps["step"] >= tests["first_step"][0]][:2 * STEPS]
    assert action["trial_step"].tolist() == list(range(2 * STEPS))
    # the demonstrator opens its arms, then closes them: OPEN_ARMS's program then GRAB's
    left = action["demonstrator_angles"][:, 0]
    assert left[STEPS - 1] > left[0] + 0.3 and left[-1] < left[STEPS - 1] - 0.3

    # the analysis scores the whole action, as the run did
    words = json.loads((folder / "summary.json").read_text())["words"]
    scored = pl.read_parquet(folder / "report" / "scored_trials.parquet").filter(
        (pl.col("word_name") == "REACH_AND_TAKE") & (pl.col("stage") == 3))
    assert scored["final"].to_list() == pytest.approx([words["REACH_AND_TAKE"]["final_rms"]],
                                                     abs=1e-6)  # float32 in the log

    # the report's trajectory studies, there for the recurrent network
    order = pl.read_parquet(folder / "report" / "trajectory_order.parquet")
    seq = order.filter(pl.col("word_name") == "REACH_AND_TAKE").row(0, named=True)
    assert seq["sequence"] and 0 <= seq["in_order"] <= 1
    assert "Hidden trajectories at test (recurrent network)" in (
        folder / "report" / "report.md").read_text()
    parts = pl.read_parquet(folder / "report" / "trajectory_parts.parquet")
    assert parts.filter(pl.col("word_name") == "REACH_AND_TAKE")["step"].max() == 2 * STEPS - 1

    # the replay holds every step of it, the export every row
    steps_in_replay, _ = Rrd(outcome.replay).column("/signals/posture_error",
                                                 "Scalars:scalars")
    assert set(range(int(tests["first_step"][0]), int(tests["first_step"][0]) + 2 * STEPS)
               ) <= set(steps_in_replay.tolist())
    exported = export_parquet(folder, tmp_path / "export")
    frame = pl.read_parquet(exported / "steps.parquet").filter(
        (pl.col("stage") == 3) & (pl.col("word") == unit))
    assert frame.height == 2 * STEPS and frame["trial_step"].max() == 2 * STEPS - 1
    assert np.isfinite(frame["posture_error"].to_numpy()).all()
