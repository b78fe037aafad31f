"""The motors at small commands (sim/motor.py, sim/kernels.py), through the World and real
pybullet.

Servo (a departure, README "Choices"): an output inside the deadband (|output| < 0.05, README
and configs/paper.toml) holds its joint; outside it the joint turns at a speed growing from 0
at the band's edge to the kind's max speed at output 1: (|o| - 0.05) / 0.95 * max speed.
Small commands are where a network's residue on an idle joint lives, so a deadband of 0 (idle
joints creep), a doubled one (small commands are lost) or a speed without the band's offset
all change what the imitator can do; each fails here.  Torque (the paper as printed): the
torque is output * the joint's max torque, small outputs included, no deadband; the only
thing between a small torque and motion is the engine's joint friction.
"""

from __future__ import annotations

import numpy as np
import pybullet
import pytest

from grounding.config.sim import SimConfig
from grounding.sim import kernels
from grounding.sim.body import OUTPUT_KINDS, OUTPUT_NAMES, per_kind
from grounding.sim.perform import record
from grounding.sim.stepio.pyapi import PythonStepIO
from grounding.sim.world import World

BAND = 0.05  # README: "a joint whose output is below sim.deadband (0.05) is held"
SHOULDER, LIFT, WHEEL = (OUTPUT_NAMES.index(n) for n in
                         ("left_shoulder_upper_arm", "left_torso_shoulder", "left_wheels"))
LIFT_HOLD = 0.165  # under torque: holds a level arm against gravity (tests/test_sim_torque.py)


@pytest.fixture(scope="module")
def servo():
    with World(SimConfig()) as w:
        yield w


@pytest.fixture(scope="module")
def torque():
    with World(SimConfig(motor="torque")) as w:
        yield w


def _angles(world: World, command, steps: int = 30) -> tuple[np.ndarray, np.ndarray]:
    """The imitator's start angles and its angles after each step of a constant command."""
    r = record(world, 1, np.tile(np.asarray(command, float), (steps, 1)))
    return np.array(r.start), np.array(r.angles)


def _one(index: int, value: float, base=None) -> np.ndarray:
    command = np.zeros(8) if base is None else np.array(base, float)
    command[index] = value
    return command


def _max_speed(config: SimConfig, output: int) -> float:
    return per_kind(config, "max_speed")[OUTPUT_KINDS[output]]


def test_the_motor_constants_are_the_documented_ones():
    """The numbers the README and configs/paper.toml give: a changed default changes what
    every run means."""
    c = SimConfig()
    assert c.deadband == BAND
    assert (c.arm_max_speed, c.lift_max_speed, c.wheel_max_speed) == (3.0, 4.0, 4.0)
    assert (c.arm_max_torque, c.lift_max_torque, c.wheel_max_torque) == (10.0, 25.0, 10.0)
    assert c.joint_friction == 0.1


# ------------------------------------------------------------------ the servo
@pytest.mark.parametrize("output", [SHOULDER, LIFT, WHEEL], ids=["arm", "lift", "wheel"])
@pytest.mark.parametrize("value", [0.04, -0.04, 0.049])
def test_a_command_inside_the_deadband_holds_the_joint(servo, output, value):
    start, q = _angles(servo, _one(output, value))
    assert abs(q[-1, output] - q[9, output]) < 5e-4  # a move at 0.06 covers 0.006 here
    assert np.abs(q[-1] - start).max() < 2e-3
    state = servo.motor_state[1]
    held = servo.motor.spread == output
    assert np.all(state[kernels.VELOCITY, held] == 0.0)
    assert np.all(state[kernels.GAINS, held] == servo.config.hold_gain)


@pytest.mark.parametrize("output", [SHOULDER, LIFT, WHEEL], ids=["arm", "lift", "wheel"])
@pytest.mark.parametrize("value", [0.06, -0.06])
def test_a_command_just_outside_the_deadband_moves_the_joint_its_way(servo, output, value):
    """At 0.06 the speed is a fifth of a per cent of the way from the band to 1; a deadband
    of 0 would make it 0.06 * max speed (5.7 times more), a doubled one 0."""
    _, q = _angles(servo, _one(output, value))
    speed = (q[-1, output] - q[9, output]) / 20 / servo.config.time_step
    expected = np.sign(value) * (abs(value) - BAND) / (1 - BAND) * _max_speed(servo.config,
                                                                              output)
    assert np.sign(speed) == np.sign(value)
    assert 0.7 < speed / expected < 1.3, (speed, expected)


@pytest.mark.parametrize("value", [0.3, 0.5, 0.8, -0.5])
@pytest.mark.parametrize("output", [SHOULDER, LIFT, WHEEL], ids=["arm", "lift", "wheel"])
def test_the_joint_turns_at_the_commanded_speed(servo, output, value):
    """Over 30 steps (0.3 s) the joint covers what the commanded speed does, within the few
    per cent its start-up and the wheels' contacts take; the exact ramp is the next test's."""
    start, q = _angles(servo, _one(output, value))
    speed = (q[-1, output] - start[output]) / len(q) / servo.config.time_step
    expected = np.sign(value) * (abs(value) - BAND) / (1 - BAND) * _max_speed(servo.config,
                                                                              output)
    assert speed / expected == pytest.approx(1.0, abs=0.08)


def test_the_servos_speeds_are_the_band_to_max_speed_ramp_exactly(servo):
    """What the world hands pybullet for one command, per driven joint: speed
    (|o| - band) / (1 - band) * max speed with the command's sign, the position target one
    step ahead of where the joint is, and the tracking gain; inside the band speed 0 and the
    hold gain.  Output 1 is max speed."""
    cfg = servo.config
    spread = servo.motor.spread
    for command in ([0.04, -0.0499, 0.05, -0.0501, 0.3, -0.7, 1.0, -1.0],
                    [1e-9, 0.06, -0.06, 0.999, 0.0, -1e-9, 0.5, 0.051]):
        servo.reset()
        current = servo.motor_state[1][kernels.CURRENT].copy()
        servo.command(1, command)
        state = servo.motor_state[1]
        for j, out in enumerate(spread):
            o = command[out]
            top = _max_speed(cfg, out)
            if abs(o) < BAND:
                assert state[kernels.VELOCITY, j] == 0.0, (out, o)
                assert state[kernels.GAINS, j] == cfg.hold_gain
                continue
            speed = np.sign(o) * (abs(o) - BAND) / (1 - BAND) * top
            assert state[kernels.VELOCITY, j] == pytest.approx(speed, rel=1e-12, abs=1e-15)
            assert state[kernels.REFERENCE, j] == pytest.approx(current[j] + speed * cfg.time_step,
                                                                rel=1e-12)
            assert state[kernels.GAINS, j] == cfg.track_gain
        ones = [j for j, out in enumerate(spread) if abs(command[out]) == 1.0]
        for j in ones:
            assert abs(state[kernels.VELOCITY, j]) == pytest.approx(_max_speed(cfg, spread[j]),
                                                                    rel=1e-15)


# ------------------------------------------------------------------ torque
@pytest.fixture
def sent(monkeypatch):
    """Every TORQUE_CONTROL call the world makes to pybullet: (body, joints, forces)."""
    calls = []
    real = pybullet.setJointMotorControlArray

    def spy(body, joints, mode, *args, **kwargs):
        if mode == pybullet.TORQUE_CONTROL:
            calls.append((body, list(joints), list(kwargs["forces"])))
        return real(body, joints, mode, *args, **kwargs)

    monkeypatch.setattr(pybullet, "setJointMotorControlArray", spy)
    return calls


SMALL = [0.001, -0.01, 0.04, -0.049, 0.06, 0.3, -1.0, 1.0]


@pytest.mark.parametrize("command", [SMALL, [-v for v in SMALL[::-1]], [1e-6] * 8])
def test_the_torque_is_output_times_max_torque_small_commands_included(torque, sent, command):
    """No deadband and no scaling of its own: what reaches pybullet for each driven joint
    (both wheels of a side) is output * its kind's max torque, by ``command`` and by the
    Python step backend's step alike."""
    scale = per_kind(torque.config, "max_torque")
    want = [command[out] * scale[OUTPUT_KINDS[out]] for out in torque.motor.spread]
    torque.reset()
    torque.pause(0)
    sent.clear()
    torque.command(1, command)
    PythonStepIO(torque).physics(0, None, None)
    assert len(sent) == 2
    for body, joints, forces in sent:
        assert body == torque.robots[1] and joints == torque.driven
        assert forces == want


def test_a_torque_moves_a_joint_by_its_excess_over_friction(torque):
    """Physics, not bookkeeping: a shoulder swings in the horizontal plane, so from rest its
    displacement in 10 steps is proportional to output * max torque - friction (joint
    friction * max torque, README): the same per unit of excess at 0.15 as at 0.5.  A torque
    scaled by anything but 1, or a servo-like deadband, breaks the proportion; a command just
    below friction does not move it."""
    cfg = torque.config
    friction = cfg.joint_friction
    hold = [0.0] * 8
    hold[LIFT] = hold[OUTPUT_NAMES.index("right_torso_shoulder")] = LIFT_HOLD
    per_excess = []
    for value in (0.15, 0.2, 0.3, 0.5):
        start, q = _angles(torque, _one(SHOULDER, -value, hold), steps=10)
        per_excess.append((q[-1, SHOULDER] - start[SHOULDER]) / (value - friction))
    assert all(p < 0 for p in per_excess)  # it turns the way it is pushed
    assert max(per_excess) / min(per_excess) == pytest.approx(1.0, abs=0.04), per_excess
    start, q = _angles(torque, _one(SHOULDER, -0.8 * friction, hold), steps=10)
    assert abs(q[-1, SHOULDER] - start[SHOULDER]) < 0.05 * abs(per_excess[0]) * 0.05
