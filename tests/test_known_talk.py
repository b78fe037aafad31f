"""Teaching and keeping at the prompt (talk/teaching.py, talk/operator.py) against answers known
without the operator: 0 epochs change no weight, a word taught again goes on from the column it
has (1 + 1 epochs are 2 epochs), and ``:save`` keeps the session's generator as it stands, so
a session from the saved checkpoint draws what this one would have drawn next.

Each test talks to its own copy of the smoke run (conftest ``run``), without a log.
"""

from __future__ import annotations

import numpy as np

from grounding.learner.checkpoint import Checkpoint
from grounding.talk.conversation import Conversation
from grounding.talk.operator import Operator

WAVE = "WAVE is LIFT_LEFT_ARM and MOVE_BACKWARD"
FIELDS = ("w_in", "b_hidden", "w_out", "b_out")


def _weights(op: Operator) -> dict[str, bytes]:
    w = op.network.weights()
    return {f: getattr(w, f).tobytes() for f in FIELDS}


def test_teaching_a_word_again_for_0_epochs_leaves_every_weight_unchanged(run):
    with Operator.open(run, stage="HG1", epochs=1, log=False) as op:
        op.describe(op.parse(WAVE))
        before, state = _weights(op), op.rng.bit_generator.state
        t = op.teach("WAVE", 0)
        assert (t.epochs_asked, t.epochs_done, t.trials) == (0, 0, 0)
        assert _weights(op) == before and op.rng.bit_generator.state == state
        # and the next teaching goes on from there as if the empty one had not happened
        op.teach("WAVE", 1)
        after = _weights(op)
    with Operator.open(run, stage="HG1", epochs=2, log=False) as op:
        op.describe(op.parse(WAVE))
        assert _weights(op) == after


def test_a_word_taught_again_goes_on_from_its_own_column(run):
    """Taught 1 epoch and then 1 more: the imitator of 2 epochs at once, bit for bit (a second
    teaching that restarted the column from the defining words would differ)."""
    with Operator.open(run, stage="HG1", log=False) as op:
        op.describe(op.parse(WAVE), epochs=1)
        once = _weights(op)
        op.teach("WAVE", 1)
        twice = _weights(op)
    with Operator.open(run, stage="HG1", log=False) as op:
        op.describe(op.parse(WAVE), epochs=2)
        assert _weights(op) == twice
    assert twice["w_in"] != once["w_in"]
    assert {f for f in FIELDS if twice[f] != once[f]} == {"w_in"}  # word_input: its column


def test_save_keeps_the_sessions_generator_as_it_stands(run, tmp_path):
    """Rehearsal (transfer_learns = all) shuffles every epoch from the session's generator, so
    after a teaching it is no longer the loaded checkpoint's; the saved checkpoint holds the
    session's, and a session from it teaches exactly what this one teaches next."""
    talk = {"transfer_learns": "all"}
    saved = tmp_path / "after.npz"
    with Operator.open(run, stage="HG1", epochs=1, log=False, talk=talk) as op:
        loaded = op.checkpoint.rng_state
        op.describe(op.parse(WAVE))
        state = op.rng.bit_generator.state
        assert state != loaded
        reply = Conversation(op).handle(f":save {saved}")
        assert reply.ok, reply.text
        op.teach("WAVE", 1)
        went_on = _weights(op)
    cp = Checkpoint.load(saved)
    assert cp.rng_state == state
    same = np.random.default_rng()
    same.bit_generator.state = state
    assert cp.rng().random(3).tolist() == same.random(3).tolist()
    with Operator.open(saved, epochs=1, log=False, talk=talk) as again:
        assert again.rng.bit_generator.state == state
        again.teach("WAVE", 1)
        assert _weights(again) == went_on


def test_save_keeps_the_run_the_checkpoint_came_from(run, tmp_path):
    from dataclasses import replace

    from grounding.talk.operator import find_checkpoint

    marked = replace(Checkpoint.load(find_checkpoint(run, stage="HG1")), run_id="run-abc")
    marked.save(tmp_path / "marked.npz")
    with Operator.open(tmp_path / "marked.npz", epochs=1, log=False) as op:
        saved = op.save(tmp_path / "again.npz")
    assert Checkpoint.load(saved).run_id == "run-abc"
