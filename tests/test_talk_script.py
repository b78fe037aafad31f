"""`grounding talk --script`: a recorded session, run end to end without a prompt."""

import pytest
from talk_support import grounding

from grounding.learner.checkpoint import Checkpoint
from grounding.logging.reader import read_log

LESSON = """\
# a recorded lesson (section 2.3.2: the paper recorded its instructions for speed)
GRAB

WAVE [is] LIFT_LEFT_ARM [and] MOVE_BACKWARD
WAVE
HELLO is WAVE and GRAB
:words
:test HELLO WAVE
:save {saved}
:quit
GRAB
"""




def _answers(stdout: str) -> dict[str, str]:
    """Each echoed line of the script -> the answer printed after it."""
    out, line = {}, None
    for text in stdout.splitlines():
        if text.startswith("talk> "):
            line = text[len("talk> "):]
            out[line] = ""
        elif line is not None:
            out[line] += text + "\n"
    return out


def test_a_recorded_session_runs_end_to_end(run, tmp_path):
    saved = tmp_path / "after-lesson.npz"
    script = tmp_path / "lesson.txt"
    script.write_text(LESSON.format(saved=saved))
    r = grounding("talk", str(run), "--script", str(script), "--epochs", "2")
    assert r.returncode == 0, r.stdout + r.stderr
    answers = _answers(r.stdout)
    # every line but the comment, the blank one and those after :quit, in order
    assert list(answers) == ["GRAB", "WAVE [is] LIFT_LEFT_ARM [and] MOVE_BACKWARD", "WAVE",
                             "HELLO is WAVE and GRAB", ":words", ":test HELLO WAVE",
                             f":save {saved}", ":quit"]
    assert answers["GRAB"].startswith("GRAB (HG1): final RMS")
    assert answers["WAVE [is] LIFT_LEFT_ARM [and] MOVE_BACKWARD"].startswith(
        "learned WAVE (HG1, input unit 16) = LIFT_LEFT_ARM and MOVE_BACKWARD: 2 epochs, 2 "
        "trials on WAVE's own input weights")
    assert answers["WAVE"].startswith("WAVE (HG1): final RMS")
    assert answers["HELLO is WAVE and GRAB"].startswith("learned HELLO (HG2, input unit 17)")
    assert "17  HELLO            HG2    WAVE and GRAB   (taught this session)" in answers[
        ":words"]
    assert "8 of 26 input units free" in answers[":words"]
    assert answers[":test HELLO WAVE"].splitlines()[1].startswith("HELLO  HG2")
    assert answers[":quit"] == "bye\n"
    assert "error" not in r.stdout

    cp = Checkpoint.load(saved)
    assert {"WAVE", "HELLO"} <= set(cp.lexicon.words) and {"WAVE", "HELLO"} <= set(cp.taught)
    logs = sorted(run.glob("talk-*.mcap"))
    assert [p.name for p in logs] == ["talk-000.mcap", "talk-001.mcap", "talk-002.mcap"]
    assert cp.step == read_log(logs[-1]).steps["step"][-1] + 1

    # the saved checkpoint goes on where the lesson stopped
    again = tmp_path / "again.txt"
    again.write_text("HELLO\n")
    r = grounding("talk", str(saved), "--script", str(again))
    assert r.returncode == 0, r.stderr
    assert "at stage TALK" in r.stdout and "HELLO (HG2): final RMS" in r.stdout


def test_a_failed_line_is_reported_the_rest_runs_and_the_exit_status_says_so(run, tmp_path):
    script = tmp_path / "bad.txt"
    script.write_text("GRB\nGRAB\nGRAB is OPEN_LEFT_ARM and OPEN_RIGHT_ARM\nPULL\n")
    r = grounding("talk", str(run), "--script", str(script), "--epochs", "0")
    assert r.returncode == 1
    answers = _answers(r.stdout)
    assert answers["GRB"] == "error: unknown word GRB; did you mean GRAB?\n"
    assert answers["GRAB is OPEN_LEFT_ARM and OPEN_RIGHT_ARM"].startswith(
        "error: GRAB is already defined")
    assert answers["PULL"].startswith("PULL (HG2): final RMS")
    assert r.stdout.rstrip().endswith("2 lines failed (line 1, 3)")


def test_a_bg_checkpoint_says_which_words_it_was_never_taught(run):
    r = grounding("talk", str(run), "--stage", "BG", "--script", "-", "--no-log",
                  input="GRAB\n:words\nCARRY is GRAB and MOVE_FORWARD\n")
    assert r.returncode == 1
    answers = _answers(r.stdout)
    assert answers["GRAB"].startswith("GRAB (HG1) [never taught to this imitator")
    assert "   8  GRAB             HG1    CLOSE_LEFT_ARM and CLOSE_RIGHT_ARM   (not taught yet)" \
        in answers[":words"]
    assert "   7  MOVE_BACKWARD    BG     basic (imitation)\n" in answers[":words"]
    assert answers["CARRY is GRAB and MOVE_FORWARD"].startswith(
        "error: GRAB has not been taught to this imitator yet (checkpoint of stage BG)")


def test_a_script_from_standard_input(run):
    r = grounding("talk", str(run), "--script", "-", "--no-log", input="CARRY\n:words\n")
    assert r.returncode == 0, r.stderr
    assert "CARRY (HG2): final RMS" in r.stdout and "not logging" in r.stdout
    assert not list(run.glob("talk-*.mcap"))


@pytest.mark.parametrize("args, message", [
    (["{tmp}/nothing"], "no such run folder or checkpoint"),
    (["{run}", "--replication", "4"], "no checkpoints of replication 4"),
    (["{run}", "--script", "{tmp}/missing.txt"], "cannot read script"),
    (["{run}", "--epochs", "-1"], "--epochs must be >= 0"),
    (["{tmp}/fake.npz"], "is not a grounding checkpoint"),
])
def test_what_cannot_start_a_session_is_one_line_and_exit_2(run, tmp_path, args, message):
    (tmp_path / "fake.npz").write_text("no")
    r = grounding("talk", *[a.format(tmp=tmp_path, run=run) for a in args])
    assert r.returncode == 2
    assert message in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert r.stderr.startswith("grounding talk: error: ")


def test_a_live_view_follows_the_whole_session_across_its_logs(run, tmp_path):
    from replay_support import Rrd

    out = tmp_path / "live.rrd"
    script = tmp_path / "s.txt"
    script.write_text("GRAB\nWAVE is LIFT_LEFT_ARM and MOVE_BACKWARD\nWAVE\n")
    r = grounding("talk", str(run), "--script", str(script), "--epochs", "1",
                  "--rerun", f"save={out}")
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"live view: save={out}" in r.stdout
    logs = [read_log(p) for p in sorted(run.glob("talk-*.mcap"))]
    assert len(logs) == 2  # the log rolled when WAVE was added; the view did not
    rrd = Rrd(out)
    assert len(rrd.recordings) == 1
    steps, _ = rrd.column("/signals/trial_error", "Scalars:scalars")
    assert len(steps) == sum(len(log.trials) for log in logs)  # every trial of both files
    shown, _ = rrd.column("/signals/angle/shoulder_upper_arm_left", "Scalars:scalars")
    assert shown.max() > logs[1].steps["step"][0]  # steps of the second file reached it too


def test_a_bad_live_view_target_is_one_line(run):
    r = grounding("talk", str(run), "--rerun", "show")
    assert r.returncode == 2 and "spawn, connect, connect=URL or save=FILE" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not list(run.glob("talk-*.mcap"))
