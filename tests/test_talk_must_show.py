"""Issue 7's must-show: a word the curriculum never taught, described at the prompt from known
words, is then executed to the final posture the demonstrator reaches for that combination.

The imitator is small but real: the paper's config with basic grounding only
(talk_support.BG_EPOCHS epochs, no HG1 or HG2), so every composite word it ever performs is one
it was told about at the prompt.  The demonstrator's posture is measured apart, by
sim/perform.py running its program alone in a fresh world, and compared with the imitator's
posture read back from the session's MCAP log.
"""

import numpy as np
import pytest
import talk_support
from conftest import trained
from talk_support import Terminal

from grounding.config.experiment import config_from_toml
from grounding.learner.episode import Session
from grounding.learner.lexicon import Lexicon
from grounding.logging.reader import read_log
from grounding.logging.schema import PHASE_CODE, STAGE_CODE
from grounding.sim.body import OUTPUT_NAMES
from grounding.sim.perform import perform
from grounding.sim.world import World

# Measured with seeds 0-4 (talk_support): 20 epochs bring this word within 0.08 rad.
EPOCHS = 20
DESCRIPTION = "WAVE is LIFT_LEFT_ARM and OPEN_RIGHT_ARM"


@pytest.fixture(scope="session")
def bg_run(tmp_path_factory):
    return trained(tmp_path_factory, "bg")


def _demonstrator_alone(config_toml: str, lexicon_toml: str, word: str) -> dict[str, float]:
    """The demonstrator's final posture for ``word``, performed on its own."""
    config = config_from_toml(config_toml)
    lexicon = Lexicon.from_toml(lexicon_toml)
    with World(config.sim) as world:
        program = Session(world, None, lexicon, config).program(word)
        return perform(world, 0, program).final_angles


def _check_final_posture(run, word: str, commands: int) -> dict[str, float]:
    """The imitator's final posture in the last test of ``word`` (read back from the last
    talk log) is the demonstrator's for the same combination (performed alone)."""
    log = read_log(max(run.glob("talk-*.mcap")))
    unit = log.words.index(word)
    tests = log.trials[(log.trials["word"] == unit) & (log.trials["phase"] == PHASE_CODE["test"])]
    assert len(tests) == 1 + commands  # after teaching, then each command
    last = tests[-1]
    assert last["stage"] == STAGE_CODE["TEST"]
    steps = log.steps[last["first_step"] - log.steps["step"][0]:][:last["n_steps"]]
    assert (steps["word"] == unit).all() and steps["trial_step"][-1] == len(steps) - 1
    imitator = dict(zip(OUTPUT_NAMES, steps["imitator_angles"][-1].tolist(), strict=True))

    demonstrator = _demonstrator_alone(log.metadata["config"]["toml"],
                                       log.metadata["lexicon"]["toml"], word)
    tolerance = config_from_toml(log.metadata["config"]["toml"]).scoring.success_tolerance
    errors = {j: demonstrator[j] - imitator[j] for j in OUTPUT_NAMES}
    assert all(abs(e) <= tolerance for e in errors.values()), errors
    rms = float(np.sqrt(np.mean(np.square(list(errors.values())))))
    assert rms == pytest.approx(float(last["final_posture_error"]), abs=1e-3)
    return demonstrator


def test_a_word_described_at_the_prompt_reaches_the_demonstrators_final_posture(bg_run,
                                                                                tmp_path):
    run = talk_support.copy_run(bg_run, tmp_path)
    t = Terminal("talk", str(run), "--epochs", str(EPOCHS))
    try:
        t.expect(r"at stage TEST")
        t.line("WAVE", r"error: unknown word WAVE")  # the curriculum never taught it
        t.line(DESCRIPTION, r"learned WAVE \(HG1, input unit \d+\) = LIFT_LEFT_ARM and "
                            rf"OPEN_RIGHT_ARM: {EPOCHS} epochs", timeout=120)
        t.expect(r"WAVE \(HG1\): final RMS \d\.\d+ rad, average RMS \d\.\d+ rad: success")
        t.line("WAVE", r"WAVE \(HG1\): final RMS (\d\.\d+) rad.*: success")
        t.line(":quit", "bye")
        assert t.wait() == 0
    finally:
        t.close()
    demonstrator = _check_final_posture(run, "WAVE", commands=1)
    # ... and that posture is the combination, far from the resting one
    assert demonstrator["left_torso_shoulder"] > 1.4  # left arm lifted
    assert demonstrator["right_shoulder_upper_arm"] > 1.4  # right arm opened
    assert demonstrator["right_upper_arm_forearm"] < 0.2


@pytest.mark.slow
def test_the_paper_numbers_teach_an_arm_and_wheel_word_from_a_script(tmp_path_factory,
                                                                     tmp_path):
    """The paper's 50 BG epochs, then the paper's 100 HG1 epochs for a word that moves the
    robot: "WAVE is LIFT_LEFT_ARM and MOVE_BACKWARD" (~25 s on a quiet 2-core machine)."""
    run = talk_support.copy_run(
        talk_support.trained_run(tmp_path_factory.getbasetemp(), "paper-bg"), tmp_path)
    script = tmp_path / "wave.txt"
    script.write_text("WAVE is LIFT_LEFT_ARM and MOVE_BACKWARD\nWAVE\n")
    r = talk_support.grounding("talk", str(run), "--script", str(script), "--epochs", "100",
                               timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "other words within 0.1 rad: 8/8 after, 8/8 before" in r.stdout
    demonstrator = _check_final_posture(run, "WAVE", commands=1)
    assert demonstrator["left_torso_shoulder"] > 1.4 and demonstrator["left_wheels"] < -1.0
