"""What the operator hands back: a word performed, and a word taught with what it cost.

Plain records, apart from the operator that fills them and the conversation that words them,
so that a script (studies/interference.py) reads the same facts the prompt prints.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from grounding.core.names import Word
from grounding.learner.episode import ActionSummary


@dataclass
class Performance:
    """A word performed by name: the paper's two posture errors and what moved."""

    word: str
    level: str
    final_rms: float
    average_rms: float
    success: bool  # every joint within the config's success_tolerance at the last step
    taught: bool  # False: the word is in the lexicon but this imitator was never taught it
    final_joint_errors: dict[str, float]  # demonstrator - imitator per joint, last step
    imitator: ActionSummary  # what each robot did (sim/perform.py, as `grounding demo` says)
    demonstrator: ActionSummary


@dataclass
class Teaching:
    """A word learned from a description, and how well every word is executed afterwards."""

    word: Word
    stage: str  # HG1 or HG2: the stage code its epochs are logged under
    learns: str  # talk.transfer_learns: "word_input" (its own input column) or "all"
    epochs_asked: int
    epochs_done: int  # whole epochs; fewer than asked only if stopped
    trials: int
    seconds: float  # wall time of the epochs
    cpu_seconds: float  # this process's CPU time over the same epochs (the machine may be busy)
    stopped: bool
    result: Performance  # the new word, tested by its name alone
    before: list[Performance] = field(default_factory=list)  # the other words, before
    retained: list[Performance] = field(default_factory=list)  # the same words, after

    @property
    def rehearsed(self) -> bool:
        """Whether the epochs rehearsed the other words (only when they could be disturbed)."""
        return self.learns == "all"

    @property
    def forgotten(self) -> list[str]:
        """Words executed successfully before the teaching and not after it."""
        was = {p.word for p in self.before if p.success}
        return [p.word for p in self.retained if p.word in was and not p.success]

    @property
    def off_before(self) -> list[str]:
        """Words already off before the teaching and still off after it."""
        was = {p.word for p in self.before if not p.success}
        return [p.word for p in self.retained if p.word in was and not p.success]

    @property
    def moved(self) -> list[str]:
        """Words whose performance differs at all from before the teaching (the same weights
        in the same deterministic world perform exactly alike, so none under word_input)."""
        was = {p.word: (p.final_rms, p.average_rms) for p in self.before}
        return [p.word for p in self.retained if was.get(p.word) != (p.final_rms, p.average_rms)]
