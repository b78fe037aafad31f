"""The demonstrator's programs do what their words say, under the servo and under torque, with
either force program (sim.force_program: the tracker's computed forces, or one steady force
per joint per word)."""

import json

import pytest

BASIC_ARMS = {
    "CLOSE_LEFT_ARM": ("left", "right"),
    "CLOSE_RIGHT_ARM": ("right", "left"),
    "OPEN_LEFT_ARM": ("left", "right"),
    "OPEN_RIGHT_ARM": ("right", "left"),
}
WORDS = [*BASIC_ARMS, "LIFT_LEFT_ARM", "LIFT_RIGHT_ARM", "MOVE_FORWARD", "MOVE_BACKWARD",
         "GRAB", "PUSH_LEFT", "PUSH_RIGHT", "OPEN_ARMS", "ARMS_UP", "CARRY", "PULL", "CHEER"]


MODELS = {"servo": ["sim.motor=servo"],
          "torque": ["sim.motor=torque"],
          "torque-steady": ["sim.motor=torque", "sim.force_program=steady"]}


@pytest.fixture(scope="module", params=list(MODELS))
def demo(cli, request):
    """Every criterion holds under both motors and both force programs (sim/programs.py)."""
    sets = [arg for value in MODELS[request.param] for arg in ("--set", value)]
    r = cli("demo", *WORDS, "--json", *sets)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def test_every_word_is_performed(demo):
    assert set(demo) == set(WORDS)
    for r in demo.values():
        assert len(r["final_angles"]) == 8


def test_arm_words_move_their_own_arm_only(demo):
    for word, (own, other) in BASIC_ARMS.items():
        change = demo[word]["angle_change"]
        for joint in ("shoulder_upper_arm", "upper_arm_forearm"):
            assert abs(change[f"{own}_{joint}"]) > 0.5, (word, joint, change)
            assert abs(change[f"{other}_{joint}"]) < 0.05, (word, joint, change)


def test_lift_words_lift_their_own_arm_only(demo):
    for own, other in (("left", "right"), ("right", "left")):
        change = demo[f"LIFT_{own.upper()}_ARM"]["angle_change"]
        assert change[f"{own}_torso_shoulder"] > 0.5
        assert abs(change[f"{other}_torso_shoulder"]) < 0.05
        assert all(abs(change[f"{other}_{j}"]) < 0.05
                   for j in ("shoulder_upper_arm", "upper_arm_forearm"))


def test_moving_displaces_the_base(demo):
    assert demo["MOVE_FORWARD"]["base_forward_m"] > 0.2
    assert demo["MOVE_BACKWARD"]["base_forward_m"] < -0.2


def test_moving_rolls_about_half_a_metre(demo):
    """sim.roll_distance under torque; the servo's one stroke rolls about as far."""
    for word, sign in (("MOVE_FORWARD", 1), ("MOVE_BACKWARD", -1)):
        assert demo[word]["base_forward_m"] == pytest.approx(sign * 0.5, abs=0.05), word


def test_no_word_tilts_the_base_past_ten_degrees(demo):
    for word, r in demo.items():
        assert r["max_base_tilt_deg"] < 10, word


def test_grab_closes_both_forearms_on_the_object(demo):
    assert demo["GRAB"]["forearms_touch_object"] == {"left": True, "right": True}


def test_carry_and_pull_move_the_object_with_the_robot(demo):
    carry, pull = demo["CARRY"], demo["PULL"]
    assert carry["object_forward_m"] > 0.2 and carry["base_forward_m"] > 0.2
    assert pull["object_forward_m"] < -0.2 and pull["base_forward_m"] < -0.2


def test_unknown_word_is_one_line_and_nonzero(cli):
    r = cli("demo", "GRABB")
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0
    assert "unknown word GRABB" in r.stderr and "GRAB" in r.stderr


def test_gui_without_display_is_one_line_and_nonzero(cli):
    r = cli("demo", "GRAB", "--gui", env={"DISPLAY": ""})
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0
    assert "display" in r.stderr


def test_a_bad_force_program_is_one_line_and_nonzero(cli):
    for sets in (["sim.force_program=constant"],
                 ["sim.force_program=steady", "sim.wheel_program=stroke"]):
        r = cli("demo", "GRAB", *[a for v in sets for a in ("--set", v)])
        assert r.returncode == 2, sets
        assert r.stderr.strip().count("\n") == 0 and "sim.force_program" in r.stderr, r.stderr
