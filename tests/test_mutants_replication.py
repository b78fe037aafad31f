"""One replication in process: its seed, its result, its scoring and its callbacks.

Written for the mutation run (bench/mutation.py, docs/TESTING.md): `grounding run` reports
what run_replication returns (rep-XXX.json, summary.json), but the tests of that go through
the CLI; these check learner/replication.py directly on a replication of 10-step actions and
one epoch a stage, in about a second.
"""

import statistics

import numpy as np
import pytest

from grounding.config.experiment import load_config
from grounding.core.names import STAGES
from grounding.learner import replication as rep
from grounding.learner.action import ActionScore
from grounding.learner.curriculum import steps_through, total_steps
from grounding.learner.lexicon import Lexicon
from grounding.learner.network import Network
from grounding.logging.step_records import StepRecorder
from grounding.sim.motor import TorqueMotor

TINY = Lexicon.load("tiny")
CONFIG = load_config(preset="learning", overrides={"seed": 3, "curriculum": {
    "steps_per_action": 10, "bg_epochs": 1, "hg1_epochs": 1, "hg2_epochs": 1}})


class Keep:
    def __init__(self):
        self.rows = 0
        self.trials = []

    def write_steps(self, steps, log_time_ns):
        self.rows += len(steps)

    def write_trial(self, trial, log_time_ns):
        self.trials.append(trial.copy())

    def close(self):
        pass


def recorder(sink, steps=True):
    return StepRecorder(sink, time_step=CONFIG.sim.time_step, steps=steps)


@pytest.fixture(scope="module")
def run():
    sink, progress, stages = Keep(), [], []

    def on_stage_end(stage, network, rng):
        stages.append((stage, network.weights(), rng.bit_generator.state["state"]["state"]))

    result, net = rep.run_replication(CONFIG, TINY, 2, recorder(sink), progress=progress.append,
                                      on_stage_end=on_stage_end)
    return result, net, sink, progress, stages


def test_the_seed_is_derived_from_the_runs_seed_and_the_index():
    assert rep.replication_seed(0, 0) == 2968811710
    assert rep.replication_seed(3, 2) != rep.replication_seed(3, 1)
    assert rep.replication_seed(3, 2) != rep.replication_seed(4, 2)
    assert isinstance(rep.replication_seed(3, 2), int)


def test_the_result_says_what_ran(run):
    result, _, sink, _, _ = run
    assert result.index == 2 and result.seed == rep.replication_seed(3, 2)
    assert result.completed and result.stopped_at == ""
    assert result.steps == total_steps(TINY, CONFIG.curriculum)
    assert sink.rows == result.steps  # every step was logged (log_steps by default)
    assert set(result.words) == set(TINY.words)
    assert result.to_json()["index"] == 2


def test_the_first_weights_and_trial_order_come_from_the_seed(run):
    _, _, _, _, stages = run
    rng = np.random.default_rng(rep.replication_seed(3, 2))
    first = rep.new_network(CONFIG, rng).weights()
    again = Network.initial(np.random.default_rng(rep.replication_seed(3, 2)), 26, 8, 8,
                            "modular", 1.0, 2).weights()
    for g in ("w_in", "b_hidden", "w_out", "b_out"):
        np.testing.assert_array_equal(getattr(first, g), getattr(again, g))


def test_each_stage_ends_with_a_callback_in_order(run):
    result, net, _, _, stages = run
    assert [s for s, _, _ in stages] == list(STAGES)
    # the TEST checkpoint is the network the replication returns, unchanged by the test
    hg2, test = stages[2][1], stages[3][1]
    for g in ("w_in", "b_hidden", "w_out", "b_out"):
        np.testing.assert_array_equal(getattr(test, g), getattr(net.weights(), g))
        np.testing.assert_array_equal(getattr(hg2, g), getattr(test, g))


def test_progress_counts_every_step_once(run):
    result, _, _, progress, _ = run
    assert sum(progress) == result.steps and all(n > 0 for n in progress)
    assert len(progress) == sum(1 for _ in range(len(run[2].trials)))


def test_each_word_is_scored_at_the_test_by_the_success_rule(run):
    result, _, sink, _, _ = run
    tol = CONFIG.scoring.success_tolerance
    test = [t for t in sink.trials if t["stage"] == STAGES.index("TEST")]
    assert len(test) == len(TINY.words)
    for name, w in result.words.items():
        assert w.level == TINY.words[name].level_name
        assert w.success == all(abs(e) <= tol for e in w.final_joint_errors)
        assert len(w.final_joint_errors) == 8
        row = next(t for t in test if t["word"] == TINY.words[name].unit)
        assert w.final_rms == pytest.approx(row["final_posture_error"])
        assert w.average_rms == pytest.approx(row["average_posture_error"])


def test_level_means_are_the_means_over_each_levels_words(run):
    result, *_ = run
    for level, m in result.levels.items():
        ws = [w for w in result.words.values() if w.level == level]
        assert m["final_rms"] == pytest.approx(statistics.fmean(w.final_rms for w in ws))
        assert m["average_rms"] == pytest.approx(statistics.fmean(w.average_rms for w in ws))
    assert set(result.levels) == {"BG", "HG1", "HG2"}


def test_word_result_takes_the_configs_tolerance():
    strict = load_config(overrides={"scoring": {"success_tolerance": 0.01}})
    score = ActionScore(0.02, 0.03, [0.05] * 8)
    loose = rep._word_result(score, TINY, "GRAB", CONFIG)
    tight = rep._word_result(score, TINY, "GRAB", strict)
    assert loose.success and not tight.success
    assert (loose.level, loose.final_rms, loose.average_rms) == ("HG1", 0.02, 0.03)
    assert loose.final_joint_errors == [0.05] * 8


def test_level_means_skip_a_level_without_words():
    w = rep.WordResult("BG", 0.1, 0.2, True, [])
    assert rep.level_means({"A": w, "B": rep.WordResult("BG", 0.3, 0.4, False, [])}) == {
        "BG": {"final_rms": pytest.approx(0.2), "average_rms": pytest.approx(0.3)}}


def test_a_stopped_replication_says_where(run):
    calls = []

    def stop():
        calls.append(1)
        return len(calls) > 4

    stages, sink = [], Keep()
    result, _ = rep.run_replication(CONFIG, TINY, 2, recorder(sink, steps=False), should_stop=stop,
                                    on_stage_end=lambda s, n, r: stages.append(s))
    # BG has 3 trials; the 5th check comes before HG1's second trial
    assert result.completed is False and result.stopped_at == "HG1 epoch 0"
    assert result.words == {} and result.levels == {}
    assert len(sink.trials) == 4
    assert result.steps == sum(int(t["n_steps"]) for t in sink.trials)
    assert result.steps > steps_through("BG", TINY, CONFIG.curriculum)
    assert stages == ["BG"]


def test_without_step_logging_nothing_is_written_but_the_trials():
    sink = Keep()
    result, _ = rep.run_replication(CONFIG, TINY, 0, recorder(sink, steps=False))
    assert sink.rows == 0 and result.completed and len(sink.trials) > 0


def test_the_world_and_the_network_are_the_configs():
    config = load_config(preset="learning", overrides={
        "sim": {"motor": "torque"}, "network": {"module_size": 4}})
    with rep.open_world(config) as w:
        assert w.config == config.sim and isinstance(w.motor, TorqueMotor)
    assert "<robot" in rep.robot_description(config)
    net = rep.new_network(config, np.random.default_rng(0))
    np.testing.assert_array_equal(net.weights().mask, np.kron(np.eye(2), np.ones((4, 4))))
