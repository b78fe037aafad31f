"""The torque motor (sim.motor = "torque"): the paper's "force applied to the joint", as printed.

An output is output * max torque for one physics step; gravity, friction and the joint stops are
the engine's.  These tests hold the physical claims the config comments make.
"""

import numpy as np
import pytest

from grounding.config.sim import SimConfig
from grounding.sim.body import OUTPUT_NAMES
from grounding.sim.perform import record
from grounding.sim.world import World

LIFT_HOLD = 0.165  # of 25 N m: holds a level arm against gravity (4.1 N m) within friction


def _command(**outputs: float) -> list[float]:
    command = [0.0] * 8
    command[OUTPUT_NAMES.index("left_torso_shoulder")] = LIFT_HOLD
    command[OUTPUT_NAMES.index("right_torso_shoulder")] = LIFT_HOLD
    for name, value in outputs.items():
        command[OUTPUT_NAMES.index(name)] = value
    return command


@pytest.fixture(scope="module")
def world():
    with World(SimConfig(motor="torque")) as w:
        yield w


def _angles(world, command, steps=100) -> np.ndarray:
    return np.array(record(world, 1, np.tile(command, (steps, 1))).angles)


def test_an_unpowered_lift_falls_under_gravity(world):
    q = _angles(world, [0.0] * 8)
    lift = OUTPUT_NAMES.index("left_torso_shoulder")
    assert q[-1, lift] < -0.3  # no hidden hold: gravity is a load the network must carry


def test_a_steady_hold_keeps_the_posture(world):
    q = _angles(world, _command())
    assert np.abs(q[-1] - q[0]).max() < 0.01  # no creep of the arms (10 solver iterations)


def test_a_torque_above_friction_moves_an_idle_joint_and_below_it_does_not(world):
    elbow = OUTPUT_NAMES.index("left_upper_arm_forearm")
    below = _angles(world, _command(left_upper_arm_forearm=0.05))  # 0.5 N m < 1 N m friction
    above = _angles(world, _command(left_upper_arm_forearm=0.3))
    assert abs(below[-1, elbow] - below[0, elbow]) < 0.01
    assert above[-1, elbow] - above[0, elbow] > 0.5


@pytest.mark.parametrize("upper,forearm", [(1.0, -1.0), (-1.0, 1.0), (0.5, -0.5), (-0.7, 0.7)])
def test_the_engines_stops_hold_a_joint_pressed_into_them(world, upper, forearm):
    """Both joints of one arm at their stops at once, pushed at up to full torque: with
    pybullet's split impulse on, such a stop gives by up to 0.13 rad and creeps on; without it
    (the torque world) it holds once the joint has arrived."""
    command = _command(right_shoulder_upper_arm=upper, right_upper_arm_forearm=forearm)
    q = _angles(world, command)
    for name in ("right_shoulder_upper_arm", "right_upper_arm_forearm"):
        i = OUTPUT_NAMES.index(name)
        lo, hi = world.output_limits[i]
        past = np.maximum(lo - q[:, i], q[:, i] - hi)
        assert past[-1] < 0.01, (name, past[-1])  # at rest against the stop
        # arriving at speed the stop gives for a few steps (measured: up to 0.095 rad)
        assert past.max() < 0.12, (name, past.max())


def test_a_sides_two_wheels_turn_together(world):
    world.reset()
    world.pause(0)
    command = _command(left_wheels=0.3, right_wheels=0.3)
    for _ in range(100):
        world.angles_list(1)
        world.command(1, command)
        world.step()
    q = world.all_angles(1)
    assert abs(q["wheel_front_left"] - q["wheel_back_left"]) < 0.01
    assert abs(q["wheel_front_right"] - q["wheel_back_right"]) < 0.01
    assert q["wheel_front_left"] > 1.0


def test_the_axle_makes_the_two_sides_one_drive(world):
    """sim.wheel_axle: with the sides geared together, the wheel pair's force can be split
    any way between them and the robot still rolls straight; without it, the same split (all
    of it on the left) turns the robot and the sides roll unevenly once a box is pushed."""
    left, right = OUTPUT_NAMES.index("left_wheels"), OUTPUT_NAMES.index("right_wheels")
    lopsided = _command(left_wheels=0.5, right_wheels=0.0, left_shoulder_upper_arm=-0.3,
                        left_upper_arm_forearm=0.3)  # PUSH_LEFT's arm, all force on the left
    q = _angles(world, lopsided)
    assert abs(q[-1, left] - q[-1, right]) > 0.3
    with World(SimConfig(motor="torque", wheel_axle=True)) as axled:
        q = _angles(axled, lopsided)
    assert abs(q[-1, left] - q[-1, right]) < 0.05 and q[-1, left] > 1.0  # the gear gives a little


def test_a_command_outside_the_range_is_refused(world):
    from grounding.sim.motor import MotorCommandError

    with pytest.raises(MotorCommandError):
        world.command(1, [0.0] * 7 + [1.5])
    with pytest.raises(MotorCommandError):
        world.command(1, [0.0] * 7 + [float("nan")])
