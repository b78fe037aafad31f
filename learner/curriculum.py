"""The training curriculum (sections 2.3 and 3): which words each epoch of each stage teaches.

BG teaches the basic words by imitation; HG1 the first-order words by grounding transfer while
rehearsing the basic words (13 trials); HG2 the second-order words, rehearsing the BG words by
imitation and the HG1 words by their descriptions when ``rehearse_in_hg2`` is on; the test runs
every word once by name alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import ConfigError, CurriculumConfig
from .lexicon import Lexicon

STAGE_LEVEL = {"BG": 0, "HG1": 1, "HG2": 2}


@dataclass(frozen=True)
class Trial:
    stage: str  # BG, HG1, HG2, TEST
    epoch: int
    index: int
    word: str
    kind: str  # "imitate" (a basic word), "transfer" (a described word), "test"


def stage_words(stage: str, lexicon: Lexicon, cfg: CurriculumConfig) -> list[str]:
    """The words of one epoch of ``stage``, in lexicon order."""
    names = lexicon.by_unit()
    if stage == "TEST":
        return names
    top = STAGE_LEVEL[stage]
    lowest = top if stage == "HG2" and not cfg.rehearse_in_hg2 else 0
    return [n for n in names if lowest <= lexicon.words[n].level <= top]


def check_lexicon(lexicon: Lexicon) -> None:
    if lexicon.max_level > 2:
        deep = [w.name for w in lexicon.words.values() if w.level > 2]
        raise ConfigError(f"the curriculum has stages up to HG2; {', '.join(deep)} would need "
                          "more (teach them with `grounding talk`)")
    if not lexicon.by_level(0):
        raise ConfigError("the lexicon has no basic words to ground by imitation")


def epochs(cfg: CurriculumConfig) -> dict[str, int]:
    return {"BG": cfg.bg_epochs, "HG1": cfg.hg1_epochs, "HG2": cfg.hg2_epochs, "TEST": 1}


def trials(lexicon: Lexicon, cfg: CurriculumConfig, rng: np.random.Generator):
    """Every trial of a replication, in order (a generator: shuffles draw from ``rng`` as the
    run reaches them, so the stream of draws is the same however far a run gets)."""
    check_lexicon(lexicon)
    for stage, n_epochs in epochs(cfg).items():
        words = stage_words(stage, lexicon, cfg)
        for epoch in range(n_epochs):
            order = list(words)
            if cfg.shuffle_trials and stage != "TEST":
                order = [order[i] for i in rng.permutation(len(order))]
            for index, word in enumerate(order):
                if stage == "TEST":
                    kind = "test"
                elif lexicon.words[word].level == 0:
                    kind = "imitate"
                else:
                    kind = "transfer"
                yield Trial(stage, epoch, index, word, kind)


def steps_of(trial: Trial, lexicon: Lexicon, cfg: CurriculumConfig) -> int:
    """Control steps a trial logs: one action, or for a described word a recall per defining
    word plus its training cycle(s)."""
    n = cfg.steps_per_action
    if trial.kind != "transfer":
        return n
    parts = len(lexicon.words[trial.word].parts)
    cycles = 1 if cfg.transfer == "merge" else parts
    return n * (parts + cycles)


def steps_through(stage: str, lexicon: Lexicon, cfg: CurriculumConfig) -> int:
    """Control steps a replication has logged by the end of ``stage`` (where its checkpoint
    is taken): what a progress bar counts to, and where a talk session's steps go on from."""
    total = 0
    for name, n_epochs in epochs(cfg).items():
        for word in stage_words(name, lexicon, cfg):
            kind = ("test" if name == "TEST" else
                    "imitate" if lexicon.words[word].level == 0 else "transfer")
            total += n_epochs * steps_of(Trial(name, 0, 0, word, kind), lexicon, cfg)
        if name == stage:
            break
    return total


def total_steps(lexicon: Lexicon, cfg: CurriculumConfig) -> int:
    return steps_through("TEST", lexicon, cfg)
