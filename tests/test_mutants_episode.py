"""One action, in process: what the episode loop logs, scores, keeps and says when it fails.

Written for the mutation run (bench/mutation.py, docs/TESTING.md).  A short action (20 steps)
of the tiny lexicon in a real world, with a sink that keeps every block and trial record, so a
mutant of learner/episode.py or learner/action.py is judged in well under a second by what the
records say against what the world and the network did; and the paths a learning run never
takes (an action that fails part-way, the actions `grounding talk` keeps) are taken here.
"""

import math

import numpy as np
import pytest
from episode_support import STEPS, TINY, config, ctx, python_loop, session

from grounding.config.experiment import load_config
from grounding.core.names import PHASES, STAGES
from grounding.learner.action import ActionScore
from grounding.learner.curriculum import Trial
from grounding.learner.episode import TrainingError
from grounding.learner.network import Network
from grounding.learner.replication import open_world
from grounding.sim import kernels as sim_kernels
from grounding.sim import world as world_module
from grounding.sim.perform import summarise
from grounding.sim.stepio import base as stepio_base
from grounding.sim.stepio.pyapi import PythonStepIO

STAGE = {name: i for i, name in enumerate(STAGES)}
PHASE = {name: i for i, name in enumerate(PHASES)}


@pytest.fixture(scope="module")
def world():
    with open_world(config()) as w:
        yield w


# ------------------------------------------------------------------ an imitation trial
def test_an_imitation_trial_logs_every_step_as_it_happened(world):
    s, sink = session(world, first_step=7)
    unit = TINY.words["CLOSE_LEFT_ARM"].unit
    before = s.net.weights()
    score = s.imitate(ctx(), 0.05)
    steps = sink.steps()
    assert len(steps) == STEPS and s.step == 7 + STEPS
    assert steps["step"].tolist() == list(range(7, 7 + STEPS))
    assert steps["trial_step"].tolist() == list(range(STEPS))
    assert set(steps["stage"]) == {STAGE["BG"]} and set(steps["epoch"]) == {2}
    assert set(steps["trial"]) == {1} and set(steps["word"]) == {unit}
    assert set(steps["phase"]) == {PHASE["imitate"]} and set(steps["cycle"]) == {0}
    assert np.all(steps["learning_rate"] == np.float32(0.05))
    # each step's time is the end of its physics step
    dt = int(round(s.config.sim.time_step * 1e9))
    np.testing.assert_array_equal(sink.times[0], (np.arange(7, 7 + STEPS) + 1) * dt)
    # the logged error is the teacher's target less the output, and the posture error the RMS
    # of the logged angles
    f64 = lambda a: a.astype(np.float64)  # noqa: E731
    np.testing.assert_allclose(f64(steps["error"]), f64(steps["target"]) - f64(steps["output"]),
                               atol=1e-6)
    diff = f64(steps["demonstrator_angles"]) - f64(steps["imitator_angles"])
    np.testing.assert_allclose(f64(steps["posture_error"]),
                               np.sqrt((diff ** 2).mean(axis=1)), atol=1e-6)
    # the first output and hidden activations are the untrained network's
    first_h, first_o = Network(before).forward(unit)
    np.testing.assert_allclose(steps["output"][0], first_o, atol=1e-6)
    np.testing.assert_allclose(steps["hidden"][0], first_h, atol=1e-6)
    # it learned: the weights moved
    assert not np.array_equal(s.net.weights().w_in, before.w_in)
    # the trial record
    (row,) = sink.trials
    assert row["stage"] == STAGE["BG"] and row["epoch"] == 2 and row["trial"] == 1
    assert row["word"] == unit and row["phase"] == PHASE["imitate"]
    assert row["first_step"] == 7 and row["n_steps"] == STEPS
    assert sink.trial_times == [(7 + STEPS) * dt]
    assert row["final_posture_error"] == pytest.approx(score.final)
    assert row["average_posture_error"] == pytest.approx(score.average)
    # the score: final and average posture error, and the joints' errors at the last step
    pe = f64(steps["posture_error"])
    assert score.final == pytest.approx(pe[-1], abs=1e-6)
    assert score.average == pytest.approx(pe.mean(), abs=1e-6)
    np.testing.assert_allclose(score.final_joint_errors, diff[-1], atol=1e-6)


def test_the_poses_are_logged_for_both_robots(world):
    s, sink = session(world)
    s.imitate(ctx(word="MOVE_FORWARD"), 0.05)
    steps = sink.steps()
    for name in ("demonstrator_base_pose", "imitator_base_pose", "demonstrator_object_pose",
                 "imitator_object_pose"):
        poses = steps[name].astype(np.float64)
        assert np.all(np.isfinite(poses)), name
        np.testing.assert_allclose(np.linalg.norm(poses[:, 3:], axis=1), 1.0, atol=1e-5)
    # the imitator's base is where the world says it is after the last step
    np.testing.assert_allclose(steps["imitator_base_pose"][-1],
                               world.pose_tuple(world.robots[1]), atol=1e-5)
    # the demonstrator's, as replayed, is its recording's
    rec = s.last_demonstration
    np.testing.assert_allclose(steps["demonstrator_base_pose"], np.array(rec.base), atol=1e-5)
    np.testing.assert_allclose(steps["demonstrator_angles"], np.array(rec.angles), atol=1e-6)


def test_without_step_logging_nothing_is_written_but_the_trial(world):
    s, sink = session(world, log_steps=False, first_step=3)
    s.imitate(ctx(), 0.05)
    assert sink.blocks == [] and len(sink.trials) == 1 and s.step == 3 + STEPS
    assert sink.trials[0]["first_step"] == 3


def test_a_test_trial_does_not_learn_and_logs_no_target(world):
    s, sink = session(world)
    before = s.net.weights()
    s.trial(Trial("TEST", 0, 4, "GRAB", "test"), 0.05)
    steps = sink.steps()
    assert np.all(np.isnan(steps["target"])) and np.all(steps["learning_rate"] == 0)
    assert set(steps["phase"]) == {PHASE["test"]}
    after = s.net.weights()
    for g in ("w_in", "b_hidden", "w_out", "b_out"):
        assert np.array_equal(getattr(after, g), getattr(before, g)), g
    # the demonstrator performs the word the test names
    assert set(steps["word"]) == {TINY.words["GRAB"].unit}


def test_imitation_at_lr_0_logs_its_targets_and_learns_nothing(world):
    s, sink = session(world)
    before = s.net.weights()
    s.imitate(ctx(), 0.0)
    steps = sink.steps()
    assert np.all(np.isfinite(steps["target"])) and np.all(steps["learning_rate"] == 0)
    assert np.array_equal(s.net.weights().w_in, before.w_in)


# ------------------------------------------------------------------ a transfer trial
@pytest.mark.parametrize("mode", ["merge", "sequential"])
def test_a_transfer_trial_recalls_then_trains_on_the_recalled_outputs(world, mode):
    cfg = load_config(preset="learning", overrides={"curriculum": {
        "steps_per_action": STEPS, "transfer": mode}})
    s, sink = session(world, cfg)
    grab, parts = TINY.words["GRAB"], ("CLOSE_LEFT_ARM", "CLOSE_RIGHT_ARM")
    recalled = {p: s.net.forward(TINY.words[p].unit) for p in parts}
    s.transfer(ctx("HG1", "GRAB"), 0.03)
    steps = sink.steps()
    cycles = 1 if mode == "merge" else 2
    assert len(steps) == STEPS * (2 + cycles)
    assert steps["trial_step"].tolist() == list(range(STEPS)) * (2 + cycles)
    (row,) = sink.trials
    assert row["phase"] == PHASE["transfer"] and row["n_steps"] == STEPS * (2 + cycles)
    assert row["word"] == grab.unit
    blocks = [steps[i * STEPS:(i + 1) * STEPS] for i in range(2 + cycles)]
    recalls = blocks[:2] if mode == "merge" else blocks[0::2]
    trains = blocks[2:] if mode == "merge" else blocks[1::2]
    for cycle, (block, part) in enumerate(zip(recalls, parts, strict=True)):
        assert set(block["phase"]) == {PHASE["recall"]}
        assert set(block["word"]) == {TINY.words[part].unit}
        assert set(block["cycle"]) == {cycle} and np.all(block["learning_rate"] == 0)
        assert np.all(np.isnan(block["target"])) and np.all(np.isnan(block["posture_error"]))
        h, o = recalled[part] if cycle == 0 or mode == "merge" else \
            (block["hidden"][0], block["output"][0])
        np.testing.assert_allclose(block["output"], np.tile(o, (STEPS, 1)), atol=1e-6)
        np.testing.assert_allclose(block["hidden"], np.tile(h, (STEPS, 1)), atol=1e-6)
        # a recall does not move: the robots stand as after a reset
        assert np.all(np.isfinite(block["imitator_angles"]))
        np.testing.assert_array_equal(block["imitator_angles"], block["imitator_angles"][:1]
                                      .repeat(STEPS, 0))
    for cycle, block in enumerate(trains):
        assert set(block["phase"]) == {PHASE["transfer"]} and set(block["word"]) == {grab.unit}
        assert set(block["cycle"]) == {cycle if mode == "sequential" else 0}
        assert np.all(block["learning_rate"] == np.float32(0.03))
        if mode == "sequential":
            taught = np.isfinite(block["target"])  # NaN: the other cycle's outputs
            np.testing.assert_array_equal(block["target"][taught], recalls[cycle]["output"][:1]
                                          .repeat(STEPS, 0)[taught])
    if mode == "merge":
        left, right = (recalled[p][1] for p in parts)
        pick = np.where(np.abs(left) >= np.abs(right), left, right)
        np.testing.assert_allclose(trains[0]["target"], np.tile(pick, (STEPS, 1)), atol=1e-6)


def test_a_recall_logs_both_robots_at_rest(world):
    """A recall does not move: its rows hold each robot's angles and poses after a reset."""
    s, sink = session(world)
    s.transfer(ctx("HG1", "GRAB"), 0.03)
    recall = sink.steps()[:2 * STEPS]
    world.reset()
    rest, poses = (world.angles_list(0), world.angles_list(1)), world.poses()
    np.testing.assert_allclose(recall["demonstrator_angles"], np.tile(rest[0], (2 * STEPS, 1)),
                               atol=1e-6)
    np.testing.assert_allclose(recall["imitator_angles"], np.tile(rest[1], (2 * STEPS, 1)),
                               atol=1e-6)
    for name, pose in zip(("demonstrator_base_pose", "imitator_base_pose",
                           "demonstrator_object_pose", "imitator_object_pose"), poses,
                          strict=True):
        np.testing.assert_allclose(recall[name], np.tile(pose, (2 * STEPS, 1)), atol=1e-6)


def test_transfer_learns_what_transfer_learns_says(world):
    for learns in ("all", "word_input"):
        s, _ = session(world, transfer_learns=learns)
        before = s.net.weights()
        s.transfer(ctx("HG1", "GRAB"), 0.05)
        after = s.net.weights()
        grab = TINY.words["GRAB"].unit
        assert not np.array_equal(after.w_in[:, grab], before.w_in[:, grab])
        shared_moved = not np.array_equal(after.b_out, before.b_out)
        assert shared_moved == (learns == "all"), learns


def test_a_described_word_starts_from_its_definition_once(world):
    cfg = load_config(preset="learning", overrides={"curriculum": {
        "steps_per_action": STEPS, "new_word_start": "defining_words"}})
    s, _ = session(world, cfg)
    assert s.unstarted == {"GRAB", "CARRY"}
    s.transfer(ctx("HG1", "GRAB"), 0.0)
    assert s.unstarted == {"CARRY"}
    net = s.net
    grab, left, right = (TINY.words[n].unit for n in ("GRAB", "CLOSE_LEFT_ARM",
                                                      "CLOSE_RIGHT_ARM"))
    for _, hidden in net.modules():
        col = net.w_in_t[grab, hidden]
        assert np.array_equal(col, net.w_in_t[left, hidden]) or \
            np.array_equal(col, net.w_in_t[right, hidden])
    none, _ = session(world, cfg, start_words=set())
    assert none.unstarted == set()
    plain, _ = session(world)
    assert plain.unstarted == set()


# ------------------------------------------------------------------ what talk keeps
@pytest.mark.parametrize("replay", [True, False])
def test_kept_actions_are_what_both_robots_did(world, replay):
    cfg = config(demonstrator_replay=replay)
    with open_world(cfg) as w:
        s, sink = session(w, cfg, keep_actions=True)
        s.imitate(ctx(word="MOVE_FORWARD"), 0.05)
        steps = sink.steps()
        imi, demo = s.last_imitation, s.last_demonstration
        np.testing.assert_allclose(np.array(imi.angles), steps["imitator_angles"], atol=1e-6)
        np.testing.assert_allclose(np.array(imi.base), steps["imitator_base_pose"], atol=1e-6)
        np.testing.assert_allclose(np.array(imi.object), steps["imitator_object_pose"],
                                   atol=1e-6)
        np.testing.assert_allclose(np.array(demo.angles), steps["demonstrator_angles"],
                                   atol=1e-6)
        np.testing.assert_allclose(np.array(demo.base), steps["demonstrator_base_pose"],
                                   atol=1e-6)
        np.testing.assert_allclose(imi.start, steps["imitator_angles"][0] * 0 + imi.start)
        # where each robot and its object stood before the action: as after a reset
        w.reset()
        rest = w.poses()
        assert imi.base_start == rest[1] and imi.object_start == rest[3]
        assert demo.base_start == rest[0] and demo.object_start == rest[2]
        np.testing.assert_allclose(imi.start, w.angles_list(1), atol=1e-9)
        np.testing.assert_allclose(demo.start, w.angles_list(0), atol=1e-9)
        for rec in (imi, demo):
            assert set(rec.forearms_touch_object) == {"left", "right"}
            assert all(isinstance(v, bool) for v in rec.forearms_touch_object.values())
        assert s.summary(1) == summarise(imi) and s.summary(0) == summarise(demo)
        assert s.summary(0).base_forward_m > 0.01  # MOVE_FORWARD moves the demonstrator


def test_grab_kept_says_both_forearms_touch_the_box():
    cfg = load_config(preset="learning", overrides={"sim": {"demonstrator_replay": False}})
    with open_world(cfg) as w:
        s, _ = session(w, cfg, keep_actions=True)
        s.imitate(ctx(word="GRAB"), 0.05)
        assert s.last_demonstration.forearms_touch_object == {"left": True, "right": True}
        assert s.last_imitation.forearms_touch_object == {
            side: w.contact(1, f"forearm_{side}") for side in ("left", "right")}


def test_without_keep_actions_nothing_is_kept(world):
    s, _ = session(world)
    s.imitate(ctx(), 0.05)
    assert s.last_imitation is None


# ------------------------------------------------------------------ an action that fails
def test_a_nan_from_the_physics_is_named_and_the_steps_before_it_are_logged(world, monkeypatch):
    _nan_physics_at(monkeypatch, 6)
    s, sink = session(world)
    with pytest.raises(TrainingError, match="physics"):
        s.imitate(ctx(), 0.05)
    steps = sink.steps()
    # the sixth physics step reads back NaN; its NaN target makes NaN weights, so the seventh
    # step's command is refused: both are kept, their angles NaN as the world gave them
    assert len(steps) == 7 and s.step == 7 and sink.trials == []
    assert np.all(np.isfinite(steps["imitator_angles"][:5]))
    assert np.all(np.isnan(steps["imitator_angles"][5:]))
    assert np.all(np.isnan(steps["posture_error"][5:]))
    assert np.all(np.isfinite(steps["posture_error"][:5]))


def test_a_nan_weight_is_named_and_the_steps_before_it_are_logged(world, monkeypatch):
    clean_s, clean_sink = session(world)
    clean_s.imitate(ctx(), 0.05)
    clean = clean_sink.steps()
    _poison_at(monkeypatch, 8)
    s, sink = session(world)
    with pytest.raises(TrainingError, match="weight became NaN"):
        s.imitate(ctx(), 0.05)
    steps = sink.steps()
    assert len(steps) == 9 and sink.trials == []
    # the last logged row is the world's readout after step 8, as in the clean action
    np.testing.assert_array_equal(steps["imitator_angles"], clean["imitator_angles"][:9])
    np.testing.assert_array_equal(steps["posture_error"], clean["posture_error"][:9])


def test_success_is_judged_per_joint_not_on_the_rms():
    assert ActionScore(0.05, 0.05, [0.09] * 8).success(0.1)
    assert not ActionScore(0.01, 0.01, [0.0] * 7 + [0.11]).success(0.1)
    assert ActionScore(0.0, 0.0, [0.1] * 8).success(0.1)
    assert ActionScore(0.0, 0.0, [-0.1] * 8).success(0.1)


def fail_at_physics_step(monkeypatch, n: int) -> None:
    """pybullet failing at the ``n``-th physics step of every action from now on."""
    physics = PythonStepIO.physics

    def failing(self, t, *args):
        if t + 1 == n:
            raise RuntimeError("physics server lost")
        physics(self, t, *args)

    monkeypatch.setattr(PythonStepIO, "physics", failing)
    python_loop(monkeypatch)


def test_an_action_whose_physics_fails_keeps_the_steps_before_it(world, monkeypatch):
    """An error in a step's I/O (pybullet failing before the 8th physics step) is raised as
    it is, and the 7 steps done are logged as the clean action logs them."""
    clean_s, clean_sink = session(world)
    clean_s.imitate(ctx(), 0.05)
    clean = clean_sink.steps()
    fail_at_physics_step(monkeypatch, 8)
    s, sink = session(world)
    with pytest.raises(RuntimeError, match="physics server lost"):
        s.imitate(ctx(), 0.05)
    steps = sink.steps()
    assert len(steps) == 7 and s.step == 7 and sink.trials == []
    for name in ("imitator_angles", "posture_error", "output", "target", "step",
                 "imitator_base_pose", "learning_rate"):
        np.testing.assert_array_equal(steps[name], clean[name][:7], err_msg=name)
    assert np.all(steps["learning_rate"] == np.float32(0.05))


def test_a_failed_test_action_keeps_its_steps_at_rate_0(world, monkeypatch):
    """The same failure in a test action: its kept steps say it learned nothing."""
    fail_at_physics_step(monkeypatch, 8)
    s, sink = session(world)
    with pytest.raises(RuntimeError, match="physics server lost"):
        s.test(ctx("TEST", "GRAB"))
    steps = sink.steps()
    assert len(steps) == 7 and np.all(steps["learning_rate"] == 0)
    assert np.all(np.isnan(steps["target"]))


@pytest.mark.parametrize("step,which", [(7, 1), (7, 2), (7, 3), (7, 4), (1, 1)])
def test_a_live_action_that_fails_after_a_step_keeps_its_steps(monkeypatch, step, which):
    """Cut off at any of a step's pose readings (the demonstrator's, its object's, the
    imitator's, its object's), the original error is raised and the steps whose physics ran
    are logged, the last one's readings as unknown, and its imitator angles as they are."""
    cfg = config(demonstrator_replay=False)
    with open_world(cfg) as w:
        real = world_module.World.pose_tuple
        calls = [0]

        def failing(self, body):
            calls[0] += 1
            if calls[0] == 4 * (step - 1) + which:
                raise RuntimeError("physics server lost")
            return real(self, body)

        monkeypatch.setattr(world_module.World, "pose_tuple", failing)
        s, sink = session(w, cfg)
        with pytest.raises(RuntimeError, match="physics server lost"):
            s.imitate(ctx(), 0.05)
        monkeypatch.setattr(world_module.World, "pose_tuple", real)
        where = w.angles(1)  # the imitator where the cut-off step's physics left it
    steps = sink.steps()
    last = step - 1
    assert np.array_equal(steps["imitator_angles"][last], where.astype(np.float32))  # as logged
    assert len(steps) == step
    for field in ("demonstrator_angles", "demonstrator_base_pose", "demonstrator_object_pose",
                  "imitator_base_pose", "imitator_object_pose"):
        assert np.isfinite(steps[field][:last]).all(), field
        assert np.isnan(steps[field][last]).all(), field
    for field in ("imitator_angles", "output", "target", "hidden"):
        assert np.isfinite(steps[field]).all(), field
    assert np.isnan(steps["posture_error"][last])


# ------------------------------------------------------------------ more of one session
def test_each_word_replays_its_own_recording_in_one_session(world):
    from grounding.sim.perform import record
    from grounding.sim.programs import program_for

    s, sink = session(world)
    s.imitate(ctx(word="CLOSE_LEFT_ARM"), 0.05)
    s.imitate(ctx(word="MOVE_FORWARD"), 0.05)
    s.imitate(ctx(word="CLOSE_LEFT_ARM"), 0.05)
    blocks = sink.blocks
    for block, word in zip(blocks, ("CLOSE_LEFT_ARM", "MOVE_FORWARD", "CLOSE_LEFT_ARM"),
                           strict=True):
        rec = record(world, 0, program_for(world, [word], STEPS))
        np.testing.assert_allclose(block["demonstrator_angles"], np.array(rec.angles),
                                   atol=1e-6)
        np.testing.assert_allclose(block["demonstrator_base_pose"], np.array(rec.base),
                                   atol=1e-6)
    assert blocks[1]["step"][0] == STEPS and blocks[2]["step"][0] == 2 * STEPS


def test_the_first_target_is_the_rule_from_both_robots_at_rest(world):
    s, sink = session(world)
    unit = TINY.words["CLOSE_LEFT_ARM"].unit
    _, o = s.net.forward(unit)
    s.imitate(ctx(), 0.05)
    # the robots start in the same posture, so the first target is the first output (clamped)
    np.testing.assert_allclose(sink.steps()["target"][0], np.clip(o, -1, 1), atol=1e-6)


def test_a_nan_weight_before_the_first_step_logs_nothing(world):
    for replay in (True, False):
        cfg = config(demonstrator_replay=replay)
        s, sink = session(world, cfg)
        s.net.b_o[0] = math.nan
        with pytest.raises(TrainingError, match="weight became NaN"):
            s.imitate(ctx(), 0.05)
        assert sink.blocks == [] and s.step == 0, replay


def _poison_at(monkeypatch, step_index):
    """A NaN output bias from step ``step_index`` on (a patch of the Python loop's step)."""
    python_loop(monkeypatch)
    between = stepio_base.between

    def poisoned(t, controller, *rest):
        ok = between(t, controller, *rest)
        if t == step_index:
            controller.b_o[0] = math.nan
        return ok

    monkeypatch.setattr(stepio_base, "between", poisoned)


def test_a_live_action_with_a_nan_weight_keeps_the_steps_before_it(monkeypatch):
    cfg = config(demonstrator_replay=False)
    with open_world(cfg) as w:
        clean_s, clean_sink = session(w, cfg)
        clean_s.imitate(ctx(), 0.05)
        clean = clean_sink.steps()
        _poison_at(monkeypatch, 8)
        s, sink = session(w, cfg)
        with pytest.raises(TrainingError, match="weight became NaN.*stage BG, epoch 2"):
            s.imitate(ctx(), 0.05)
    steps = sink.steps()
    assert len(steps) == 9 and s.step == 9 and sink.trials == []
    for name in ("imitator_angles", "demonstrator_angles", "posture_error",
                 "demonstrator_base_pose", "imitator_base_pose", "demonstrator_object_pose"):
        np.testing.assert_array_equal(steps[name], clean[name][:9], err_msg=name)


def test_a_weight_that_becomes_nan_at_the_last_step_is_named_by_its_trial(world, monkeypatch):
    _poison_at(monkeypatch, STEPS - 1)
    s, sink = session(world)
    with pytest.raises(TrainingError, match="weight became NaN in stage BG, epoch 2"):
        s.imitate(ctx(), 0.05)
    assert len(sink.steps()) == STEPS and len(sink.trials) == 1  # the action itself was whole
    s2, _ = session(world)
    with pytest.raises(TrainingError, match="stage HG1, epoch 2, while learning GRAB"):
        s2.transfer(ctx("HG1", "GRAB"), 0.05)


def _nan_physics_at(monkeypatch, calls_from, calls_to=10**9):
    """The imitator's joints read back as NaN from the ``calls_from``-th physics step of the
    session on, to the ``calls_to``-th."""
    physics = PythonStepIO.physics
    calls = [0]

    def unstable(self, *args):
        physics(self, *args)
        calls[0] += 1
        if calls_from <= calls[0] <= calls_to:
            self.world.motor_state[1][sim_kernels.CURRENT] = math.nan

    python_loop(monkeypatch)
    monkeypatch.setattr(PythonStepIO, "physics", unstable)


def test_the_physics_error_names_the_step_it_happened_at(world, monkeypatch):
    _nan_physics_at(monkeypatch, 6)
    s, _ = session(world)
    with pytest.raises(TrainingError, match="angle at step 5 of the action in stage BG, "
                                            "epoch 2, while performing CLOSE_LEFT_ARM"):
        s.imitate(ctx(), 0.05)


def test_one_bad_readout_at_the_first_step_is_named_as_physics(world, monkeypatch):
    _nan_physics_at(monkeypatch, 1, 1)
    s, _ = session(world)
    with pytest.raises(TrainingError, match="physics gave a non-finite joint angle at step 0"):
        s.imitate(ctx(), 0.05)


def test_a_bad_readout_at_the_last_step_is_named_as_physics(world, monkeypatch):
    _nan_physics_at(monkeypatch, STEPS, STEPS)
    s, sink = session(world)
    with pytest.raises(TrainingError, match=f"step {STEPS - 1} of the action in stage BG"):
        s.imitate(ctx(), 0.05)
    assert len(sink.steps()) == STEPS and sink.trials == []


def test_a_trial_is_run_as_its_kind_says(world):
    s, sink = session(world)
    for kind, word, stage in (("imitate", "MOVE_FORWARD", "BG"), ("transfer", "GRAB", "HG1"),
                              ("test", "GRAB", "TEST")):
        s.trial(Trial(stage, 1, 0, word, kind), 0.05)
    phases = [int(t["phase"]) for t in sink.trials]
    assert phases == [PHASE["imitate"], PHASE["transfer"], PHASE["test"]]
    lrs = [np.unique(b["learning_rate"]).tolist() for b in sink.blocks]
    assert lrs[0] == [np.float32(0.05)] and lrs[-1] == [0.0]


def test_sequential_transfer_on_the_words_column_alone(world):
    cfg = load_config(preset="learning", overrides={"curriculum": {
        "steps_per_action": STEPS, "transfer": "sequential"}})
    s, _ = session(world, cfg, transfer_learns="word_input")
    before = s.net.weights()
    s.transfer(ctx("HG1", "GRAB"), 0.05)
    after = s.net.weights()
    assert np.array_equal(after.b_out, before.b_out)
    assert np.array_equal(after.w_out, before.w_out)
    grab = TINY.words["GRAB"].unit
    assert not np.array_equal(after.w_in[:, grab], before.w_in[:, grab])


def test_a_replayed_demonstration_kept_is_its_recording(world):
    s, _ = session(world, keep_actions=True)
    s.imitate(ctx(word="MOVE_FORWARD"), 0.05)
    from grounding.sim.perform import record
    from grounding.sim.programs import program_for

    rec = record(world, 0, program_for(world, ["MOVE_FORWARD"], STEPS))
    assert s.last_demonstration == rec


@pytest.mark.parametrize("motor,word,steps", [("servo", "GRAB", STEPS),
                                              ("torque", "GRAB", STEPS),
                                              ("torque", "CLOSE_LEFT_ARM", 100)])
def test_a_live_demonstrator_performs_its_program(motor, word, steps):
    """Performing live beside the imitator, the demonstrator does what its recording (made
    alone) does, within the solver's reordering of contacts (docs: sim/perform.py).  (A
    100-step force program changes every output at every step of its push: a command not
    sent is a torque not applied.)"""
    from grounding.sim.perform import record
    from grounding.sim.programs import program_for

    cfg = load_config(preset="learning", overrides={
        "curriculum": {"steps_per_action": steps},
        "sim": {"demonstrator_replay": False, "motor": motor}})
    with open_world(cfg) as w:
        s, sink = session(w, cfg)
        s.imitate(ctx(word=word), 0.05)
        rec = record(w, 0, program_for(w, TINY.basic_parts(word), steps))
    steps = sink.steps()
    np.testing.assert_allclose(steps["demonstrator_angles"], np.array(rec.angles), atol=0.05)
    np.testing.assert_allclose(steps["demonstrator_base_pose"], np.array(rec.base), atol=0.01)
    np.testing.assert_allclose(steps["demonstrator_object_pose"], np.array(rec.object),
                               atol=0.01)
    assert np.abs(np.array(rec.angles)[-1, :4] - np.array(rec.start)[:4]).max() > 0.2
