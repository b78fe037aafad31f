"""A sequence word taught at the prompt ("X is A then B"): the recurrent imitator with
proprioception performs A and then B, in one action of both lengths, and the teaching
costs no word it knew (talk.transfer_learns = "word_input": no weight another word uses
moves)."""

import numpy as np
from talk_support import copy_run, grounding, trained_run

from grounding.logging.reader import read_log

STEPS = 100  # the learning preset's steps per action
LEFT, RIGHT = [0, 1], [2, 3]  # the arm joints' outputs (core/body.py)


def test_a_sequence_word_performs_its_parts_in_turn_and_costs_no_known_word(
        tmp_path_factory, tmp_path):
    run = copy_run(trained_run(tmp_path_factory.getbasetemp(), "recurrent-bg"), tmp_path)
    script = tmp_path / "lesson.txt"
    script.write_text("LEFT_THEN_RIGHT is CLOSE_LEFT_ARM then CLOSE_RIGHT_ARM\n"
                      ":words\n")
    r = grounding("talk", str(run), "--script", str(script), "--epochs", "40")
    assert r.returncode == 0, r.stdout + r.stderr
    assert ("= CLOSE_LEFT_ARM then CLOSE_RIGHT_ARM: 40 epochs, 40 trials on "
            "LEFT_THEN_RIGHT's own input weights") in r.stdout
    assert "none moved: the teaching changed no weight another word uses" in r.stdout
    assert "CLOSE_LEFT_ARM then CLOSE_RIGHT_ARM   (taught this session)" in r.stdout

    # one log per lexicon: the known words' tests before the new word, then the rest
    before, log = (read_log(p) for p in sorted(run.glob("talk-*.mcap")))
    steps, trials = log.steps, log.trials
    unit = log.words.index("LEFT_THEN_RIGHT")
    test = trials[(trials["word"] == unit) & (trials["phase"] == 3)][-1]
    assert test["n_steps"] == 2 * STEPS  # one action of both parts' steps
    first = int(test["first_step"])
    action = steps[(steps["step"] >= first) & (steps["step"] < first + 2 * STEPS)]
    assert action["trial_step"].tolist() == list(range(2 * STEPS))
    x, y = action["demonstrator_angles"], action["imitator_angles"]
    start = y[0]
    # the end of A's steps: the left arm closed as the demonstrator's, the right arm still
    # less than half way to where it ends
    assert np.abs(x[STEPS - 1, LEFT] - y[STEPS - 1, LEFT]).max() < 0.1
    assert np.abs(y[STEPS - 1, RIGHT] - start[RIGHT]).max() < 0.5 * np.abs(
        y[-1, RIGHT] - start[RIGHT]).max()
    # the end of B's: both arms closed as the demonstrator's
    assert np.abs(x[-1, LEFT + RIGHT] - y[-1, LEFT + RIGHT]).max() < 0.1
    assert np.abs(x[-1, RIGHT] - x[0, RIGHT]).min() > 0.3  # and B moved them

    # every word known before: the same errors after the teaching, to the bit
    for word in ("CLOSE_LEFT_ARM", "CLOSE_RIGHT_ARM", "MOVE_FORWARD"):
        unit = log.words.index(word)
        errors = [t["final_posture_error"] for t in (*before.trials, *trials)
                  if t["word"] == unit and t["phase"] == 3]
        assert len(errors) == 2 and errors[0] == errors[1], word
