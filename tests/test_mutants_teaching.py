"""Teaching a word at the prompt (talk/teaching.py ``teach``, talk/operator.py ``_teach``): where
a word's input column starts, the epoch numbers its trials carry, and what the record says the
epochs cost.

Written for the mutation run (bench/mutation.py, docs/TESTING.md), on test_talk_replies' small
untrained imitator (8-step actions, its 8 basic words and GRAB taught; the default ``[talk]``:
word_input, defining_words), each operator on a fresh copy of its checkpoint, without a log.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
import test_talk_replies as replies

from grounding.learner.checkpoint import Checkpoint
from grounding.learner.transfer import start_from_definition
from grounding.talk import teaching
from grounding.talk.conversation import teaching_text
from grounding.talk.operator import Operator

WAVE = "WAVE is LIFT_LEFT_ARM and MOVE_BACKWARD"
FIELDS = ("w_in", "b_hidden", "w_out", "b_out")

untrained = replies.checkpoint  # the module-scoped fixture, under this name here


def _operator(checkpoint: Checkpoint, path, **talk) -> Operator:
    """An operator on a private copy of ``checkpoint`` (the operator changes its network)."""
    fresh = Checkpoint.load(checkpoint.save(path))
    return Operator(fresh, source=str(path), talk=talk or None)


def _weights(op: Operator) -> dict[str, bytes]:
    w = op.network.weights()
    return {f: getattr(w, f).tobytes() for f in FIELDS}


def test_a_word_described_at_the_prompt_starts_from_its_defining_words(untrained, tmp_path):
    """``describe`` teaches a new word (talk.new_word_start = defining_words): after one epoch
    the imitator is, bit for bit, the one whose WAVE column was set by
    ``start_from_definition`` by hand and then taught that epoch as a word it already has.  A
    describe that taught WAVE as known would go on from the column it was initialised with,
    which differs (checked here too)."""
    with _operator(untrained, tmp_path / "a.npz") as op:
        op.describe(op.parse(WAVE), epochs=1)
        described = _weights(op)
    with _operator(untrained, tmp_path / "b.npz") as op:
        word = op.lexicon.define(op.parse(WAVE))
        initial = op.network.weights().w_in.copy()
        start_from_definition(op.network, op.lexicon, word)
        assert not np.array_equal(op.network.weights().w_in, initial)
        teaching.teach(op, word, 1, None, None, new=False)
        assert _weights(op) == described


def test_a_described_word_is_started_at_its_first_trial_not_before(untrained, tmp_path):
    """0 epochs of a new word change no weight, and leave the word waiting for its start
    (``session.unstarted``), so the next teaching starts it: ``describe`` then ``:teach`` of
    1 epoch is the imitator of ``describe`` with 1 epoch."""
    with _operator(untrained, tmp_path / "a.npz") as op:
        before = _weights(op)
        op.describe(op.parse(WAVE), epochs=0)
        assert _weights(op) == before and op.session.unstarted == {"WAVE"}
        op.teach("WAVE", 1)
        again = _weights(op)
    with _operator(untrained, tmp_path / "b.npz") as op:
        op.describe(op.parse(WAVE), epochs=1)
        assert _weights(op) == again


@pytest.mark.parametrize("start, waiting", [("defining_words", {"GRAB"}), ("random", set())])
def test_a_new_word_waits_for_its_defining_words_start_only_when_asked(untrained, tmp_path,
                                                                       start, waiting):
    """``teach(new=True)`` marks the word to start from its defining words at its first trial
    when talk.new_word_start says defining_words, and not when it says random (the column it
    has is the start); 0 epochs change no weight either way."""
    with _operator(untrained, tmp_path / "cp.npz", new_word_start=start) as op:
        before = _weights(op)
        t = teaching.teach(op, op.lexicon.words["GRAB"], 0, None, None, new=True)
        assert op.session.unstarted == waiting
        assert (t.epochs_done, t.trials) == (0, 0) and _weights(op) == before


def test_teach_by_default_goes_on_from_the_column_the_word_has(untrained, tmp_path):
    """``teach`` without ``new`` is a word the imitator was taught already (GRAB): nothing
    waits for a start, and one epoch is bit for bit the operator's ``:teach GRAB 1``.  Had the
    default restarted GRAB from its defining words, its column would differ (the untrained
    network's GRAB column is not its defining words')."""
    with _operator(untrained, tmp_path / "a.npz") as op:
        op.teach("GRAB", 1)
        known = _weights(op)
    with _operator(untrained, tmp_path / "b.npz") as op:
        teaching.teach(op, op.lexicon.words["GRAB"], 0, None, None)
        assert op.session.unstarted == set()
        teaching.teach(op, op.lexicon.words["GRAB"], 1, None, None)
        assert _weights(op) == known
    with _operator(untrained, tmp_path / "c.npz") as op:
        grab = op.lexicon.words["GRAB"]
        start_from_definition(op.network, op.lexicon, grab)
        teaching.teach(op, grab, 1, None, None)
        assert _weights(op) != known


def test_an_epoch_past_65535_is_numbered_from_0_again(untrained, tmp_path, monkeypatch):
    """A trial's epoch is the log's 16-bit field: the session's HG1 epochs 65,538 and 65,539
    are trials of epochs 65538 % 65536 = 2 and 3 (whole numbers), and the count of epochs
    logged goes on past the wrap (a spy on ``session.trial`` records each trial)."""
    with _operator(untrained, tmp_path / "cp.npz") as op:
        seen = []
        trial = op.session.trial

        def spy(t, lr):
            seen.append(t.epoch)
            return trial(t, lr)

        monkeypatch.setattr(op.session, "trial", spy)
        op.epochs_logged["HG1"] = 65536 + 2
        op.teach("GRAB", 2)
        assert seen == [2, 3] and all(type(e) is int for e in seen)
        assert op.epochs_logged == {"HG1": 65536 + 4, "HG2": 0}


def test_a_teaching_says_the_wall_and_cpu_time_of_its_epochs(untrained, tmp_path,
                                                             monkeypatch):
    """With a clock whose wall time reads 100.0 then 103.5 and whose CPU time reads 50.0 then
    52.25 around the epochs, the record says 3.5 s and 2.25 CPU s (end minus start) and that
    it was not stopped (False, as a script's row of it says), and the reply says
    "1 epoch, 1 trial on GRAB's own input weights, 3.5 s"."""
    wall, cpu = iter([100.0, 103.5]), iter([50.0, 52.25])
    clock = SimpleNamespace(perf_counter=lambda: next(wall), process_time=lambda: next(cpu))
    with _operator(untrained, tmp_path / "cp.npz") as op:
        monkeypatch.setattr(teaching, "time", clock)
        t = op.teach("GRAB", 1)
        tolerance = op.tolerance
    assert t.seconds == 3.5 and t.cpu_seconds == 2.25
    assert t.stopped is False and (t.epochs_done, t.trials) == (1, 1)
    first = teaching_text(t, tolerance, again=True).splitlines()[0]
    assert first.startswith("taught GRAB (HG1, input unit ")
    assert first.endswith(": 1 epoch, 1 trial on GRAB's own input weights, 3.5 s")
