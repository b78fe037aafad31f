"""The operator logic behind `grounding talk`, without a terminal (learner/operator.py)."""

import json

import numpy as np
import pytest

from grounding.learner.checkpoint import Checkpoint
from grounding.learner.curriculum import steps_through, taught_through
from grounding.learner.episode import TrainingError
from grounding.learner.lexicon import LexiconError
from grounding.logging.reader import read_log
from grounding.logging.schema import STAGE_CODE
from grounding.sim.perform import perform
from grounding.sim.world import World
from grounding.talk.operator import Operator, OperatorError, find_checkpoint


def _state(op: Operator):
    w = op.network.weights()
    return (b"".join(getattr(w, f).tobytes() for f in ("w_in", "b_hidden", "w_out", "b_out")),
            op.lexicon.to_toml(), json.dumps(op.rng.bit_generator.state), sorted(op.taught))


def test_the_session_goes_on_from_the_checkpoint_step_and_knows_what_was_taught(run):
    rep = json.loads((run / "rep-000.json").read_text())
    with Operator.open(run) as op:
        assert op.checkpoint.stage == "TEST"  # the last stage by default
        assert op.step == rep["steps"] == steps_through("TEST", op.lexicon, op.config.curriculum)
        assert op.taught == set(op.lexicon.words)
    with Operator.open(run, stage="BG") as op:
        assert op.taught == {w.name for w in op.lexicon.words.values() if w.level == 0}
        assert taught_through("HG1", op.lexicon, op.config.curriculum) == {
            w.name for w in op.lexicon.words.values() if w.level <= 1}


def test_a_command_is_performed_beside_the_demonstrator_and_measured(run):
    with Operator.open(run, log=False) as op:
        p = op.command("pull")
        program = op.session.program("PULL")
        assert p.word == "PULL" and p.level == "HG2" and p.taught
        # the demonstrator's part is what sim/perform.py measures of its program alone
        with World(op.config.sim) as world:
            alone = perform(world, 0, program)
        for joint, angle in alone.final_angles.items():
            assert p.demonstrator.final_angles[joint] == pytest.approx(angle, abs=1e-4)
        assert p.demonstrator.base_forward_m == pytest.approx(alone.base_forward_m, abs=1e-4)
        moved = {k for k, v in alone.angle_change.items() if abs(v) > 0.05}
        assert set(p.demonstrator.moved) == moved
        assert "left_wheels" in moved and p.demonstrator.base_forward_m < -0.01  # backward
        # the posture errors are the imitator's against the demonstrator's
        errors = [p.demonstrator.final_angles[k] - p.imitator.final_angles[k]
                  for k in p.final_joint_errors]
        assert np.allclose(errors, list(p.final_joint_errors.values()), atol=1e-5)
        assert p.final_rms == pytest.approx(np.sqrt(np.mean(np.square(errors))), abs=1e-5)
        assert p.success == all(abs(e) <= op.tolerance for e in errors)


@pytest.mark.parametrize("learns, per_epoch", [("word_input", 1), ("all", 17)])
def test_a_description_teaches_the_word_logged_as_training_is(run, learns, per_epoch):
    """An epoch is the new word's trial alone under word_input (the default), and every
    taught word's trial (rehearsal) under the paper's rule."""
    with Operator.open(run, epochs=2, talk={"transfer_learns": learns}) as op:
        first = op.step
        op.command("GRAB")
        seen = []
        t = op.describe(op.parse("WAVE [is] LIFT_LEFT_ARM [and] MOVE_BACKWARD"),
                        progress=lambda done, total: seen.append((done, total)))
        assert seen == [(0, 2), (1, 2), (2, 2)]
        assert (t.word.name, t.word.level, t.word.unit, t.stage) == ("WAVE", 1, 16, "HG1")
        assert t.epochs_done == 2 and t.trials == 2 * per_epoch and not t.stopped
        assert t.learns == learns and t.rehearsed == (learns == "all")
        assert [p.word for p in t.before] == [p.word for p in t.retained]
        assert len(t.retained) == 16 and t.result.word == "WAVE"
        assert set(t.forgotten) <= {p.word for p in t.before if p.success}
        later = op.describe(op.parse("HELLO is WAVE and GRAB"), epochs=1)  # usable at once
        assert (later.word.level, later.stage) == (2, "HG2")
        paths = op.log_paths
        end = op.step
    assert [p.name for p in paths] == ["talk-000.mcap", "talk-001.mcap", "talk-002.mcap"]
    logs = [read_log(p) for p in paths]
    assert all(log.complete for log in logs)
    steps = np.concatenate([log.steps["step"] for log in logs])
    assert steps[0] == first and steps[-1] == end - 1
    assert np.array_equal(steps, np.arange(first, end))  # one counter through the session
    times = np.concatenate([log.step_log_time_ns for log in logs])
    assert np.all(np.diff(times.astype(np.int64)) > 0)
    # every log's head names every word it holds; the new word from the file it appears in
    assert "WAVE" not in logs[0].words and logs[1].words[16] == "WAVE"
    assert logs[2].words[17] == "HELLO"
    for log in logs:
        assert set(np.unique(log.steps["word"])) <= {i for i, w in enumerate(log.words) if w}
        assert log.metadata["talk"]["session"] == "talk-000.mcap"
        assert "[curriculum]" in log.metadata["config"]["toml"]
        assert log.metadata["run"]["replication"] == "0"
    assert [log.metadata["talk"]["part"] for log in logs] == ["0", "1", "2"]
    assert set(np.unique(logs[0].steps["stage"])) == {STAGE_CODE["TEST"]}
    assert set(np.unique(logs[1].steps["stage"])) == {STAGE_CODE["HG1"], STAGE_CODE["TEST"]}
    assert STAGE_CODE["HG2"] in logs[2].steps["stage"]
    wave = logs[1].trials[logs[1].trials["word"] == 16]
    assert len(wave) == 2 + 1  # two transfer trials and the test
    grab = logs[1].trials[logs[1].trials["word"] == 8]
    rehearsals = 2 if learns == "all" else 0
    assert len(grab) == 1 + rehearsals + 1  # tested before, rehearsed, tested after
    assert logs[1].metadata["talk"]["transfer_learns"] == learns
    # another session never overwrites: it takes the next free number
    with Operator.open(run) as op:
        assert op.log_paths[0].name == "talk-003.mcap"


BAD = [
    ("", "empty line"),
    ("GRB", "unknown word GRB; did you mean GRAB"),
    ("GRAB CARRY", "has 2 words"),
    ("GRAB and", "filler word stands where a word should"),
    ("is WAVE ARMS_UP and MOVE_FORWARD", "misplaced filler"),
    ("WAVE is ARMS_UPP and MOVE_FORWARD", "unknown word ARMS_UPP; did you mean ARMS_UP"),
    ("WAVE is WAVE and MOVE_FORWARD", "cannot be defined from itself"),
    ("GRAB is OPEN_LEFT_ARM and OPEN_RIGHT_ARM", "GRAB is already defined"),
    ("WAVE is GRAB and GRAB", "two different words"),
]


@pytest.mark.parametrize("line, message", BAD)
def test_bad_input_is_one_message_and_changes_nothing(run, line, message):
    with Operator.open(run, epochs=1) as op:
        before, step, logs = _state(op), op.step, op.log_paths
        with pytest.raises(LexiconError, match=message) as e:
            utterance = op.parse(line)
            op.describe(utterance) if hasattr(utterance, "parts") else op.command(utterance.word)
        assert "\n" not in str(e.value)
        assert _state(op) == before and op.step == step and op.log_paths == logs
        assert op.command("GRAB").word == "GRAB"  # the session goes on


def test_a_full_lexicon_is_refused_and_the_words_so_far_kept(run):
    with Operator.open(run, epochs=0, log=False) as op:
        for i in range(op.free_units):
            op.describe(op.parse(f"W{i} is GRAB and MOVE_FORWARD"))
        assert op.free_units == 0 and len(op.lexicon.words) == 26
        before = _state(op)
        with pytest.raises(LexiconError, match="lexicon is full: all 26 input units"):
            op.describe(op.parse("ONE_MORE is GRAB and MOVE_FORWARD"))
        assert _state(op) == before
        assert op.command("W9").word == "W9"


@pytest.mark.parametrize("learns", ["word_input", "all"])
def test_a_failed_teaching_is_undone(run, monkeypatch, learns):
    """Weights, words and the generator (which a rehearsing teaching has drawn from)."""
    with Operator.open(run, epochs=2, talk={"transfer_learns": learns}) as op:
        before = _state(op)
        calls = []

        def broken(ctx, lr):
            calls.append(ctx.word)
            if len(calls) > 1:  # after one transfer has changed the weights
                raise TrainingError(f"a weight became NaN while learning {ctx.word}")
            return original(ctx, lr)

        original = op.session.transfer
        monkeypatch.setattr(op.session, "transfer", broken)
        with pytest.raises(TrainingError):
            op.describe(op.parse("WAVE is LIFT_LEFT_ARM and MOVE_BACKWARD"))
        assert _state(op) == before and "WAVE" not in op.lexicon.words
        # a new session object: the same word may now be described differently
        t = op.describe(op.parse("WAVE is OPEN_LEFT_ARM and MOVE_FORWARD"), epochs=0)
        assert t.word.parts == ("OPEN_LEFT_ARM", "MOVE_FORWARD")
        assert op.session.program("WAVE")[:, -1].max() > 0  # forward, not the old backward


def test_stop_ends_teaching_after_the_current_trial_and_keeps_it(run):
    """Mid-epoch: under the paper's rule an epoch holds every taught word's trial."""
    with Operator.open(run, epochs=3, log=False, talk={"transfer_learns": "all"}) as op:
        asked = []
        t = op.describe(op.parse("WAVE is LIFT_LEFT_ARM and MOVE_BACKWARD"),
                        should_stop=lambda: asked.append(1) or len(asked) > 20)
        assert t.stopped and t.epochs_done == 1 and t.trials == 20
        assert op.is_taught("WAVE")
        more = op.teach("WAVE", 1)
        assert more.epochs_done == 1 and not more.stopped


def test_a_bg_checkpoint_knows_only_the_basic_words(run):
    with Operator.open(run, stage="BG", epochs=1) as op:
        with pytest.raises(LexiconError, match="GRAB has not been taught .* teach it first: "
                                               "GRAB is CLOSE_LEFT_ARM and CLOSE_RIGHT_ARM"):
            op.describe(op.parse("CARRY is GRAB and MOVE_FORWARD"))
        with pytest.raises(LexiconError, match="GRAB is in this run's lexicon as "
                                               "CLOSE_LEFT_ARM and CLOSE_RIGHT_ARM"):
            op.describe(op.parse("GRAB is OPEN_LEFT_ARM and OPEN_RIGHT_ARM"))
        assert not op.command("GRAB").taught  # performed, and said to be untaught
        logs = op.log_paths
        t = op.describe(op.parse("GRAB is CLOSE_RIGHT_ARM and CLOSE_LEFT_ARM"))  # as in the run
        assert t.word.unit == 8 and op.is_taught("GRAB")
        assert op.log_paths == logs  # no new word, so the same log
        assert len(t.retained) == len(t.before) == 8  # only what it knows is performed
        op.describe(op.parse("CARRY is GRAB and MOVE_FORWARD"))


def test_save_then_talk_again_from_the_saved_checkpoint(run, tmp_path):
    with Operator.open(run, stage="HG1", epochs=1) as op:
        op.describe(op.parse("WAVE is LIFT_LEFT_ARM and MOVE_BACKWARD"))
        with pytest.raises(OperatorError, match="its folder .*saved does not exist"):
            op.save(tmp_path / "saved" / "wave")  # a folder is never made for it
        (tmp_path / "saved").mkdir()
        path = op.save(tmp_path / "saved" / "wave")
        step, state = op.step, _state(op)
        with pytest.raises(OperatorError, match="cannot write"):
            op.save("/proc/no/such/place.npz")
    assert path.name == "wave.npz"
    cp = Checkpoint.load(path)
    assert cp.stage == "TALK" and cp.step == step and "WAVE" in cp.taught
    assert "CARRY" not in cp.taught  # an HG1 checkpoint was never taught the HG2 words
    with Operator.open(path) as again:
        assert _state(again) == state and again.step == step
        assert again.log_paths[0].parent == path.parent  # logs beside the checkpoint
        assert again.command("WAVE").taught


def test_where_a_talk_starts_is_checked(run, tmp_path):
    with pytest.raises(OperatorError, match="no such run folder"):
        find_checkpoint(tmp_path / "nothing")
    with pytest.raises(OperatorError, match="no checkpoints of replication 3"):
        find_checkpoint(run, 3)
    (run / "checkpoints" / "rep-000-HG2.npz").unlink()
    with pytest.raises(OperatorError, match="no checkpoint of replication 0 at stage HG2 "
                                            r"\(it has BG, HG1, TEST\)"):
        find_checkpoint(run, 0, "hg2")
    with pytest.raises(OperatorError, match="unknown stage XX"):
        find_checkpoint(run, 0, "XX")
