"""What `grounding talk` answers (talk/conversation.py), from records whose every number is set
by hand, and the operator's bookkeeping on a small untrained imitator made in this process
(8-step actions: a command in milliseconds, so these run in the mutation run too).

The texts are the prompt's replies: a word performed (its errors, its verdict from the joint
rule, what each robot moved), a word taught (epochs, trials, what became of the other words),
the test table, the lexicon.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from grounding.config.experiment import load_config, to_toml
from grounding.core.names import Word
from grounding.learner.checkpoint import Checkpoint
from grounding.learner.lexicon import Lexicon
from grounding.learner.network import Network
from grounding.sim.perform import ActionSummary
from grounding.talk import conversation as c
from grounding.talk.operator import Operator, OperatorError
from grounding.talk.results import Performance, Teaching
from grounding.talk.teaching import epoch_words, teaching_stage

JOINTS = ["left_shoulder", "left_elbow", "right_shoulder", "right_elbow", "left_lift",
          "right_lift", "left_wheels", "right_wheels"]


def _moved(**change) -> ActionSummary:
    angles = dict.fromkeys(JOINTS, 0.0) | change
    return ActionSummary(final_angles=angles, angle_change=angles, max_base_tilt_deg=0.0,
                         base_forward_m=0.0125, object_forward_m=-0.5,
                         forearms_touch_object={"left": True, "right": False})


def _perf(word="GRAB", errors=None, success=None, taught=True, final=0.0421, average=0.0612):
    errors = errors if errors is not None else dict.fromkeys(JOINTS, 0.01)
    ok = all(abs(e) <= 0.1 for e in errors.values()) if success is None else success
    return Performance(word=word, level="HG1", final_rms=final, average_rms=average,
                       success=ok, taught=taught, final_joint_errors=errors,
                       imitator=_moved(left_shoulder=-0.31), demonstrator=_moved())


# ------------------------------------------------------------------ a word performed
def test_a_successful_performance_reads_its_errors_and_what_moved():
    text = c.performance_text(_perf(), 0.1)
    assert text == (
        "GRAB (HG1): final RMS 0.042 rad, average RMS 0.061 rad: success (every joint within "
        "0.1 rad of the demonstrator's)\n"
        "  imitator     left_shoulder -0.31; base +0.013 m, object -0.500 m; forearms on the "
        "object: left\n"
        "  demonstrator no joint moved; base +0.013 m, object -0.500 m; forearms on the object: "
        "left")


def test_a_failed_performance_names_every_joint_off_by_more_than_the_tolerance():
    errors = dict.fromkeys(JOINTS, 0.0) | {"left_elbow": 0.15, "right_wheels": -0.1001,
                                           "right_lift": 0.1}
    p = _perf(errors=errors)
    assert not p.success
    assert c.verdict(p, 0.1) == ("not reached: off by more than 0.1 rad at left_elbow +0.15 rad, "
                                 "right_wheels -0.10 rad")
    assert c.verdict(p, 0.2) == "not reached: off by more than 0.2 rad at "  # as the rule says
    untaught = c.performance_text(replace(p, taught=False), 0.1)
    assert untaught.startswith("GRAB (HG1) [never taught to this imitator: an untrained "
                               "response]: final RMS 0.042 rad")


def test_the_test_table_lists_each_word_and_counts_the_successes():
    rows = [_perf("GRAB"), _perf("PUSH_LEFT", final=1.23456, average=0.5, success=False)]
    assert c.test_table(rows, 0.1).splitlines() == [
        "word       level  final RMS  average RMS  success",
        "GRAB       HG1        0.042        0.061  yes",
        "PUSH_LEFT  HG1        1.235        0.500  no",
        "1/2 within 0.1 rad of the demonstrator at the last step"]
    assert c.test_table([_perf("AB")], 0.05).splitlines()[0] == (
        "word  level  final RMS  average RMS  success")


# ------------------------------------------------------------------ a word taught
WAVE = Word("WAVE", 16, 1, ("LIFT_LEFT_ARM", "MOVE_BACKWARD"))


def _teaching(**kw) -> Teaching:
    off = dict.fromkeys(JOINTS, 0.0) | {"left_lift": 0.3, "left_wheels": -0.2}
    base = dict(word=WAVE, stage="HG1", learns="word_input", epochs_asked=3, epochs_done=3,
                trials=3, seconds=1.25, cpu_seconds=1.0, stopped=False,
                result=replace(_perf("WAVE", errors=off), level="HG1"),
                before=[_perf("LIFT_LEFT_ARM", errors=dict.fromkeys(JOINTS, 0.0) | {
                    "left_lift": 0.25}), _perf("MOVE_BACKWARD"), _perf("GRAB", success=False)],
                retained=[_perf("LIFT_LEFT_ARM", errors=dict.fromkeys(JOINTS, 0.0) | {
                    "left_lift": 0.25}), _perf("MOVE_BACKWARD"), _perf("GRAB", success=False)])
    return Teaching(**(base | kw))


def test_a_teaching_reads_its_epochs_the_new_words_performance_and_the_others():
    lines = c.teaching_text(_teaching(), 0.1).splitlines()
    assert lines[0] == ("learned WAVE (HG1, input unit 16) = LIFT_LEFT_ARM and MOVE_BACKWARD: "
                        "3 epochs, 3 trials on WAVE's own input weights, 1.2 s")
    assert lines[1].startswith("WAVE (HG1): final RMS 0.042 rad")
    assert lines[4] == ("WAVE is still off; its defining words themselves, where it is off: "
                        "left_lift: LIFT_LEFT_ARM +0.25 rad, MOVE_BACKWARD +0.01 rad; "
                        "left_wheels: LIFT_LEFT_ARM +0.00 rad, MOVE_BACKWARD +0.01 rad (a "
                        "described word repeats their outputs); more epochs: :teach WAVE "
                        "[EPOCHS]")
    assert lines[5] == ("other words within 0.1 rad: 1/3 after, 1/3 before; none moved: the "
                        "teaching changed no weight another word uses (talk.transfer_learns = "
                        "word_input); off before the teaching too: LIFT_LEFT_ARM, GRAB")


def test_a_rehearsing_teaching_names_what_it_lost_and_a_stopped_one_its_epochs():
    lost = _teaching(learns="all", epochs_done=1, stopped=True, trials=1,
                     retained=[_perf("LIFT_LEFT_ARM", success=False),
                               _perf("MOVE_BACKWARD", success=False), _perf("GRAB")])
    assert lost.forgotten == ["MOVE_BACKWARD"] and lost.off_before == ["LIFT_LEFT_ARM"]
    lines = c.teaching_text(lost, 0.1, again=True).splitlines()
    assert lines[0] == ("taught WAVE (HG1, input unit 16) = LIFT_LEFT_ARM and MOVE_BACKWARD: "
                        "1 of 3 epochs (stopped), 1 trial with rehearsal of the other words, "
                        "1.2 s")
    assert lines[-1] == ("other words within 0.1 rad: 1/3 after, 1/3 before; lost for now: "
                         "MOVE_BACKWARD (rehearsed in every epoch but not back yet; more "
                         "epochs: :teach WAVE); off before the teaching too: LIFT_LEFT_ARM")


def test_a_teaching_of_0_epochs_says_none_was_asked_and_a_moved_word_is_named():
    moved = _teaching(epochs_asked=0, epochs_done=0, trials=0,
                      result=_perf("WAVE"),
                      retained=[_perf("LIFT_LEFT_ARM", final=0.5), _perf("MOVE_BACKWARD"),
                                _perf("GRAB", success=False)])
    lines = c.teaching_text(moved, 0.1).splitlines()
    assert lines[0].endswith(": 0 epochs, 0 trials on WAVE's own input weights, 1.2 s (no "
                             "teaching asked: --epochs 0 or a config with 0 HG epochs)")
    assert moved.moved == ["LIFT_LEFT_ARM"]
    assert "; moved although no weight they use changed: LIFT_LEFT_ARM" in lines[-1]
    assert not any("still off" in line for line in lines)  # WAVE itself succeeded
    one = c.teaching_text(_teaching(epochs_done=1, trials=1, retained=[], before=[]), 0.1)
    assert "1 epoch, 1 trial on" in one and "other words" not in one


def test_a_teaching_is_logged_under_its_words_level_and_teaches_what_can_move():
    assert teaching_stage(Word("A", 0, 1, ("B", "C"))) == "HG1"
    assert teaching_stage(Word("A", 0, 2, ("B", "C"))) == "HG2"
    assert teaching_stage(Word("A", 0, 3, ("B", "C"))) == "HG2"
    assert epoch_words("W", ["A", "W", "B"], "word_input") == ["W"]
    assert epoch_words("W", ["A", "W", "B"], "all") == ["A", "W", "B"]


# ------------------------------------------------------------------ the conversation
@pytest.fixture(scope="module")
def checkpoint():
    """An untrained imitator of the paper's lexicon, its 8 basic words and GRAB taught."""
    config = load_config(preset="smoke", overrides={"seed": 4, "curriculum": {
        "steps_per_action": 8, "hg1_epochs": 3, "hg2_epochs": 5}})
    lexicon = Lexicon.load()
    rng = np.random.default_rng(4)
    taught = [w for w, word in lexicon.words.items() if word.level == 0] + ["GRAB"]
    return Checkpoint(Network.initial(rng), lexicon, to_toml(config), rng.bit_generator.state,
                      "HG1", 2, 777, step=1234, taught=taught)


@pytest.fixture
def op(checkpoint, tmp_path):
    fresh = Checkpoint.load(checkpoint.save(tmp_path / "cp.npz"))
    with Operator(fresh, source="cp.npz") as operator:
        yield operator


def test_the_session_goes_on_from_the_checkpoints_step_and_words(op):
    assert op.step == 1234 and op.free_units == 10
    assert op.taught == set(op.checkpoint.taught) and op.is_taught("GRAB")
    assert not op.is_taught("CARRY")
    assert [w.unit for w in op.words()] == list(range(16))
    assert op.default_epochs(op.lexicon.words["WAVE"] if "WAVE" in op.lexicon.words else
                             Word("X", 0, 1, ("A", "B"))) == 3
    assert op.default_epochs(Word("X", 0, 2, ("A", "B"))) == 5
    p = op.command(" [grab] ")
    assert p.word == "GRAB" and p.taught and op.step == 1234 + 8
    assert op.command("CARRY").taught is False


def test_the_session_test_performs_every_taught_word_or_those_named(op):
    done = op.test()
    assert [p.word for p in done] == [w.name for w in op.words() if w.name in op.taught]
    assert [p.word for p in op.test(["carry", " grab"])] == ["CARRY", "GRAB"]
    assert op.step == 1234 + 8 * (9 + 2)


def test_teaching_a_new_word_logs_its_epochs_and_performs_the_others(op):
    t = op.describe(op.parse("WAVE is LIFT_LEFT_ARM and MOVE_BACKWARD"), epochs=2)
    assert (t.word.name, t.word.unit, t.stage, t.epochs_done, t.trials) == ("WAVE", 16, "HG1",
                                                                             2, 2)
    assert [p.word for p in t.before] == [p.word for p in t.retained]
    assert len(t.before) == 9 and "WAVE" not in [p.word for p in t.before]
    assert op.is_taught("WAVE") and op.epochs_logged == {"HG1": 2, "HG2": 0}
    # a transfer trial (Fig. 3): a recall and a training action per defining word, 8 steps each
    assert op.step == 1234 + 8 * (9 + 2 * 4 + 1 + 9)
    again = op.teach("wave", 1)
    assert again.epochs_done == 1 and op.epochs_logged["HG1"] == 3
    deep = op.describe(op.parse("HELLO is WAVE and GRAB"), epochs=1)
    assert deep.stage == "HG2" and op.epochs_logged["HG2"] == 1


def test_the_conversation_answers_each_command(op, tmp_path):
    talk = c.Conversation(op)
    assert talk.handle(":help").text == c.HELP
    words = talk.handle(":words")
    assert words.ok and words.text.splitlines()[0].startswith("unit  word")
    assert "   (not taught yet)" in words.text and words.text.endswith(
        "10 of 26 input units free")
    reply = talk.handle("WAVE is LIFT_LEFT_ARM and MOVE_BACKWARD")
    assert reply.ok and reply.text.startswith("learned WAVE (HG1, input unit 16)")
    assert "(taught this session)" in talk.handle(":words").text
    table = talk.handle(":test WAVE GRAB").text.splitlines()
    assert [line.split()[0] for line in table[1:3]] == ["WAVE", "GRAB"]
    assert talk.handle(":teach WAVE 1").text.startswith("taught WAVE")
    saved = talk.handle(f":save {tmp_path / 'x'}")
    assert saved.ok and saved.text.startswith(f"saved {tmp_path / 'x.npz'} (talk from it "
                                              "again: grounding talk ")
    assert not talk.done and talk.handle(":quit").text == "bye" and talk.done


@pytest.mark.parametrize("line, message", [
    (":teach", ":teach takes a described word"),
    (":teach WAVE 1 2", ":teach takes a described word"),
    (":teach GRAB x", "epochs must be a whole number, got 'x'"),
    (":teach GRAB -1", "epochs must be >= 0, got -1"),
    (":teach CLOSE_LEFT_ARM", "CLOSE_LEFT_ARM is a basic word"),
    (":save", ":save takes one path"),
    (":words x", ":words takes no arguments"),
    (":wrods", "unknown command :wrods; did you mean :words?"),
    (":zzz", "unknown command :zzz; :help lists them"),
    (":teach 'x", "cannot read"),
    ("GRB", "unknown word GRB"),
])
def test_a_bad_line_is_one_error_and_the_session_goes_on(op, line, message):
    reply = c.Conversation(op).handle(line)
    assert reply.ok is False and reply.text.startswith("error: ") and message in reply.text
    assert op.step == 1234


def test_bad_epochs_are_refused_before_anything_changes(op):
    with pytest.raises(OperatorError, match="epochs must be >= 0"):
        op.describe(op.parse("WAVE is LIFT_LEFT_ARM and MOVE_BACKWARD"), epochs=-2)
    with pytest.raises(OperatorError, match="epochs must be >= 0"):
        op.teach("GRAB", -1)
    with pytest.raises(OperatorError, match="basic word"):
        op.teach("OPEN_LEFT_ARM")
    assert "WAVE" not in op.lexicon.words and op.step == 1234
    with pytest.raises(OperatorError, match="epochs must be >= 0"):
        Operator(op.checkpoint, epochs=-1)


def test_the_teacher_hears_each_epoch_and_can_stop_the_teaching(op):
    heard, finished = [], []

    def teacher(name):
        return (lambda done, asked: heard.append((name, done, asked)),
                lambda: len(heard) > 2, lambda: finished.append(name))

    reply = c.Conversation(op, teacher).handle("WAVE is LIFT_LEFT_ARM and MOVE_BACKWARD")
    assert reply.ok and "of 3 epochs (stopped)" in reply.text.splitlines()[0]
    assert heard == [("WAVE", 0, 3), ("WAVE", 1, 3), ("WAVE", 2, 3)] and finished == ["WAVE"]
    heard.clear()
    reply = c.Conversation(op, teacher).handle(":teach WAVE 1")
    assert heard == [("WAVE", 0, 1), ("WAVE", 1, 1)] and finished == ["WAVE", "WAVE"]


def test_a_command_line_is_answered_with_its_performance(op):
    talk = c.Conversation(op)
    assert talk.done is False and talk.taught == set()
    reply = talk.handle("grab")
    assert reply.ok and reply.text.splitlines()[0].startswith("GRAB (HG1): final RMS ")
    assert len(reply.text.splitlines()) == 3 and "  imitator " in reply.text


def test_a_failed_teaching_and_a_failed_write_are_errors_that_say_what_is_kept(op, monkeypatch):
    from grounding.learner.episode import TrainingError
    from grounding.logging.errors import LogWriteError

    def nan(ctx, lr):
        raise TrainingError("a weight became NaN while learning WAVE")

    monkeypatch.setattr(op.session, "transfer", nan)
    talk = c.Conversation(op)
    reply = talk.handle("WAVE is LIFT_LEFT_ARM and MOVE_BACKWARD")
    assert reply == c.Reply(False, "error: a weight became NaN while learning WAVE; the "
                                   "network, words and random state are back to what they "
                                   "were before")
    assert "WAVE" not in talk.taught

    def full(name):
        raise LogWriteError("rep.mcap: No space left on device")

    monkeypatch.setattr(op, "command", full)
    assert talk.handle("GRAB") == c.Reply(False, "error: rep.mcap: No space left on device "
                                                 "(what was learned is kept: :save PATH "
                                                 "writes it)")


def test_an_unknown_command_suggests_at_most_two_near_ones_joined_by_commas(op):
    talk = c.Conversation(op)
    assert talk.handle(":ate").text == ("error: unknown command :ate; did you mean :test, "
                                        ":save?")  # :teach is as near, a third
    assert talk.handle(":tesch").text == ("error: unknown command :tesch; did you mean :teach, "
                                          ":test?")


def test_teach_without_epochs_takes_the_configs_and_0_epochs_are_allowed(op):
    talk = c.Conversation(op)
    talk.handle("WAVE is LIFT_LEFT_ARM and MOVE_BACKWARD")
    assert op.epochs_logged["HG1"] == 3
    reply = talk.handle(":teach WAVE")
    assert reply.ok and ": 3 epochs, 3 trials" in reply.text.splitlines()[0]
    assert op.epochs_logged["HG1"] == 6
    zero = talk.handle(":teach WAVE 0")
    assert zero.ok and ": 0 epochs, 0 trials" in zero.text.splitlines()[0]


def test_a_bad_teach_opens_no_progress_and_a_teach_can_be_stopped(op):
    opened = []

    def teacher(name):
        opened.append(name)
        return (lambda done, asked: None, lambda: len(opened) > 1 and op.epochs_logged[
            "HG1"] >= 4, lambda: None)

    talk = c.Conversation(op, teacher)
    talk.handle("WAVE is LIFT_LEFT_ARM and MOVE_BACKWARD")  # 3 epochs
    assert not talk.handle(":teach WAVE -1").ok and opened == ["WAVE"]
    reply = talk.handle(":teach WAVE 5")
    assert reply.ok and "1 of 5 epochs (stopped)" in reply.text.splitlines()[0]


def test_save_answers_with_the_command_that_talks_from_it(op, tmp_path):
    path = tmp_path / "a b.npz"
    reply = c.Conversation(op).handle(f":save '{path}'")
    assert reply.text == f"saved {path} (talk from it again: grounding talk '{path}')"
    again = c.Conversation(op).handle(f":save '{path}'")
    assert not again.ok and "is a folder" not in again.text and "exists" in again.text


def test_the_words_list_says_which_words_are_taught_and_when(op):
    talk = c.Conversation(op)
    talk.handle("WAVE is LIFT_LEFT_ARM and MOVE_BACKWARD")
    lines = talk.handle(":words").text.split("\n")
    assert len(lines) == 1 + 17 + 1
    by_word = {line.split()[1]: line for line in lines[1:-1]}
    assert by_word["GRAB"].endswith("HG1    CLOSE_LEFT_ARM and CLOSE_RIGHT_ARM")
    assert by_word["CARRY"].endswith("GRAB and MOVE_FORWARD   (not taught yet)")
    assert by_word["WAVE"] == ("  16  WAVE             HG1    LIFT_LEFT_ARM and MOVE_BACKWARD"
                               "   (taught this session)")
    assert lines[-1] == "9 of 26 input units free"


def test_a_failed_teach_is_undone_like_a_failed_description(op, monkeypatch):
    from grounding.learner.episode import TrainingError

    op.describe(op.parse("WAVE is LIFT_LEFT_ARM and MOVE_BACKWARD"), epochs=1)
    before = (op.network.weights().w_in.tobytes(), op.rng.bit_generator.state,
              set(op.taught))

    def nan(ctx, lr):
        raise TrainingError("a weight became NaN")

    monkeypatch.setattr(op.session, "transfer", nan)
    with pytest.raises(TrainingError):
        op.teach("WAVE", 2)
    assert (op.network.weights().w_in.tobytes(), op.rng.bit_generator.state,
            set(op.taught)) == before


def test_a_session_logs_each_lexicon_in_a_file_of_its_own_beside_the_checkpoint(checkpoint,
                                                                               tmp_path):
    """A command, then a description (a new word, so a new file whose head names it): two
    logs, one step counter, the talk record tying them together."""
    from grounding.logging.reader import read_log

    fresh = Checkpoint.load(checkpoint.save(tmp_path / "cp.npz"))
    (tmp_path / "talk-000.mcap").write_bytes(b"")  # taken by another session
    with Operator(fresh, source="cp.npz", log_dir=tmp_path) as op:
        assert op.log_paths == [tmp_path / "talk-001.mcap"] and op.log.path == op.log_paths[0]
        op.command("GRAB")
        op.describe(op.parse("WAVE is LIFT_LEFT_ARM and MOVE_BACKWARD"), epochs=1)
        paths, end = op.log_paths, op.step
    assert [p.name for p in paths] == ["talk-001.mcap", "talk-002.mcap"]
    first, second = (read_log(p) for p in paths)
    assert first.complete and second.complete
    assert first.words[:16] == [w.name for w in fresh.lexicon.words.values()][:16]
    assert first.words[16] == "" and second.words[16] == "WAVE" and len(second.words) == 26
    assert first.steps["step"].tolist() == list(range(1234, 1242))
    assert second.steps["step"][0] == 1242 and second.steps["step"][-1] == end - 1
    talk = [log.metadata["talk"] for log in (first, second)]
    assert [t["part"] for t in talk] == ["0", "1"]
    assert {t["session"] for t in talk} == {"talk-001.mcap"}
    assert [t["first_step"] for t in talk] == ["1234", "1242"]
    assert talk[0]["checkpoint"] == "cp.npz" and talk[0]["checkpoint_stage"] == "HG1"
    assert talk[0]["transfer_learns"] == "word_input"
    run = first.metadata["run"]
    assert (run["seed"], run["replication"], run["replication_seed"]) == ("4", "2", "777")
    assert "[curriculum]" in first.metadata["config"]["toml"]
    assert "descriptions" in first.metadata["lexicon"]["toml"]
    assert "WAVE" in second.metadata["lexicon"]["toml"] and "body" in first.metadata
    trials = np.concatenate([first.trials["stage"], second.trials["stage"]])
    assert set(trials) == {1, 3}  # teaching epochs under HG1, every performance under TEST


def _recording_names(path) -> list[str]:
    from replay_support import Rrd

    names = []
    for rb in Rrd(path).static.get("/__properties", []):
        if "RecordingInfo:name" in rb.schema.names:
            names += [n for row in rb.column("RecordingInfo:name").to_pylist() for n in row]
    return names


def test_a_live_view_follows_the_session_across_its_logs(checkpoint, tmp_path):
    """One recording for the whole session, its words renewed when a word is taught; with no
    log folder the view alone."""
    fresh = Checkpoint.load(checkpoint.save(tmp_path / "cp.npz"))
    view = tmp_path / "live.rrd"
    with Operator(fresh, log_dir=tmp_path, live=f"save={view}") as op:
        sink = op.log.sink
        assert sink is not op.log._current and op.session.recorder.sink is sink
        op.command("GRAB")
        op.describe(op.parse("WAVE is LIFT_LEFT_ARM and MOVE_BACKWARD"), epochs=1)
        assert op.log.sink is sink and sink.words[16] == "WAVE"
        assert [p.name for p in op.log_paths] == ["talk-000.mcap", "talk-001.mcap"]
    assert view.stat().st_size > 1000
    alone = tmp_path / "alone.rrd"
    with Operator(fresh, live=f"save={alone}") as op:
        assert op.log_paths == [] and op.log.path is None
        op.command("GRAB")
    assert alone.stat().st_size > 1000
    # the recording is named after the session's first log, or "talk" without one
    assert _recording_names(view) == ["talk: talk-000"]
    assert _recording_names(alone) == ["talk"]
    with pytest.raises(Exception, match="save=FILE"):
        Operator(fresh, live="nowhere")
