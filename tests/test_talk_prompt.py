"""`grounding talk` at its interactive prompt, driven through a pseudo-terminal."""

import pytest
from talk_support import Terminal

pytestmark = pytest.mark.skipif(not hasattr(__import__("os"), "openpty"), reason="needs a pty")




@pytest.fixture
def terminal():
    opened = []

    def start(*args):
        opened.append(Terminal("talk", *map(str, args)))
        return opened[-1]

    yield start
    for t in opened:
        t.close()


def test_commands_descriptions_line_editing_and_history(run, terminal):
    t = terminal(run, "--epochs", "1")
    t.expect(r"talking to replication 0 at stage TEST .*16 words, 10 free input units; "
             r"logging to .*talk-000\.mcap")
    t.line("GRAB", r"GRAB \(HG1\): final RMS \d\.\d{3} rad, average RMS \d\.\d{3} rad")
    t.expect(r"imitator .*base [+-]\d\.\d{3} m, object [+-]\d\.\d{3} m")
    t.expect(r"demonstrator +left_shoulder_upper_arm -0\.\d\d, left_upper_arm_forearm \+0\.\d\d")

    # line editing: a typo rubbed out with backspace, then the cursor moved left to insert
    t.expect(r"talk> ")
    t.type("OPEN_ARMX\x7fS\r")
    t.expect(r"OPEN_ARMS \(HG1\): final RMS")
    t.expect(r"talk> ")
    t.type("CARY\x1b[D\x1b[DR\r")  # two steps left, insert R: CARRY
    t.expect(r"CARRY \(HG2\): final RMS")
    # history: arrow up twice brings back OPEN_ARMS
    t.expect(r"talk> ")
    t.type("\x1b[A\x1b[A\r")
    t.expect(r"OPEN_ARMS \(HG1\): final RMS")
    # Tab completes a word of the lexicon
    t.expect(r"talk> ")
    t.type("LIFT_L\t\r")
    t.expect(r"LIFT_LEFT_ARM \(BG\): final RMS")

    t.line("WAVE is LIFT_LEFT_ARM and MOVE_BACKWARD",
           r"learned WAVE \(HG1, input unit 16\) = LIFT_LEFT_ARM and MOVE_BACKWARD: 1 epoch, "
           r"1 trial on WAVE's own input weights")
    t.expect(r"WAVE \(HG1\): final RMS")
    t.expect(r"other words within 0\.1 rad: \d+/16 after, \d+/16 before")
    t.line("hello is wave and grab", r"learned HELLO \(HG2, input unit 17\) = WAVE and GRAB")
    t.line(":words", r"16  WAVE +HG1 +LIFT_LEFT_ARM and MOVE_BACKWARD +\(taught this session\)")
    t.expect(r"17  HELLO +HG2 +WAVE and GRAB")
    t.expect(r"8 of 26 input units free")
    t.line(":test WAVE GRAB", r"WAVE +HG1 .*\n.*GRAB +HG1 .*\n\d/2 within 0\.1 rad")
    t.line(":help", r":save PATH")
    t.line(":quit", r"bye")
    assert t.wait() == 0
    history = (run / "talk-history").read_text()
    assert "OPEN_ARMS" in history and "WAVE is LIFT_LEFT_ARM and MOVE_BACKWARD" in history
    assert sorted(p.name for p in run.glob("talk-*.mcap")) == [
        "talk-000.mcap", "talk-001.mcap", "talk-002.mcap"]

    # the history is there for the next session, in the same run folder
    t = terminal(run, "--epochs", "0")
    t.expect(r"logging to .*talk-003\.mcap")
    t.expect(r"talk> ")
    t.type("\x1b[A\r")  # the last line of the previous session: :quit
    t.expect(r"bye")
    assert t.wait() == 0


def test_bad_input_at_the_prompt_is_one_message_and_the_session_goes_on(run, terminal):
    t = terminal(run, "--epochs", "0")
    for line, message in [
        ("", r"error: empty line: type a command"),
        ("GRB", r"error: unknown word GRB; did you mean GRAB\?"),
        ("WAVE is LIFT_LEFT_ARN and MOVE_BACKWARD",
         r"error: unknown word LIFT_LEFT_ARN; did you mean LIFT_LEFT_ARM"),
        ("GRAB CARRY PULL MOVE_FORWARD", r"error: .* has 4 words: a command is one word"),
        ("GRAB and", r"error: a filler word stands where a word should"),
        ("WAVE is is LIFT_LEFT_ARM and MOVE_BACKWARD", r"error: misplaced filler word"),
        ("GRAB is CLOSE_LEFT_ARM and CLOSE_RIGHT_ARM",
         r"error: GRAB is already defined \(CLOSE_LEFT_ARM and CLOSE_RIGHT_ARM\)"),
        (":save", r"error: :save takes one path"),
        (":teach GRAB many", r"error: epochs must be a whole number"),
        (":teach MOVE_FORWARD", r"error: MOVE_FORWARD is a basic word"),
        (":wrods", r"error: unknown command :wrods; did you mean :words\?"),
    ]:
        t.line(line, message + r"[^\n]*\n(?=talk> )")  # one line, then back to the prompt
        t.line("GRAB", r"GRAB \(HG1\): final RMS")  # the session goes on

    # fill the lexicon (10 free units), then one more
    for i in range(10):
        t.line(f"W{i} is GRAB and MOVE_FORWARD", rf"learned W{i} \(HG2, input unit {16 + i}\)")
    t.line("ONE_MORE is GRAB and MOVE_FORWARD",
           r"error: the lexicon is full: all 26 input units are taken, so ONE_MORE cannot be "
           r"added")
    t.line("W9", r"W9 \(HG2\): final RMS")  # what was taught is still there
    t.line(":words", r"0 of 26 input units free")

    # Ctrl-C at the prompt does not end the session; Ctrl-D does.  (A SIGINT that lands
    # between the prompt being drawn and Python's readline starting to wait is only seen at the
    # next one: no person is that fast, so the test tries again.)
    t.expect(r"talk> ")
    for _ in range(10):
        t.type("\x03")
        try:
            # a wait per try, not a time limit: 1 s was too short on a machine loaded to 4
            t.expect(r"type :quit or Ctrl-D to leave", timeout=3)
            break
        except AssertionError:
            continue
    else:
        raise AssertionError("Ctrl-C at the prompt was never answered")
    t.line("GRAB", r"GRAB \(HG1\): final RMS")
    t.expect(r"talk> ")
    t.type("\x04")
    assert t.wait() == 0


def test_ctrl_c_while_teaching_stops_after_the_trial_and_keeps_the_word(run, terminal):
    t = terminal(run, "--epochs", "100000")
    t.line("WAVE is LIFT_LEFT_ARM and MOVE_BACKWARD", r"teaching WAVE: +\d+%")
    t.type("\x03")
    t.expect(r"learned WAVE .*: \d+ of 100000 epochs \(stopped\)")
    t.line(":teach WAVE 1", r"taught WAVE \(HG1, input unit 16\) = LIFT_LEFT_ARM and "
                            r"MOVE_BACKWARD: 1 epoch")
    t.line(":quit", "bye")
    assert t.wait() == 0
