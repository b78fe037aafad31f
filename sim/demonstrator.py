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

from grounding.config.sim import SimConfig
from grounding.core.errors import GroundingError

from .body import OUTPUT_KINDS, OUTPUT_NAMES

STEPS_PER_ACTION = 100  # section 2.3.1

# Basic word -> direction of the push per output (closing swings the upper arm in and bends
# the forearm in).  Outputs not named stay at 0 (hold).  How hard and how long each kind of
# joint is pushed is SimConfig's push_* fields.
BASIC_PROGRAMS: dict[str, dict[str, float]] = {
    "CLOSE_LEFT_ARM": {"left_shoulder_upper_arm": -1, "left_upper_arm_forearm": 1},
    "CLOSE_RIGHT_ARM": {"right_shoulder_upper_arm": -1, "right_upper_arm_forearm": 1},
    "OPEN_LEFT_ARM": {"left_shoulder_upper_arm": 1, "left_upper_arm_forearm": -1},
    "OPEN_RIGHT_ARM": {"right_shoulder_upper_arm": 1, "right_upper_arm_forearm": -1},
    "LIFT_LEFT_ARM": {"left_torso_shoulder": 1},
    "LIFT_RIGHT_ARM": {"right_torso_shoulder": 1},
    "MOVE_FORWARD": {"left_wheels": 1, "right_wheels": 1},
    "MOVE_BACKWARD": {"left_wheels": -1, "right_wheels": -1},
}


def _shape(kind: str, config: SimConfig) -> tuple[float, float]:
    """(peak command, fraction of the action pushed) for a kind of joint."""
    if kind == "wheel":
        return config.push_peak_wheel, config.push_length_wheel
    if kind == "lift":
        return config.push_peak_lift, config.push_length_arm
    return config.push_peak_arm, config.push_length_arm


def _push(steps: int, fraction: float) -> np.ndarray:
    """A half sine over the first ``fraction`` of the steps, 0 after."""
    length = max(1, int(round(steps * fraction)))
    t = np.arange(steps)
    return np.where(t < length, np.sin(np.pi * (t + 0.5) / length), 0.0)


class UnknownWordError(GroundingError):
    """A word the demonstrator has no program for."""


def basic_spec(word: str) -> dict[str, float]:
    """Which outputs a basic word moves, and which way (+1, -1)."""
    try:
        return BASIC_PROGRAMS[word]
    except KeyError:
        raise UnknownWordError(
            f"the demonstrator has no program for {word!r}; "
            f"basic words: {', '.join(BASIC_PROGRAMS)}") from None


def basic_program(word: str, steps: int = STEPS_PER_ACTION,
                  config: SimConfig | None = None) -> np.ndarray:
    config = config or SimConfig()
    spec = basic_spec(word)
    program = np.zeros((steps, len(OUTPUT_NAMES)))
    for name, sign in spec.items():
        i = OUTPUT_NAMES.index(name)
        peak, fraction = _shape(OUTPUT_KINDS[i], config)
        program[:, i] = sign * peak * _push(steps, fraction)
    return program


def combined_program(basic_words: list[str], steps: int = STEPS_PER_ACTION,
                     config: SimConfig | None = None) -> np.ndarray:
    """The programs of several basic words performed at once: summed, kept in [-1, 1]."""
    total = np.zeros((steps, len(OUTPUT_NAMES)))
    for word in basic_words:
        total += basic_program(word, steps, config)
    return np.clip(total, -1.0, 1.0)
