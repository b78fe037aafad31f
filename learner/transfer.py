"""Grounding transfer's choices that are not the curriculum's: how a composite word's targets
are merged from its defining words' recalls, which outputs each of Fig. 3's cycles teaches,
and where a new word's input column starts (README "Departures"; section 2.3, Fig. 3, and the
Discussion)."""

from __future__ import annotations

import numpy as np

from grounding.core.body import OUTPUT_NAMES
from grounding.core.names import Word
from grounding.sim.demonstrator import basic_spec

from .lexicon import Lexicon
from .network import Network


def merge(records: list[list[list[float]]]) -> list[list[float]]:
    """The Discussion's merge of the motor simulations: each output unit takes its target from
    the defining word that drives it most (largest mean |output| over the recall), judged from
    the agent's own recorded outputs only."""
    arr = np.array(records)  # (words, steps, outputs)
    drive = np.abs(arr).mean(axis=1)  # (words, outputs)
    pick = drive.argmax(axis=0)  # (outputs,)
    merged = arr[pick, :, np.arange(arr.shape[2])].T  # (steps, outputs)
    return merged.tolist()


def drives(recalls: np.ndarray, others: np.ndarray) -> np.ndarray:
    """Which outputs each defining word drives, as the learner judges from its own recall
    (``cycle_teaches`` "driven" and "strongest"): ``recalls`` (words, outputs) are the
    defining words' recalled outputs, ``others`` (known words, outputs) those of the other
    words it knows, whose median is what an output does when no word of the description moves
    it (a lift's hold against gravity, an idle wheel's zero; none known: zero).  Each output
    goes to the defining word whose recall stands farthest from there (the first, on a tie):
    a (words, outputs) mask in which every output is taught by exactly one word."""
    base = np.median(others, axis=0) if len(others) else np.zeros(recalls.shape[1])
    pick = np.abs(recalls - base).argmax(axis=0)
    return pick[None, :] == np.arange(len(recalls))[:, None]


def joint_map_masks(lexicon: Lexicon, word: Word) -> np.ndarray:
    """The oracle control (``cycle_teaches = "joint_map"``), not the learner's knowledge: each
    defining word's cycle teaches every output except those that another defining word's basic
    words move in the demonstrator's programs; a (words, outputs) mask."""
    moved = np.zeros((len(word.parts), len(OUTPUT_NAMES)), dtype=bool)
    for w, part in enumerate(word.parts):
        for basic in lexicon.basic_parts(part):
            for name in basic_spec(basic):
                moved[w, OUTPUT_NAMES.index(name)] = True
    others = moved.sum(axis=0)[None, :] - moved  # how many other defining words move it
    return others == 0


def start_from_definition(network: Network, lexicon: Lexicon, word: Word) -> None:
    """Start ``word``'s input column as its defining words': on each module's hidden units,
    the column of the defining word that drives the module's outputs most (the merge's
    choice, made per module), so that the new word begins by calling up the hidden
    activations its transfer targets come from (``new_word_start = "defining_words"``)."""
    parts = [lexicon.words[p].unit for p in word.parts]
    drive = {unit: network.forward(unit)[1] for unit in parts}  # the recall: no learning
    for outputs, hidden in network.modules():
        source = max(parts, key=lambda u: sum(abs(drive[u][i]) for i in outputs))
        network.copy_input(source, word.unit, hidden)
