"""Contracts of the paper's method, checked on runs whose words are really learned.

The smoke preset learns nothing, so every word fails whatever the scoring does; these tests use
the learning fixture (``--preset learning``: 3 basic words, GRAB, CARRY; every word succeeds
under the default model) and read what they check from the run's own log and files, so a
scoring rule, a curriculum or a transfer that departs from the paper fails here.
"""

import json
from collections import Counter

import numpy as np
import pytest

from grounding.config.experiment import load_config
from grounding.core.names import PHASES, STAGES
from grounding.learner.action import ActionScore
from grounding.learner.checkpoint import Checkpoint
from grounding.learner.lexicon import Lexicon
from grounding.logging.reader import read_log

STAGE = {name: i for i, name in enumerate(STAGES)}
PHASE = {name: i for i, name in enumerate(PHASES)}
TINY = Lexicon.load("tiny")
UNIT = {name: w.unit for name, w in TINY.words.items()}
CFG = load_config(preset="learning")


@pytest.fixture(scope="module")
def log(learned):
    return read_log(learned / "rep-000.mcap")


@pytest.fixture(scope="module")
def sequential(cli, tmp_path_factory):
    out = tmp_path_factory.mktemp("sequential") / "run"
    r = cli("run", "--preset", "learning", "--out", str(out), "--no-replay", "--no-report",
            "--quiet", "--set", "curriculum.transfer=sequential",
            "--set", "curriculum.bg_epochs=2", "--set", "curriculum.hg1_epochs=2",
            "--set", "curriculum.hg2_epochs=2")
    assert r.returncode == 0, r.stderr
    return read_log(out / "rep-000.mcap")


# ------------------------------------------------------------------ scoring
def test_every_word_of_the_learning_fixture_is_learned(learned):
    words = json.loads((learned / "rep-000.json").read_text())["words"]
    assert set(words) == set(TINY.words)
    assert all(w["success"] for w in words.values()), {k: w["final_rms"]
                                                      for k, w in words.items()}
    summary = json.loads((learned / "summary.json").read_text())
    assert all(w["success_rate"] == 1.0 for w in summary["words"].values())


def test_success_is_every_joint_within_the_tolerance_at_the_boundary():
    tol = 0.1
    inside = ActionScore(0.0, 0.0, [0.0999999] * 7 + [-0.1])
    outside = ActionScore(0.0, 0.0, [0.0] * 7 + [0.1000001])
    negative = ActionScore(0.0, 0.0, [-0.1000001] + [0.0] * 7)
    assert inside.success(tol)
    assert not outside.success(tol)
    assert not negative.success(tol)


def test_success_in_the_results_follows_the_rule_from_the_joint_errors(learned):
    tol = CFG.scoring.success_tolerance
    words = json.loads((learned / "rep-000.json").read_text())["words"]
    for w in words.values():
        assert w["success"] == all(abs(e) <= tol for e in w["final_joint_errors"])


def test_the_logged_final_and_average_errors_are_the_papers(log):
    """Final: RMS over the 8 joints at step 100; average: over all 100 steps (section 3)."""
    steps, trials = log.steps, log.trials
    for row in trials[trials["stage"] == STAGE["TEST"]]:
        s = steps[row["first_step"]:row["first_step"] + row["n_steps"]]
        err = s["demonstrator_angles"].astype(float) - s["imitator_angles"].astype(float)
        rms = np.sqrt((err ** 2).mean(axis=1))
        assert row["final_posture_error"] == pytest.approx(rms[-1], abs=1e-6)
        assert row["average_posture_error"] == pytest.approx(rms.mean(), abs=1e-6)


# ------------------------------------------------------------------ the test stage
def test_the_test_stage_does_not_learn(log):
    test = log.steps[log.steps["stage"] == STAGE["TEST"]]
    assert len(test) == len(TINY.words) * CFG.curriculum.steps_per_action
    assert np.all(test["learning_rate"] == 0)
    assert np.all(np.isnan(test["target"]))
    assert np.all(test["phase"] == PHASE["test"])


def test_the_test_checkpoint_holds_hg2s_weights(learned):
    hg2 = Checkpoint.load(learned / "checkpoints" / "rep-000-HG2.npz").network.weights()
    test = Checkpoint.load(learned / "checkpoints" / "rep-000-TEST.npz").network.weights()
    for name in ("w_in", "b_hidden", "w_out", "b_out"):
        assert np.array_equal(getattr(hg2, name), getattr(test, name)), name


# ------------------------------------------------------------------ the curriculum
def test_each_epoch_holds_the_papers_trials(log):
    """BG: the basic words; HG1: the first-order words and the basic words rehearsed (the
    paper's 13 = 5 + 8); HG2 (rehearse_in_hg2): every word so far."""
    trials = log.trials
    by_level = {0: {"CLOSE_LEFT_ARM", "CLOSE_RIGHT_ARM", "MOVE_FORWARD"}, 1: {"GRAB"},
                2: {"CARRY"}}
    expected = {"BG": by_level[0], "HG1": by_level[0] | by_level[1],
                "HG2": by_level[0] | by_level[1] | by_level[2]}
    names = {w.unit: n for n, w in TINY.words.items()}
    for stage, words in expected.items():
        rows = trials[trials["stage"] == STAGE[stage]]
        epochs = Counter(rows["epoch"].tolist())
        assert len(epochs) == getattr(CFG.curriculum, f"{stage.lower()}_epochs")
        for epoch in epochs:
            got = [names[u] for u in rows[rows["epoch"] == epoch]["word"]]
            assert sorted(got) == sorted(words), (stage, epoch, got)
            for name in got:
                kind = "imitate" if name in by_level[0] else "transfer"
                row = rows[(rows["epoch"] == epoch) & (rows["word"] == UNIT[name])][0]
                assert row["phase"] == PHASE[kind]


def test_trials_are_shuffled_every_epoch(log):
    rows = log.trials[log.trials["stage"] == STAGE["HG2"]]
    orders = {tuple(rows[rows["epoch"] == e]["word"].tolist()) for e in set(rows["epoch"])}
    assert len(orders) > 1  # with 5 words and 20 epochs, a fixed order would be one order


def test_every_phase_learns_at_the_configured_rate(log):
    cur = CFG.curriculum
    steps = log.steps
    expected = {("BG", "imitate"): cur.bg_learning_rate,
                ("HG1", "imitate"): cur.hg_rehearsal_learning_rate,
                ("HG2", "imitate"): cur.hg_rehearsal_learning_rate,
                ("HG1", "transfer"): cur.hg_learning_rate,
                ("HG2", "transfer"): cur.hg_learning_rate,
                ("HG1", "recall"): 0.0, ("HG2", "recall"): 0.0, ("TEST", "test"): 0.0}
    for (stage, phase), lr in expected.items():
        sel = steps[(steps["stage"] == STAGE[stage]) & (steps["phase"] == PHASE[phase])]
        assert len(sel), (stage, phase)
        assert np.all(sel["learning_rate"] == np.float32(lr)), (stage, phase)
    # the fixture's HG rate differs from the paper's on purpose; a rule that hard-coded the
    # paper's numbers instead of reading the config would fail above
    assert cur.hg_learning_rate != 0.01


# ------------------------------------------------------------------ grounding transfer
def test_merge_transfer_teaches_each_output_from_the_defining_word_that_drives_it(log):
    steps, trials = log.steps, log.trials
    row = trials[(trials["stage"] == STAGE["HG1"]) & (trials["word"] == UNIT["GRAB"])][-1]
    s = steps[row["first_step"]:row["first_step"] + row["n_steps"]]
    n = CFG.curriculum.steps_per_action
    recall_left, recall_right, train = s[:n], s[n:2 * n], s[2 * n:]
    assert np.all(recall_left["word"] == UNIT["CLOSE_LEFT_ARM"])
    assert np.all(recall_right["word"] == UNIT["CLOSE_RIGHT_ARM"])
    assert np.all(train["word"] == UNIT["GRAB"]) and np.all(train["phase"] == PHASE["transfer"])
    left, right = recall_left["output"][0], recall_right["output"][0]
    pick = np.where(np.abs(left) >= np.abs(right), left, right)
    assert np.array_equal(train["target"][0], pick)


def test_sequential_transfer_runs_one_cycle_per_defining_word_in_order(sequential):
    steps, trials = sequential.steps, sequential.trials
    n = 100
    for word, parts in (("GRAB", ("CLOSE_LEFT_ARM", "CLOSE_RIGHT_ARM")),
                        ("CARRY", ("GRAB", "MOVE_FORWARD"))):
        row = trials[(trials["word"] == UNIT[word]) & (trials["phase"] == PHASE["transfer"])][-1]
        s = steps[row["first_step"]:row["first_step"] + row["n_steps"]]
        assert len(s) == 4 * n
        for cycle, part in enumerate(parts):
            recall, train = s[2 * cycle * n:(2 * cycle + 1) * n], s[(2 * cycle + 1) * n:
                                                                  (2 * cycle + 2) * n]
            assert np.all(recall["phase"] == PHASE["recall"])
            assert np.all(recall["word"] == UNIT[part]) and np.all(recall["cycle"] == cycle)
            assert np.all(train["phase"] == PHASE["transfer"])
            assert np.all(train["word"] == UNIT[word]) and np.all(train["cycle"] == cycle)
            # the cycle is taught the outputs recalled for its own defining word, where it
            # teaches them (NaN: an output the other word's cycle teaches)
            recalled = np.repeat(recall["output"][:1], n, 0)
            taught = np.isfinite(train["target"])
            assert np.array_equal(train["target"][taught], recalled[taught])


def test_grounding_transfer_never_learns_from_the_demonstrator(monkeypatch):
    """Section 3: in HG the imitator's joints are compared with the demonstrator's only to
    show the errors; they "are never used by the imitator during back propagation".  With
    every composite word's demonstrator program replaced by zeros, the weights after the
    whole curriculum are the same to the bit."""
    from grounding.learner.replication import run_replication
    from grounding.sim import perform

    config = load_config(preset="learning", overrides={"curriculum": {
        "bg_epochs": 3, "hg1_epochs": 3, "hg2_epochs": 3}})

    def weights():
        _, net = run_replication(config, TINY, 0)
        return net.weights()

    normal = weights()
    real = perform.program_for

    def still(world, parts, steps):
        program = real(world, parts, steps)
        return program * 0.0 if len(parts) > 1 else program

    monkeypatch.setattr(perform, "program_for", still)
    blind = weights()
    for name in ("w_in", "b_hidden", "w_out", "b_out"):
        assert np.array_equal(getattr(normal, name), getattr(blind, name)), name
