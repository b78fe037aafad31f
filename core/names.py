"""The names every part shares, each defined once: stages, levels, phases, log levels, and the
paper's reported results.

A stage is a part of the curriculum (section 3); a level is how far a word is grounded from
imitation (0 basic, 1 first order, 2 second order).  Stage i trains the words of level i, so
the training stages and the levels share their names.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal, get_args

STAGES: tuple[str, ...] = ("BG", "HG1", "HG2", "TEST")  # in the order a run reaches them
TRAINING_STAGES: tuple[str, ...] = STAGES[:3]
TEST = "TEST"
LEVELS: tuple[str, ...] = TRAINING_STAGES  # level i is learned in stage i

# What an action is for: imitation (basic words), the two cycles of a grounding transfer
# (Fig. 3: recall the defining word's output, then train the new word on it), or a test.
PHASES: tuple[str, ...] = ("imitate", "recall", "transfer", "test")

# What a run writes to MCAP: every step, the trials only, or nothing.
LogLevel = Literal["steps", "trials", "off"]
LOG_LEVELS: tuple[str, ...] = get_args(LogLevel)

# Where a sweep's tasks run: the local process pool, or a Ray cluster.
ENGINES: tuple[str, ...] = ("local", "ray")

# Section 3: the final RMS posture errors at test, "averaged over the 10 replications".  The
# paper gives no numbers for the average errors (only Fig. 4's bars).
PAPER_FINAL_RMS: dict[str, float] = {"BG": 0.08, "HG1": 0.05, "HG2": 0.09}


def level_name(level: int) -> str:
    """BG, HG1, HG2 and, beyond the curriculum's stages (words taught at the prompt), HG3..."""
    return LEVELS[level] if 0 <= level < len(LEVELS) else f"HG{level}"


@dataclass(frozen=True)
class Word:
    """A word of a lexicon, as the learner holds it and as a log's lexicon record says."""

    name: str
    unit: int  # localist input unit
    level: int  # 0 basic, 1 first order, 2 second order, ...
    parts: tuple[str, ...] = ()  # defining words; empty for a basic word
    # described as "NEW is A then B": its action is A's steps followed by B's, where "A and B"
    # performs both at once
    sequence: bool = False

    @property
    def level_name(self) -> str:
        return level_name(self.level)

    @property
    def connective(self) -> str:
        return SEQUENCE if self.sequence else "and"

    @property
    def definition(self) -> str:
        return f" {self.connective} ".join(self.parts) if self.parts else "basic (imitation)"


# The word that makes a description a sequence ("REACH_AND_TAKE is ... then ...").
SEQUENCE = "then"


def segments(word: Word, words: Mapping[str, Word]) -> int:
    """How many basic actions' worth of steps ``word``'s action lasts: 1, or for a sequence
    the sum of its parts' (a sequence of sequences runs on)."""
    return sum(segments(words[p], words) for p in word.parts) if word.sequence else 1
