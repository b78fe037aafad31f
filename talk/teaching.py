"""Teaching a described word at the prompt: which trials its epochs hold, and what they cost.

Section 2.3.2 teaches a new word by grounding transfer: recall each defining word's output,
then train the new word on it.  How far that reaches into the rest of the network is
``talk.transfer_learns`` (config/experiment.py TalkConfig; docs/INTERFERENCE.md measures both):

- ``word_input`` (the default): the transfer trial changes the new word's own input column
  and nothing else.  No weight another word uses moves, so each epoch is the new word's trial
  alone: rehearsing the others would only be imitation at the HG rate nudging weights that the
  teaching left alone.
- ``all`` (section 2.2 as printed): every weight and bias learns, and each epoch rehearses
  every taught word as the curriculum's HG epochs do (basic words by imitation, described
  words by their descriptions), shuffled from the run's generator.

A word new to the imitator starts, by default, from its defining words' columns
(``talk.new_word_start = "defining_words"``, module by module), not from the random column the
network was initialised with: from a random start the column alone reaches a wheel pair's
target only very slowly.  Either way every other taught word is performed before and after,
so the reply can say which words are off and why.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

from grounding.core.names import Word
from grounding.learner.curriculum import epoch_trials, learning_rate

from .results import Teaching

if TYPE_CHECKING:
    from .operator import Operator


def teaching_stage(word: Word) -> str:
    """The stage a taught word's epochs are logged under, by its level."""
    return "HG1" if word.level <= 1 else "HG2"


def epoch_words(word: str, taught: list[str], learns: str) -> list[str]:
    """The words of one teaching epoch: the new word alone when nothing else can move, else
    every taught word (the new one among them)."""
    return [word] if learns == "word_input" else list(taught)


def teach(op: Operator, word: Word, n_epochs: int, progress, should_stop,
          new: bool = False) -> Teaching:
    """``n_epochs`` epochs of ``word`` on ``op``'s imitator, the other taught words performed
    before and after.  ``new``: the imitator was never taught the word (its column starts
    as talk.new_word_start says).  ``progress(done, asked)`` and ``should_stop()`` as
    Operator.describe."""
    stage = teaching_stage(word)
    learns = op.config.talk.transfer_learns
    op.taught.add(word.name)
    names = [w.name for w in op.words() if w.name in op.taught]
    others = [n for n in names if n != word.name]
    before = [op.perform(n) for n in others]
    if new and op.config.talk.new_word_start == "defining_words":
        op.session.unstarted.add(word.name)  # started at its first transfer trial
    started, cpu = time.perf_counter(), time.process_time()
    trials = done = 0
    stopped = False
    if progress is not None:
        progress(0, n_epochs)
    cur = op.config.curriculum
    for _ in range(n_epochs):
        epoch = op.epochs_logged[stage]
        for trial in epoch_trials(stage, epoch % 65536, epoch_words(word.name, names, learns),
                                  op.lexicon, cur, op.rng):
            if should_stop is not None and should_stop():
                stopped = True
                break
            op.session.trial(trial, learning_rate(trial, cur))
            trials += 1
        op.epochs_logged[stage] += 1
        if stopped:
            break
        done += 1
        if progress is not None:
            progress(done, n_epochs)
    seconds, cpu = time.perf_counter() - started, time.process_time() - cpu
    result = op.perform(word.name)
    retained = [op.perform(n) for n in others]
    return Teaching(word, stage, learns, n_epochs, done, trials, seconds, cpu, stopped, result,
                    before, retained)
