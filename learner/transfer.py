"""Grounding transfer's two choices that are not the curriculum's: how a composite word's
targets are merged from its defining words' recalls, and where a new word's input column
starts (README "Departures"; section 2.3, Fig. 3, and the Discussion)."""

from __future__ import annotations

import numpy as np

from grounding.core.names import Word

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
