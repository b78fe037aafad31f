"""The demonstrator's prespecified force programs (section 2.1: "manually programmed to perform
actions ... with prespecified forces to apply to the motor joints at every time step").

A program is a (steps, 8) array of motor commands in the imitator's own output order.  The eight
basic words have fixed programs; a composite word's program combines the programs of the basic
words it is made of (the lexicon says which), so the lexicon file alone says what CARRY is.

Every basic program holds one constant command for the whole action: an arm or lift word drives
its joints at full speed into their limit, a wheel word rolls at a steady speed.  A constant
command is something the imitator's network, whose only input is the word, can reproduce.
"""

from __future__ import annotations

import numpy as np

from .body import OUTPUT_NAMES

STEPS_PER_ACTION = 100  # section 2.3.1

# Basic word -> {output name: command}.  Outputs not named stay at 0 (hold).
BASIC_PROGRAMS: dict[str, dict[str, float]] = {
    "CLOSE_LEFT_ARM": {"left_shoulder_upper_arm": -1.0, "left_upper_arm_forearm": 1.0},
    "CLOSE_RIGHT_ARM": {"right_shoulder_upper_arm": -1.0, "right_upper_arm_forearm": 1.0},
    "OPEN_LEFT_ARM": {"left_shoulder_upper_arm": 1.0, "left_upper_arm_forearm": -1.0},
    "OPEN_RIGHT_ARM": {"right_shoulder_upper_arm": 1.0, "right_upper_arm_forearm": -1.0},
    "LIFT_LEFT_ARM": {"left_torso_shoulder": 1.0},
    "LIFT_RIGHT_ARM": {"right_torso_shoulder": 1.0},
    "MOVE_FORWARD": {"left_wheels": 0.5, "right_wheels": 0.5},
    "MOVE_BACKWARD": {"left_wheels": -0.5, "right_wheels": -0.5},
}


class UnknownWordError(KeyError):
    def __str__(self) -> str:
        return str(self.args[0])


def basic_program(word: str, steps: int = STEPS_PER_ACTION) -> np.ndarray:
    try:
        spec = BASIC_PROGRAMS[word]
    except KeyError:
        raise UnknownWordError(
            f"the demonstrator has no program for {word!r}; "
            f"basic words: {', '.join(BASIC_PROGRAMS)}") from None
    command = np.zeros(len(OUTPUT_NAMES))
    for name, value in spec.items():
        command[OUTPUT_NAMES.index(name)] = value
    return np.tile(command, (steps, 1))


def combined_program(basic_words: list[str], steps: int = STEPS_PER_ACTION) -> np.ndarray:
    """The programs of several basic words performed at once: summed, kept in [-1, 1]."""
    total = np.zeros((steps, len(OUTPUT_NAMES)))
    for word in basic_words:
        total += basic_program(word, steps)
    return np.clip(total, -1.0, 1.0)
