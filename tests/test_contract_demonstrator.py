"""The demonstrator's programs at full strength, under both motors (sim/demonstrator.py,
sim/programs.py, sim/perform.py).

The demonstrator is the only teacher of the basic words, so its programs are the ground truth
of every posture error the paper reports: a program at half strength still moves the right
joints the right way, but leaves an arm half-closed, and everything learned from it is wrong
in the same way.  So the programs are held to their specification by value, not by a
tolerance on what a learner makes of them.

- Servo (a departure): each basic word is one half sine of command per named joint, sign
  (+1/-1) times the kind's peak (arm 0.8, lift 1.0, wheel 0.8: configs/paper.toml) over the
  first push_length of the action (arms and lifts 70 %, wheels all of it), 0 after; performed,
  it takes an arm or lift joint to its stop and rolls the wheels one ~0.5 m stroke.
- Torque (the paper as printed): each program is derived by tracking a reference that takes
  the named arm and lift joints to their stop (press_depth past it) over push_length_arm, and
  the wheels roll_distance; the program is the torques, and performed open-loop it ends there.
- A composite word (GRAB = CLOSE_LEFT_ARM + CLOSE_RIGHT_ARM, CARRY = GRAB + MOVE_FORWARD, as
  configs/lexicon.toml defines them) combines its defining words': under the servo the clipped
  sum of their programs, under torque the sum of their reference movements.
"""

from __future__ import annotations

import numpy as np
import pytest

from grounding.config.sim import SimConfig
from grounding.learner.lexicon import Lexicon
from grounding.sim.body import OUTPUT_KINDS, OUTPUT_NAMES
from grounding.sim.perform import record, summarise
from grounding.sim.programs import program_for, reference
from grounding.sim.world import World

STEPS = 100
# the test's own copy of each basic word's joints and directions (closing swings the upper
# arm in and bends the forearm in; lifting raises the torso-shoulder joint; moving turns
# both wheel pairs)
SPEC = {
    "CLOSE_LEFT_ARM": {"left_shoulder_upper_arm": -1, "left_upper_arm_forearm": 1},
    "CLOSE_RIGHT_ARM": {"right_shoulder_upper_arm": -1, "right_upper_arm_forearm": 1},
    "OPEN_LEFT_ARM": {"left_shoulder_upper_arm": 1, "left_upper_arm_forearm": -1},
    "OPEN_RIGHT_ARM": {"right_shoulder_upper_arm": 1, "right_upper_arm_forearm": -1},
    "LIFT_LEFT_ARM": {"left_torso_shoulder": 1},
    "LIFT_RIGHT_ARM": {"right_torso_shoulder": 1},
    "MOVE_FORWARD": {"left_wheels": 1, "right_wheels": 1},
    "MOVE_BACKWARD": {"left_wheels": -1, "right_wheels": -1},
}
PEAK = {"shoulder": 0.8, "elbow": 0.8, "lift": 1.0, "wheel": 0.8}  # configs/paper.toml
PUSH_STEPS = {"shoulder": 70, "elbow": 70, "lift": 70, "wheel": 100}  # push_length_* x 100
ROLL_M = 0.5  # sim.roll_distance, and the servo's "one stroke of ~0.5 m"
LEXICON = Lexicon.load(None)
COMPOSITES = [name for name, w in LEXICON.words.items() if w.parts]


@pytest.fixture(scope="module")
def servo():
    with World(SimConfig()) as w:
        yield w


@pytest.fixture(scope="module")
def torque():
    with World(SimConfig(motor="torque")) as w:
        yield w


def _index(name: str) -> int:
    return OUTPUT_NAMES.index(name)


def _moves(words: list[str]) -> dict[int, int]:
    """Output index -> direction, for the basic words performed together."""
    return {_index(name): sign for word in words for name, sign in SPEC[word].items()}


def _check_performance(world: World, program: np.ndarray, moves: dict[int, int],
                       arm_tolerance: float, held: float) -> None:
    """Performed alone from the reset: each named arm or lift joint ends at its stop, the
    wheels one roll_distance stroke on (the base with them), every other joint where it
    started."""
    r = record(world, 0, program)
    start, end = np.array(r.start), np.array(r.angles[-1])
    radius = world.body.wheel_radius
    for i, kind in enumerate(OUTPUT_KINDS):
        if i not in moves:
            assert abs(end[i] - start[i]) < held, (OUTPUT_NAMES[i], end[i] - start[i])
        elif kind == "wheel":
            assert end[i] == pytest.approx(moves[i] * ROLL_M / radius, rel=0.05)
        else:
            lo, hi = world.output_limits[i]
            stop = hi if moves[i] > 0 else lo
            assert abs(end[i] - stop) < arm_tolerance, (OUTPUT_NAMES[i], end[i], stop)
    wheel_signs = {moves[i] for i in moves if OUTPUT_KINDS[i] == "wheel"}
    forward = summarise(r).base_forward_m
    if wheel_signs:
        (sign,) = wheel_signs
        assert forward == pytest.approx(sign * ROLL_M, rel=0.06)
    else:
        assert abs(forward) < 0.01


# ------------------------------------------------------------------ the servo's programs
@pytest.mark.parametrize("word", list(SPEC))
def test_a_basic_words_servo_program_is_its_half_sine_push(servo, word):
    program = program_for(servo, [word], STEPS)
    assert program.shape == (STEPS, 8)
    t = np.arange(STEPS)
    for i, kind in enumerate(OUTPUT_KINDS):
        sign = SPEC[word].get(OUTPUT_NAMES[i], 0)
        n = PUSH_STEPS[kind]
        want = sign * PEAK[kind] * np.where(t < n, np.sin(np.pi * (t + 0.5) / n), 0.0)
        np.testing.assert_allclose(program[:, i], want, rtol=1e-12, atol=0,
                                   err_msg=f"{word}: {OUTPUT_NAMES[i]}")
        if sign:
            assert np.abs(program[:, i]).max() == pytest.approx(PEAK[kind], rel=1e-3)
            assert np.all(np.sign(program[:n, i]) == sign) and np.all(program[n:, i] == 0)


@pytest.mark.parametrize("word", list(SPEC))
def test_a_basic_word_performed_under_the_servo_reaches_its_end(servo, word):
    _check_performance(servo, program_for(servo, [word], STEPS), _moves([word]),
                       arm_tolerance=0.01, held=0.01)


# ------------------------------------------------------------------ the force programs
@pytest.mark.parametrize("word", list(SPEC))
def test_a_basic_words_reference_ends_at_its_stop_or_one_stroke_on(torque, word):
    """programs.reference: the movement a force program is derived from."""
    cfg = torque.config
    torque.reset()
    start = torque.angles_list(0)
    ref = reference(torque, [word], start, STEPS)
    moves = _moves([word])
    arm_steps = round(STEPS * cfg.push_length_arm)
    for i, kind in enumerate(OUTPUT_KINDS):
        column = ref[:, i]
        if i not in moves:
            assert np.all(column == start[i]), OUTPUT_NAMES[i]
            continue
        if kind == "wheel":
            end = start[i] + moves[i] * ROLL_M / torque.body.wheel_radius
            assert column[-1] == pytest.approx(end, abs=1e-12)
        else:
            lo, hi = torque.output_limits[i]
            end = hi + cfg.press_depth if moves[i] > 0 else lo - cfg.press_depth
            assert np.all(column[arm_steps - 1:] == pytest.approx(end, abs=1e-12))
            assert abs(column[arm_steps - 2] - end) > 1e-4  # it gets there at push's end
        assert np.all(np.diff(column) * moves[i] >= 0)  # one way, never back


@pytest.mark.parametrize("word", list(SPEC))
def test_a_basic_words_force_program_pushes_its_joints_its_way(torque, word):
    """The torques, as outputs: within [-1, 1]; a wheel word's one constant push of its
    sign (wheel_program = "push"), an arm or lift word's net push over the push phase in its
    joints' direction; the joints the word does not name are only held (their torque is
    gravity's and the solver's, never a push of a word's size)."""
    program = program_for(torque, [word], STEPS)
    assert program.shape == (STEPS, 8) and np.abs(program).max() <= 1.0
    arm_steps = round(STEPS * torque.config.push_length_arm)
    for i, sign in _moves([word]).items():
        column = program[:, i]
        if OUTPUT_KINDS[i] == "wheel":
            assert np.all(column == column[0]) and np.sign(column[0]) == sign
            assert 0.1 < abs(column[0]) < 1.0
        else:
            assert sign * column[:arm_steps].mean() > 0.1
    ours = set(_moves([word]))
    wheels = [i for i, k in enumerate(OUTPUT_KINDS) if k == "wheel"]
    if not ours & set(wheels):
        assert np.abs(program[:, wheels]).max() < 0.1  # holding a wheel still, not rolling


@pytest.mark.parametrize("word", list(SPEC))
def test_a_basic_word_performed_under_torque_reaches_its_end(torque, word):
    _check_performance(torque, program_for(torque, [word], STEPS), _moves([word]),
                       arm_tolerance=0.03, held=0.03)


@pytest.mark.parametrize("word", list(SPEC))
def test_a_force_program_performed_follows_its_reference(torque, word):
    """The program is the tracker's torques (computed torque, critically damped at
    program_bandwidth), so performed open-loop the arms and lifts follow the reference at
    every step, within 0.07 rad (measured: at most 0.056, opening an arm) of it, clipped at
    the stops it presses past.  A weaker program still ends at the stops (the tracker
    integrates its error) but lags on the way: at half the tracker's torque by 0.1 rad.
    (A wheel word's push is one constant torque, which rolls as far but not along the
    reference's half-cosine.)"""
    r = record(torque, 0, program_for(torque, [word], STEPS))
    ref = reference(torque, [word], r.start, STEPS)
    q = np.array(r.angles)
    for i, kind in enumerate(OUTPUT_KINDS):
        if kind == "wheel":
            continue
        lo, hi = torque.output_limits[i]
        lag = np.abs(q[:, i] - np.clip(ref[:, i], lo, hi))
        assert lag.max() < 0.07, (OUTPUT_NAMES[i], lag.max())


# ------------------------------------------------------------------ composites
def test_the_lexicon_defines_the_composites_by_their_words():
    """configs/lexicon.toml (the README, "Readings of silences"): what the demonstrator performs
    for a
    composite is its defining words' basic words, in definition order."""
    parts = {name: list(LEXICON.words[name].parts) for name in COMPOSITES}
    assert parts == {"GRAB": ["CLOSE_LEFT_ARM", "CLOSE_RIGHT_ARM"],
                     "PUSH_LEFT": ["CLOSE_LEFT_ARM", "MOVE_FORWARD"],
                     "PUSH_RIGHT": ["CLOSE_RIGHT_ARM", "MOVE_FORWARD"],
                     "OPEN_ARMS": ["OPEN_LEFT_ARM", "OPEN_RIGHT_ARM"],
                     "ARMS_UP": ["LIFT_LEFT_ARM", "LIFT_RIGHT_ARM"],
                     "CARRY": ["GRAB", "MOVE_FORWARD"], "PULL": ["GRAB", "MOVE_BACKWARD"],
                     "CHEER": ["ARMS_UP", "MOVE_FORWARD"]}
    for name in COMPOSITES:
        expanded = [b for p in parts[name] for b in (parts.get(p) or [p])]
        assert LEXICON.basic_parts(name) == expanded


@pytest.mark.parametrize("word", COMPOSITES)
def test_a_composites_servo_program_combines_its_defining_words(servo, word):
    program = program_for(servo, LEXICON.basic_parts(word), STEPS)
    parts = [program_for(servo, LEXICON.basic_parts(p), STEPS) for p in LEXICON.words[word].parts]
    np.testing.assert_array_equal(program, np.clip(sum(parts), -1.0, 1.0))
    # the paper's composites drive disjoint joints, so nothing was clipped: full strength
    np.testing.assert_array_equal(program, sum(parts))
    _check_performance(servo, program, _moves(LEXICON.basic_parts(word)), arm_tolerance=0.01,
                       held=0.01)


@pytest.mark.parametrize("word", COMPOSITES)
def test_a_composites_force_program_tracks_its_defining_words_movements(torque, word):
    torque.reset()
    start = np.array(torque.angles_list(0))
    basic = LEXICON.basic_parts(word)
    combined = reference(torque, basic, start.tolist(), STEPS) - start
    movements = [reference(torque, [b], start.tolist(), STEPS) - start for b in basic]
    np.testing.assert_allclose(combined, sum(movements), rtol=0, atol=1e-12)
    _check_performance(torque, program_for(torque, basic, STEPS), _moves(basic),
                       arm_tolerance=0.03, held=0.03)


# ------------------------------------------------------------------ steady force programs
@pytest.fixture(scope="module")
def steady():
    with World(SimConfig(motor="torque", force_program="steady")) as w:
        yield w


@pytest.mark.parametrize("word", list(SPEC))
def test_a_steady_program_is_one_force_per_joint_and_reaches_its_end(steady, word):
    """force_program = "steady": every column one constant; a moved joint's pushes its way,
    and performed open-loop the word still ends at its stops, or one stroke on.  Within
    0.05 rad, not the computed programs' 0.03: a constant force does not slow a joint before
    its stop, so a joint that arrives late in the action still presses into the stop's give
    at the last step (0.032 rad, measured, opening an arm), and a lift's arrival jolts the
    base and turns the wheels (0.036)."""
    program = program_for(steady, [word], STEPS)
    assert np.all(program == program[0]) and np.abs(program).max() <= 1.0
    for i, sign in _moves([word]).items():
        assert np.sign(program[0, i]) == sign and abs(program[0, i]) > 0.1, OUTPUT_NAMES[i]
    _check_performance(steady, program, _moves([word]), arm_tolerance=0.05, held=0.05)


def test_a_steady_composite_holds_as_its_own_posture_needs(steady):
    """A composite's constants are derived for its own movement: OPEN_ARMS holds each opened
    arm's lift with the small hold its opening word gives it (gravity's moment about the lift
    vanishes as the arm opens), not the level arm's hold the other word gives it."""
    parts = {w: program_for(steady, [w], STEPS)[0] for w in ("OPEN_LEFT_ARM", "OPEN_RIGHT_ARM")}
    both = program_for(steady, LEXICON.basic_parts("OPEN_ARMS"), STEPS)[0]
    left, right = _index("left_torso_shoulder"), _index("right_torso_shoulder")
    assert parts["OPEN_LEFT_ARM"][left] < 0.6 * parts["OPEN_RIGHT_ARM"][left]  # the small hold
    assert both[left] == pytest.approx(parts["OPEN_LEFT_ARM"][left], abs=0.01)
    assert both[right] == pytest.approx(parts["OPEN_RIGHT_ARM"][right], abs=0.01)
    _check_performance(steady, np.tile(both, (STEPS, 1)),
                       _moves(LEXICON.basic_parts("OPEN_ARMS")), arm_tolerance=0.05, held=0.05)
