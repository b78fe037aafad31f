"""What the operator says when a description cannot be taught as it stands
(talk/operator.py ``_check_description``): a defining word the imitator was never taught, and
an untaught word of the lexicon described again, a sequence in its own order or another.

On test_talk_replies' small untrained imitator, as tests/test_mutants_teaching.py uses it."""

from __future__ import annotations

import pytest
from test_mutants_teaching import _operator, untrained  # noqa: F401  (the fixture)

from grounding.learner.lexicon import LexiconError

TWICE = "TWICE is CLOSE_LEFT_ARM then CLOSE_RIGHT_ARM"


def test_an_untaught_basic_word_cannot_ground_a_new_one(untrained, tmp_path):  # noqa: F811
    """An imitator whose CLOSE_LEFT_ARM was never imitated (taken out of what it was taught):
    a basic word is learned in a run's BG, which the reply says."""
    with _operator(untrained, tmp_path / "a.npz") as op:
        op.taught.discard("CLOSE_LEFT_ARM")
        with pytest.raises(LexiconError) as e:
            op._check_description(op.parse("WAVE is CLOSE_LEFT_ARM and MOVE_BACKWARD"))
    assert str(e.value) == (
        f"CLOSE_LEFT_ARM has not been taught to this imitator yet (checkpoint of stage "
        f"{op.checkpoint.stage}), so it cannot ground a new word; basic words are learned by "
        "imitation in a run's BG")


def test_an_untaught_sequence_is_taught_as_it_stands_only_in_its_own_order(
        untrained, tmp_path):  # noqa: F811
    """TWICE in the lexicon (CLOSE_LEFT_ARM then CLOSE_RIGHT_ARM), not taught: described the
    same, it is that word; in the other order, the same parts are another action."""
    with _operator(untrained, tmp_path / "a.npz") as op:
        word = op.lexicon.define(op.parse(TWICE))
        assert word.sequence and not op.is_taught("TWICE")
        assert op._check_description(op.parse(TWICE)) is word
        with pytest.raises(LexiconError, match=r"^TWICE is in this run's lexicon as "
                                               r".*, not taught yet; describe it so, or choose "
                                               r"another name$"):
            op._check_description(op.parse("TWICE is CLOSE_RIGHT_ARM then CLOSE_LEFT_ARM"))
