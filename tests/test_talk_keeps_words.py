"""Issue 15: a word taught at the prompt costs the robot none of the words it knew.

The robot is the learning fixture (``--preset learning``: CLOSE_LEFT_ARM, CLOSE_RIGHT_ARM,
MOVE_FORWARD, GRAB, CARRY, every one learned).  PUSH_LEFT = CLOSE_LEFT_ARM + MOVE_FORWARD is
taught at the prompt with the config's 20 epochs.  Under the default (``talk.transfer_learns =
"word_input"``, ``talk.new_word_start = "defining_words"``) every known word is kept, exactly;
under section 2.2's rule ("all", with rehearsal, from a random column) the same teaching loses
the forward-rolling words, which is what the first test would catch if the remedy were
switched off (docs/INTERFERENCE.md).
"""

from dataclasses import replace

import numpy as np
import pytest
import talk_support
from conftest import trained

from grounding.config.experiment import ExperimentConfig, load_config
from grounding.learner.curriculum import Trial, load_lexicon
from grounding.learner.episode import Session
from grounding.learner.network import Network
from grounding.learner.replication import open_world
from grounding.learner.transfer import start_from_definition
from grounding.talk.conversation import teaching_text
from grounding.talk.operator import Operator

DESCRIPTION = "PUSH_LEFT is CLOSE_LEFT_ARM and MOVE_FORWARD"
SHARED = ("b_hidden", "w_out", "b_out")
PAPER = {"transfer_learns": "all", "new_word_start": "random"}


@pytest.fixture(scope="session")
def learning_run(tmp_path_factory):
    return trained(tmp_path_factory, "learning")


def _teach(run, tmp_path, talk=None):
    with Operator.open(talk_support.copy_run(run, tmp_path), log=False, talk=talk) as op:
        before = op.network.weights()
        t = op.describe(op.parse(DESCRIPTION))
        return t, before, op.network.weights(), op.tolerance


def test_a_word_taught_at_the_prompt_keeps_every_word_the_robot_knew(learning_run, tmp_path):
    t, before, after, tolerance = _teach(learning_run, tmp_path)
    assert len(t.before) == 5 and all(p.success for p in t.before)  # it knew all five
    assert t.result.success  # the new word is learned ...
    assert t.forgotten == [] and all(p.success for p in t.retained)  # ... and none is lost,
    assert t.moved == []  # nor moved at all: the same weights perform exactly alike
    for group in SHARED:
        assert np.array_equal(getattr(before, group), getattr(after, group)), group
    others = [j for j in range(before.w_in.shape[1]) if j != t.word.unit]
    assert np.array_equal(before.w_in[:, others], after.w_in[:, others])
    assert t.trials == t.epochs_done == 20  # the new word's trials alone: nothing to rehearse
    text = teaching_text(t, tolerance)
    assert "20 trials on PUSH_LEFT's own input weights" in text
    assert "other words within 0.1 rad: 5/5 after, 5/5 before; none moved" in text
    # were the new word off, the reply would say where, beside its defining words' own errors
    errors = dict(t.result.final_joint_errors, left_wheels=0.15)
    off = replace(t, result=replace(t.result, success=False, final_joint_errors=errors))
    mf = next(p for p in t.before if p.word == "MOVE_FORWARD").final_joint_errors["left_wheels"]
    assert ("PUSH_LEFT is still off; its defining words themselves, where it is off: "
            "left_wheels: CLOSE_LEFT_ARM ") in teaching_text(off, tolerance)
    assert f"MOVE_FORWARD {mf:+.2f} rad" in teaching_text(off, tolerance)
    talk = ExperimentConfig().talk  # the prompt's defaults
    assert (talk.transfer_learns, talk.new_word_start) == ("word_input", "defining_words")


def test_the_papers_rule_loses_known_words_in_the_same_teaching(learning_run, tmp_path):
    """Without the remedy the first test fails: the same teaching, every weight learning and
    every word rehearsed in every epoch, leaves the forward-rolling words off."""
    t, *_ = _teach(learning_run, tmp_path, talk=PAPER)
    assert t.result.success and t.trials == 20 * 6
    assert "MOVE_FORWARD" in t.forgotten
    text = teaching_text(t, 0.1)
    assert "lost for now: " in text and "rehearsed in every epoch" in text


def test_a_training_transfer_can_learn_on_the_words_input_column_alone():
    """curriculum.transfer_learns = "word_input" (off by default): a transfer trial changes
    the described word's input column and nothing else; "all" changes the shared weights."""
    changed = {}
    for learns in ("all", "word_input"):
        config = load_config(overrides={"curriculum": {"steps_per_action": 10,
                                                       "transfer_learns": learns}})
        assert ExperimentConfig().curriculum.transfer_learns == "all"
        lexicon = load_lexicon(config)
        net = Network.initial(np.random.default_rng(0))
        before = net.weights()
        with open_world(config) as world:
            Session(world, net, lexicon, config).trial(
                Trial("HG1", 0, 0, "GRAB", "transfer"), 0.01)
        after = net.weights()
        changed[learns] = {g for g in ("w_in", *SHARED)
                           if not np.array_equal(getattr(before, g), getattr(after, g))}
        cols = np.nonzero(np.any(before.w_in != after.w_in, axis=0))[0].tolist()
        assert cols == [lexicon.words["GRAB"].unit]
    assert changed == {"all": {"w_in", *SHARED}, "word_input": {"w_in"}}


def test_a_new_word_starts_by_calling_up_its_defining_words_hidden_activations():
    """talk.new_word_start = "defining_words": on each module, the new word's column starts as
    that of the defining word driving the module most, so it begins with that word's hidden
    activations and outputs there (modular: each pair hangs on its own two hidden units)."""
    config = ExperimentConfig()
    lexicon = load_lexicon(config)
    net = Network.initial(np.random.default_rng(3))
    word = lexicon.define(lexicon.parse("WAVE is LIFT_LEFT_ARM and MOVE_BACKWARD"))
    assert [hidden for _, hidden in net.modules()] == [[0, 1], [2, 3], [4, 5], [6, 7]]
    lift, back = (lexicon.words[n].unit for n in ("LIFT_LEFT_ARM", "MOVE_BACKWARD"))
    outs = {u: net.forward(u) for u in (lift, back)}
    start_from_definition(net, lexicon, word)
    h, o = net.forward(word.unit)
    for outputs, hidden in net.modules():
        source = max((lift, back), key=lambda u: sum(abs(outs[u][1][i]) for i in outputs))
        assert [h[k] for k in hidden] == [outs[source][0][k] for k in hidden]
        assert [o[i] for i in outputs] == [outs[source][1][i] for i in outputs]


def test_the_column_step_is_backprops_own_step_on_the_column_and_nothing_else():
    full, column = (Network.initial(np.random.default_rng(4)) for _ in range(2))
    before = full.weights()
    h, o = full.forward(5)
    target = [0.4, -0.3, 0.2, 0.0, -0.6, 0.5, 0.3, -0.2]
    full.backward(5, h, o, target, 0.01)
    column.backward_input(5, h, o, target, 0.01)
    a, b = full.weights(), column.weights()
    assert np.array_equal(a.w_in, b.w_in)  # the same step on the column, to the bit
    assert not np.array_equal(a.w_in[:, 5], before.w_in[:, 5])
    for group in SHARED:
        assert np.array_equal(getattr(b, group), getattr(before, group)), group
        assert not np.array_equal(getattr(a, group), getattr(before, group)), group
