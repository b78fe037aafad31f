"""The training curriculum (sections 2.3 and 3): which words each epoch of each stage teaches.

BG teaches the basic words by imitation; HG1 the first-order words by grounding transfer while
rehearsing the basic words (13 trials); HG2 the second-order words, rehearsing the BG words by
imitation and the HG1 words by their descriptions when ``rehearse_in_hg2`` is on; the test runs
every word once by name alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from grounding.config.experiment import UINT16, CurriculumConfig, ExperimentConfig
from grounding.core.config import ConfigError
from grounding.core.names import STAGES, TEST, TRAINING_STAGES, Word

from .lexicon import Lexicon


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
    if stage == TEST:
        return names
    top = TRAINING_STAGES.index(stage)  # stage i teaches the words of level i
    lowest = top if stage == "HG2" and not cfg.rehearse_in_hg2 else 0
    return [n for n in names if lowest <= lexicon.words[n].level <= top]


def check_lexicon(lexicon: Lexicon) -> None:
    if lexicon.max_level > 2:
        deep = [w.name for w in lexicon.words.values() if w.level > 2]
        raise ConfigError(f"the curriculum has stages up to HG2; {', '.join(deep)} would need "
                          "more (teach them with `grounding talk`)")
    if not lexicon.by_level(0):
        raise ConfigError("the lexicon has no basic words to ground by imitation")


def action_length_error(what: str, steps: int) -> str | None:
    """Why an action of ``steps`` control steps cannot be logged (the log's step within an
    action is a uint16), or None: for a lexicon's sequence and for one taught at the prompt."""
    if steps <= UINT16:
        return None
    return (f"{what} lasts {steps:,} control steps, more than the log's step within an action "
            f"holds ({UINT16:,}, a uint16)")


def load_lexicon(config: ExperimentConfig) -> Lexicon:
    """The lexicon a config names (the paper's by default), checked against its network and
    against the curriculum's stages."""
    lexicon = Lexicon.load(config.lexicon or None)
    if lexicon.input_units != config.network.input_units:
        raise ConfigError(f"the lexicon has {lexicon.input_units} input units but "
                          f"network.input_units is {config.network.input_units}")
    check_lexicon(lexicon)
    longest = max((lexicon.action_steps(w, config.curriculum.steps_per_action)
                   for w in lexicon.words), default=0)
    too_long = action_length_error("the lexicon's longest sequence", longest)
    if too_long:
        raise ConfigError(f"{too_long}: fewer curriculum.steps_per_action")
    steps = total_steps(lexicon, config.curriculum)
    if steps > MAX_STEPS:
        raise ConfigError(f"the curriculum makes {steps:,} control steps a replication, more "
                          f"than the log's step counter holds ({MAX_STEPS:,}, a uint32): "
                          "fewer epochs or curriculum.steps_per_action")
    return lexicon


MAX_STEPS = 2**32 - 1  # /step's step is a uint32


def epochs(cfg: CurriculumConfig) -> dict[str, int]:
    n = {"BG": cfg.bg_epochs, "HG1": cfg.hg1_epochs, "HG2": cfg.hg2_epochs, TEST: 1}
    return {stage: n[stage] for stage in STAGES}


def learning_rate(trial: Trial, cfg: CurriculumConfig) -> float:
    """Section 3: 0.05 in BG, 0.01 for the grounding transfer of HG; a basic word rehearsed by
    imitation in HG at ``hg_rehearsal_learning_rate``; the test does not learn."""
    if trial.kind == "test":
        return 0.0
    if trial.stage == "BG":
        return cfg.bg_learning_rate
    return cfg.hg_learning_rate if trial.kind == "transfer" else cfg.hg_rehearsal_learning_rate


def trial_kind(stage: str, word: Word) -> str:
    """How a trial teaches its word: a test, imitation (a basic word) or grounding transfer."""
    if stage == TEST:
        return "test"
    return "imitate" if word.level == 0 else "transfer"


def epoch_trials(stage: str, epoch: int, words: list[str], lexicon: Lexicon,
                 cfg: CurriculumConfig, rng: np.random.Generator) -> list[Trial]:
    """The trials of one epoch of ``stage`` over ``words``, shuffled from ``rng`` (one
    permutation an epoch) unless the config says not to or it is the test."""
    order = list(words)
    if cfg.shuffle_trials and stage != TEST:
        order = [order[i] for i in rng.permutation(len(order))]
    return [Trial(stage, epoch, index, word, trial_kind(stage, lexicon.words[word]))
            for index, word in enumerate(order)]


def trials(lexicon: Lexicon, cfg: CurriculumConfig, rng: np.random.Generator):
    """Every trial of a replication, in order (a generator: shuffles draw from ``rng`` as the
    run reaches them, so the stream of draws is the same however far a run gets)."""
    check_lexicon(lexicon)
    for stage, n_epochs in epochs(cfg).items():
        words = stage_words(stage, lexicon, cfg)
        for epoch in range(n_epochs):
            yield from epoch_trials(stage, epoch, words, lexicon, cfg, rng)


def steps_of(trial: Trial, lexicon: Lexicon, cfg: CurriculumConfig) -> int:
    """Control steps a trial logs: one action, or for a described word a recall per defining
    word plus its training cycle(s) (a sequence word's: one, of both recalls' length)."""
    n = cfg.steps_per_action
    own = lexicon.action_steps(trial.word, n)
    if trial.kind != "transfer":
        return own
    word = lexicon.words[trial.word]
    recalls = sum(lexicon.action_steps(p, n) for p in word.parts)
    cycles = 1 if cfg.transfer == "merge" or word.sequence else len(word.parts)
    return recalls + cycles * own


def steps_through(stage: str, lexicon: Lexicon, cfg: CurriculumConfig) -> int:
    """Control steps a replication has logged by the end of ``stage`` (where its checkpoint
    is taken): what a progress bar counts to, and where a talk session's steps go on from."""
    total = 0
    for name, n_epochs in epochs(cfg).items():
        for word in stage_words(name, lexicon, cfg):
            kind = trial_kind(name, lexicon.words[word])
            total += n_epochs * steps_of(Trial(name, 0, 0, word, kind), lexicon, cfg)
        if name == stage:
            break
    return total


def taught_through(stage: str, lexicon: Lexicon, cfg: CurriculumConfig) -> set[str]:
    """The words a replication has been taught by the end of ``stage``: those of every stage
    up to it that ran at least one epoch (a BG checkpoint knows only the basic words, although
    its lexicon holds all of them)."""
    taught: set[str] = set()
    for name, n_epochs in epochs(cfg).items():
        if name != TEST and n_epochs > 0:
            taught.update(stage_words(name, lexicon, cfg))
        if name == stage:
            break
    return taught


def total_steps(lexicon: Lexicon, cfg: CurriculumConfig) -> int:
    return steps_through(TEST, lexicon, cfg)
