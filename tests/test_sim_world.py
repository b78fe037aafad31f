"""Exact resets, bit-identical trajectories, and the motor interface's checks."""

import json
import subprocess
import sys

import numpy as np
import pytest

from grounding.sim.demonstrator import combined_program
from grounding.sim.motor import MotorCommandError
from grounding.sim.world import World

TRAJECTORY = """
import json, sys
import numpy as np
from grounding.sim.demonstrator import combined_program
from grounding.sim.world import World

def trajectory(world, words):
    prog = combined_program(words, 40)
    world.reset()
    out = []
    for t, cmd in enumerate(prog):
        world.angles(0), world.angles(1)
        world.command(0, cmd)
        world.command(1, -cmd * 0.5)
        world.step()
        out.append(np.concatenate([world.angles(0), world.angles(1),
                                   np.ravel(world.poses())]).tolist())
    return out
"""
exec(TRAJECTORY)  # noqa: S102 - the same function runs here and in the other process

WORDS = ["CLOSE_LEFT_ARM", "CLOSE_RIGHT_ARM", "MOVE_BACKWARD"]
GRAB = ["CLOSE_LEFT_ARM", "CLOSE_RIGHT_ARM"]


def test_same_commands_same_trajectory_after_reset_and_in_a_fresh_client():
    with World() as w:
        first = trajectory(w, WORDS)  # noqa: F821
        trajectory(w, ["LIFT_LEFT_ARM", "MOVE_FORWARD"])  # noqa: F821 - something else between
        again = trajectory(w, WORDS)  # noqa: F821
    with World() as fresh:
        other = trajectory(fresh, WORDS)  # noqa: F821
    assert first == again  # bit-identical (float equality)
    assert first == other


def test_a_reset_is_exact_after_the_arms_have_held_and_dragged_the_object():
    with World() as w:
        first = trajectory(w, GRAB + ["MOVE_FORWARD"])  # noqa: F821
        trajectory(w, GRAB + ["MOVE_BACKWARD"])  # noqa: F821 - contacts with the box, between
        again = trajectory(w, GRAB + ["MOVE_FORWARD"])  # noqa: F821
    assert first == again


def test_same_trajectory_in_another_process():
    code = TRAJECTORY + (f"\nwith World() as w: print(json.dumps(trajectory(w, {WORDS!r})))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    with World() as w:
        here = trajectory(w, WORDS)  # noqa: F821
    assert json.loads(r.stdout) == here


def test_zero_output_holds_the_posture():
    with World() as w:
        w.reset()
        start = w.angles(1)
        for _ in range(100):
            w.angles(0), w.angles(1)
            w.command(1, np.zeros(8))
            w.step()
        assert np.abs(w.angles(1) - start).max() < 0.005


@pytest.mark.parametrize("bad", [np.full(8, np.nan), np.r_[1.5, np.zeros(7)],
                                 np.r_[np.zeros(7), -1.01], [0.0, 0.0, float("nan")] + [0.0] * 5])
def test_bad_commands_are_refused(bad):
    with World() as w, pytest.raises(MotorCommandError, match=r"\[-1, 1\]"):
        w.command(1, bad)


def test_composite_programs_combine_basic_ones():
    left, right = (combined_program([w]) for w in ("CLOSE_LEFT_ARM", "CLOSE_RIGHT_ARM"))
    grab = combined_program(["CLOSE_LEFT_ARM", "CLOSE_RIGHT_ARM"])
    assert grab.shape == (100, 8)
    np.testing.assert_array_equal(grab, left + right)
    np.testing.assert_array_equal(np.sign(grab[10]), [-1, 1, -1, 1, 0, 0, 0, 0])
    assert np.all(grab[-1] == 0)  # arm pushes end before the action does: then they hold
