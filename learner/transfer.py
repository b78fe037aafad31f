"""Grounding transfer (section 2.3.2, Fig. 3): a described word learned from its definition.

Fig. 3 runs, per defining word, a recall (the network's output for the defining word,
recorded for the action's steps without moving and without learning) and then a training
cycle, in which the new word's recorded target is that recall.  ``transfer_trial`` is that
procedure; what it leaves open is each a config value:

- ``curriculum.transfer``: "sequential" is the figure as printed; "merge" (a departure: the
  Discussion's "merge the results of the two motor simulations") runs every recall and one
  cycle whose target takes each output from the defining word that drives it (``merge``);
- ``curriculum.cycle_teaches``: which outputs each sequential cycle teaches (``taught``:
  every one, or those the cycle's own defining word drives, ``drives``, or an oracle's
  ``joint_map_masks``);
- ``curriculum.transfer_learns``: every weight, or the new word's input column alone;
- ``curriculum.new_word_start``: where a new word's input column starts
  (``start_from_definition``).

A sequence word ("X is A then B", learner/lexicon.py) is not a figure's: its one training
cycle learns, step by step, A's recall followed by B's, whatever ``curriculum.transfer`` says.

The demonstrator performs the described word only so that the action can be scored: it never
teaches (section 3: its angles "are never used by the imitator during back propagation").
"""

from __future__ import annotations

import math

import numpy as np

from grounding.core.body import OUTPUT_NAMES
from grounding.core.names import Word
from grounding.sim.demonstrator import basic_spec
from grounding.sim.stepio.base import Poses

from .action import (
    COL_HIDDEN,
    COL_OUT,
    COL_PE,
    COL_TARGET,
    COL_X,
    COL_Y,
    ActionBuffer,
    ActionScore,
    TrialContext,
)
from .lexicon import Lexicon
from .network import Network

# ``session`` below is the Session (learner/episode.py) whose actions the procedure is made of.


def transfer_trial(session, ctx: TrialContext, lr: float) -> ActionScore:
    """One transfer trial of the described word ``ctx.word`` (the module's text)."""
    lexicon, curriculum = session.lexicon, session.config.curriculum
    first = session.step
    word = lexicon.words[ctx.word]
    parts = [lexicon.words[p] for p in word.parts]
    if word.name in session.unstarted:
        session.unstarted.discard(word.name)
        start_from_definition(session.net, lexicon, word)
    own = session.transfer_learns == "word_input"
    if word.sequence:
        # the first word's recall, then the second's, learned as one action of their steps
        target = np.concatenate([
            recall(session, ctx, part.unit, cycle,
                   lexicon.action_steps(part.name, session.steps_per_action))
            for cycle, part in enumerate(parts)])
        score = session.act(ctx, word.unit, word.name, "transfer", lr, target, word_input=own)
    elif curriculum.transfer == "sequential":
        score = None
        taught = taught_outputs(session, word, parts)
        for cycle, part in enumerate(parts):
            target = recall(session, ctx, part.unit, cycle)
            if taught is not None:
                target[:, ~taught[cycle]] = math.nan  # not this cycle's to teach
            score = session.act(ctx, word.unit, word.name, "transfer", lr, target, cycle,
                                word_input=own)
    else:
        targets = [recall(session, ctx, part.unit, cycle) for cycle, part in enumerate(parts)]
        score = session.act(ctx, word.unit, word.name, "transfer", lr, merge(targets),
                            word_input=own)
    session.trial_record(ctx, "transfer", first, score)
    session.check_finite(ctx)
    return score


def recall(session, ctx: TrialContext, unit: int, cycle: int, steps: int | None = None
           ) -> np.ndarray:
    """Fig. 3's first phase: the defining word's output, recorded for each of the action's
    steps without moving and without learning (the controller's ``recall_action``: the paper's
    network gives one output for them all, the recurrent one a sequence); returns (steps, 8).
    Nothing moves, so every logged row holds the robots at rest after a reset
    (``at_rest``).  ``steps``: the recalled word's action's (a sequence's are more than
    ``curriculum.steps_per_action``)."""
    n = steps or session.steps_per_action
    row = at_rest(session, n)[0] if session.log_steps or session.net.n_proprio else None
    h, o = session.controller.recall_action(unit, n, row)
    if session.log_steps:
        still = at_rest(session, n)[1]
        action = ActionBuffer(n, h.shape[1])
        a = action.a
        a[:, :COL_OUT] = row
        a[1:, COL_OUT:COL_OUT + 8] = o
        a[1:, COL_TARGET:COL_TARGET + 8] = math.nan
        a[1:, COL_PE] = math.nan
        a[1:, COL_HIDDEN:] = h
        session.emit(action, n, ctx, "recall", unit, cycle, 0.0, still)
    else:
        session.step += n
    return o


def at_rest(session, steps: int) -> tuple[np.ndarray, Poses]:
    """Both robots' 8 angles (demonstrator, imitator) after a reset, and the poses that hold
    them there for ``steps`` steps: the same every time (the reset is exact), so read once a
    session."""
    if session.rest is None:
        w = session.world
        w.reset()
        row = np.empty(COL_OUT)
        w.read(0, row[COL_X:COL_X + 8])
        w.read(1, row[COL_Y:COL_Y + 8])
        session.rest = (row, [np.array(pose) for pose in w.poses()])
    row, poses = session.rest
    demonstrator, imitator, demonstrator_object, imitator_object = (
        np.broadcast_to(pose, (steps, 7)) for pose in poses)
    return row, Poses(imitator, imitator_object, demonstrator, demonstrator_object)


def taught_outputs(session, word: Word, parts: list[Word]) -> np.ndarray | None:
    """Which outputs each of Fig. 3's cycles teaches (``curriculum.cycle_teaches``), a
    (cycles, outputs) mask, or None for all of them.  Decided once, before the first
    cycle, from a recall (a forward pass, nothing learned) of each defining word and, for
    "driven", of every other word the agent knows of a lower level than ``word``."""
    rule = session.config.curriculum.cycle_teaches
    if rule == "all":
        return None
    if rule == "joint_map":
        return joint_map_masks(session.lexicon, word)
    n = session.steps_per_action
    rest = at_rest(session, n)[0] if session.net.n_proprio else None

    def remember(unit: int) -> list[float]:
        return session.controller.pattern(unit, n, rest)

    recalled = [remember(p.unit) for p in parts]
    known = [] if rule == "strongest" else [
        remember(w.unit) for w in session.lexicon.words.values()
        if w.level < word.level and w.name not in word.parts]
    return drives(np.array(recalled), np.array(known))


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
