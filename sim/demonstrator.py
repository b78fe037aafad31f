"""The demonstrator's prespecified force programs (section 2.1: "manually programmed to perform
actions ... with prespecified forces to apply to the motor joints at every time step").

A program is a (steps, 8) array of motor commands in the imitator's own output order.  The eight
basic words have fixed programs; a composite word's program combines the programs of the basic
words it is made of (the lexicon says which), so the lexicon file alone says what CARRY is.

Every basic program is one smooth push, a half sine of force: an arm or lift word pushes its
joints over the first 70 % of the action, hard enough to reach their limit before the push
ends, and then holds them there; a wheel word rolls out one smooth stroke over the whole
action.  The imitator's network, whose only input is the word, can only answer with a
steady command; it can reach the same final posture (the limit; the same distance rolled)
but not follow the bell-shaped trajectory, which is why the paper's average posture error
stays above its final error (section 3).
"""

from __future__ import annotations

import numpy as np

from .body import OUTPUT_NAMES

STEPS_PER_ACTION = 100  # section 2.3.1

# Basic word -> peak command per output.  Outputs not named stay at 0 (hold).
BASIC_PROGRAMS: dict[str, dict[str, float]] = {
    "CLOSE_LEFT_ARM": {"left_shoulder_upper_arm": -0.8, "left_upper_arm_forearm": 0.8},
    "CLOSE_RIGHT_ARM": {"right_shoulder_upper_arm": -0.8, "right_upper_arm_forearm": 0.8},
    "OPEN_LEFT_ARM": {"left_shoulder_upper_arm": 0.8, "left_upper_arm_forearm": -0.8},
    "OPEN_RIGHT_ARM": {"right_shoulder_upper_arm": 0.8, "right_upper_arm_forearm": -0.8},
    "LIFT_LEFT_ARM": {"left_torso_shoulder": 1.0},
    "LIFT_RIGHT_ARM": {"right_torso_shoulder": 1.0},
    "MOVE_FORWARD": {"left_wheels": 0.8, "right_wheels": 0.8},
    "MOVE_BACKWARD": {"left_wheels": -0.8, "right_wheels": -0.8},
}
# Fraction of the action over which each kind of word pushes (the rest holds).
PUSH_LENGTH = {"wheels": 1.0, "default": 0.7}


def _push(steps: int, fraction: float) -> np.ndarray:
    """A half sine over the first ``fraction`` of the steps, 0 after."""
    length = max(1, int(round(steps * fraction)))
    t = np.arange(steps)
    return np.where(t < length, np.sin(np.pi * (t + 0.5) / length), 0.0)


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
    program = np.zeros((steps, len(OUTPUT_NAMES)))
    for name, peak in spec.items():
        kind = "wheels" if name.endswith("wheels") else "default"
        program[:, OUTPUT_NAMES.index(name)] = peak * _push(steps, PUSH_LENGTH[kind])
    return program


def combined_program(basic_words: list[str], steps: int = STEPS_PER_ACTION) -> np.ndarray:
    """The programs of several basic words performed at once: summed, kept in [-1, 1]."""
    total = np.zeros((steps, len(OUTPUT_NAMES)))
    for word in basic_words:
        total += basic_program(word, steps)
    return np.clip(total, -1.0, 1.0)
