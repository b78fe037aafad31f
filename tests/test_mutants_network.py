"""The network's parts that only `grounding talk` uses, and the exact arithmetic of a step.

Written for the mutation run (bench/mutation.py, docs/TESTING.md): each test pins one thing a
mutant of learner/network.py, learner/kernels.py or learner/transfer.py changed without any
other test noticing.  All are unit tests of a few milliseconds.
"""

import math

import numpy as np
import pytest

from grounding.learner.lexicon import Lexicon
from grounding.learner.network import Network, Weights, connection_mask
from grounding.learner.transfer import merge, start_from_definition

TINY = Lexicon.load("tiny")


def _net(seed: int = 0, architecture: str = "modular") -> Network:
    return Network.initial(np.random.default_rng(seed), architecture=architecture)


def _same(a: Weights, b: Weights, groups=("w_in", "b_hidden", "w_out", "b_out")) -> bool:
    return all(np.array_equal(getattr(a, g), getattr(b, g)) for g in groups)


# ------------------------------------------------------------------ the modules
def test_a_modular_net_has_four_pairs_of_outputs_each_on_its_own_two_hidden_units():
    assert _net().modules() == [([0, 1], [0, 1]), ([2, 3], [2, 3]), ([4, 5], [4, 5]),
                                ([6, 7], [6, 7])]


def test_a_full_net_is_one_module_of_every_output_on_every_hidden_unit():
    assert _net(architecture="full").modules() == [(list(range(8)), list(range(8)))]


def test_the_mask_of_other_module_sizes_and_shapes():
    np.testing.assert_array_equal(connection_mask(4, 4, "modular", 4), np.ones((4, 4)))
    m = connection_mask(6, 6, "modular", 3)
    np.testing.assert_array_equal(m, np.kron(np.eye(2), np.ones((3, 3))))
    with pytest.raises(ValueError):
        connection_mask(8, 8, "ring")


def test_initial_draws_each_group_in_its_range_and_order():
    """Section 3: uniform in +-init_range, drawn w_in, b_hidden, w_out, b_out from the
    replication's generator (a checkpoint or a re-run depends on that order)."""
    rng = np.random.default_rng(4)
    w = Network.initial(np.random.default_rng(4), init_range=0.25).weights()
    mask = connection_mask(8, 8, "modular")
    np.testing.assert_array_equal(w.w_in, rng.uniform(-0.25, 0.25, (8, 26)))
    np.testing.assert_array_equal(w.b_hidden, rng.uniform(-0.25, 0.25, 8))
    np.testing.assert_array_equal(w.w_out, rng.uniform(-0.25, 0.25, (8, 8)) * mask)
    np.testing.assert_array_equal(w.b_out, rng.uniform(-0.25, 0.25, 8))
    np.testing.assert_array_equal(w.mask, mask)


def test_initial_takes_its_sizes():
    w = Network.initial(np.random.default_rng(0), n_in=5, n_hidden=4, n_out=4).weights()
    assert w.w_in.shape == (4, 5) and w.b_hidden.shape == (4,)
    assert w.w_out.shape == (4, 4) and w.b_out.shape == (4,)


def test_weights_round_trip_and_are_copies():
    net = _net(3)
    w = net.weights()
    again = Network(w)
    assert _same(again.weights(), w) and np.array_equal(again.weights().mask, w.mask)
    w.w_in[0, 0] += 1.0
    w.b_hidden[0] += 1.0
    w.w_out[0, 0] += 1.0
    w.b_out[0] += 1.0
    w.mask[0, 7] = 1.0
    assert _same(net.weights(), again.weights())  # changing a copy changes neither net
    np.testing.assert_array_equal(net.weights().mask, again.weights().mask)


def test_load_keeps_its_own_copy_of_the_mask_and_links():
    w = _net(3).weights()
    net = Network(w)
    w.mask[:] = 1.0
    assert net.modules()[0] == ([0, 1], [0, 1])
    assert net.n_links.tolist() == [2] * 8
    assert net.links[:, :2].tolist() == [[0, 1], [0, 1], [2, 3], [2, 3], [4, 5], [4, 5],
                                         [6, 7], [6, 7]]


def test_finite_sees_a_nan_in_any_group():
    for group in ("w_in_t", "b_h", "w_out", "b_o"):
        net = _net()
        assert net.finite()
        getattr(net, group).flat[3] = math.nan
        assert not net.finite(), group


# ------------------------------------------------------------------ one step
def test_forward_is_one_hidden_and_one_output_layer_of_bipolar_sigmoids():
    net = _net(6, "full")
    w = net.weights()
    h, o = net.forward(5)
    f = lambda x: 2 / (1 + np.exp(-x)) - 1  # noqa: E731
    eh = f(w.w_in[:, 5] + w.b_hidden)
    np.testing.assert_allclose(h, eh, atol=1e-12)
    np.testing.assert_allclose(o, f(w.w_out @ eh + w.b_out), atol=1e-12)


def test_backward_arrays_is_backward():
    a, b = _net(8), _net(8)
    h, o = a.forward(2)
    target = [0.5, -0.5, 0.2, 0.1, -0.9, 0.9, 0.0, 0.3]
    a.backward(2, h, o, target, 0.05)
    b.backward_arrays(2, np.array(h), np.array(o), np.array(target), 0.05)
    assert _same(a.weights(), b.weights())
    assert not _same(a.weights(), _net(8).weights())


def test_a_step_on_single_precision_values_is_computed_in_double():
    """The log keeps float32; a step given float32 (or int) values computes what it computes
    from their float64 values, to the bit."""
    h, o = _net(8).forward(2)
    target = [1, 0, -1, 0, 1, 0, -1, 0]
    for name in ("backward", "backward_input"):
        a, b = _net(8), _net(8)
        getattr(a, name)(2, np.float32(h), np.float32(o), np.int64(target), 0.05)
        getattr(b, name)(2, np.float32(h).astype(np.float64), np.float32(o).astype(np.float64),
                         np.array(target, dtype=np.float64), 0.05)
        assert _same(a.weights(), b.weights()), name


def test_backward_input_is_backward_on_the_heard_words_column_alone():
    """Only the heard word's input column moves, by what a full backward step moves it."""
    for architecture in ("modular", "full"):
        full, own, before = _net(9, architecture), _net(9, architecture), _net(9, architecture)
        h, o = full.forward(4)
        target = [0.9, -0.9, 0.4, -0.4, 0.7, 0.2, -0.6, 0.1]
        full.backward(4, h, o, target, 0.1)
        own.backward_input(4, h, o, target, 0.1)
        w, wf, w0 = own.weights(), full.weights(), before.weights()
        np.testing.assert_array_equal(w.w_in[:, 4], wf.w_in[:, 4])
        assert not np.array_equal(w.w_in[:, 4], w0.w_in[:, 4])
        others = [j for j in range(26) if j != 4]
        np.testing.assert_array_equal(w.w_in[:, others], w0.w_in[:, others])
        assert _same(w, w0, ("b_hidden", "w_out", "b_out")), architecture


def test_copy_input_copies_only_the_given_hidden_units():
    net = _net(10)
    before = net.weights()
    net.copy_input(3, 7, [2, 3])
    w = net.weights()
    np.testing.assert_array_equal(w.w_in[[2, 3], 7], before.w_in[[2, 3], 3])
    np.testing.assert_array_equal(w.w_in[[0, 1, 4, 5, 6, 7], 7],
                                  before.w_in[[0, 1, 4, 5, 6, 7], 7])
    np.testing.assert_array_equal(w.w_in[:, 3], before.w_in[:, 3])


def test_a_step_without_a_teacher_or_with_lr_0_learns_nothing():
    """A TEST step and a step at learning rate 0 move no weight."""
    from grounding.config.experiment import ImitationConfig
    from grounding.learner.action import COL_HIDDEN
    from grounding.learner.controller import NetworkController

    for teacher, lr in ((None, 0.05), ("imitate", 0.0)):
        net = _net(12)
        before = net.weights()
        a = np.zeros((3, COL_HIDDEN + 8))
        kernel = NetworkController(net, ImitationConfig()).kernel(a, 3, lr, teacher)
        kernel.observe(0, np.full(8, 0.3), np.zeros(8))
        kernel.act(0)
        kernel.learn(0)
        assert _same(net.weights(), before), teacher


# ------------------------------------------------------------------ grounding transfer
def test_start_from_definition_copies_per_module_the_column_of_the_word_driving_it():
    net = _net(13)
    grab, left, right = (TINY.words[n] for n in ("GRAB", "CLOSE_LEFT_ARM", "CLOSE_RIGHT_ARM"))
    # make CLOSE_LEFT_ARM drive modules 0 and 2 hardest, CLOSE_RIGHT_ARM modules 1 and 3
    for module in range(4):
        strong, weak = (left, right) if module % 2 == 0 else (right, left)
        for k in (2 * module, 2 * module + 1):
            net.w_in_t[strong.unit, k] = 6.0
            net.w_in_t[weak.unit, k] = -0.1
            net.b_h[k] = 0.0
    net.w_out[:] = np.kron(np.eye(4), np.ones((2, 2))) * 2.0
    net.b_o[:] = 0.0
    before = net.weights()
    start_from_definition(net, TINY, grab)
    col = net.weights().w_in[:, grab.unit]
    for module in range(4):
        src = left if module % 2 == 0 else right
        ks = [2 * module, 2 * module + 1]
        np.testing.assert_array_equal(col[ks], before.w_in[ks, src.unit])
    others = [j for j in range(26) if j != grab.unit]
    np.testing.assert_array_equal(net.weights().w_in[:, others], before.w_in[:, others])


def test_merge_takes_a_negative_drive_by_its_size_and_keeps_every_step():
    a = [[0.1, -0.8], [0.3, -0.6]]
    b = [[-0.9, 0.2], [0.5, 0.1]]
    # output 0: mean |a| 0.2 < mean |b| 0.7 -> b; output 1: mean |a| 0.7 > 0.15 -> a
    assert merge([a, b]) == [[-0.9, -0.8], [0.5, -0.6]]


def test_a_network_loaded_from_single_precision_weights_computes_in_double():
    w = _net(14).weights()
    net = Network(Weights(*(a.astype(np.float32) for a in (w.w_in, w.b_hidden, w.w_out,
                                                          w.b_out)), w.mask))
    for name in ("w_in_t", "b_h", "w_out", "b_o"):
        assert getattr(net, name).dtype == np.float64, name
    assert net.w_in_t.flags["C_CONTIGUOUS"]
    assert net.links.dtype == np.int64 and net.n_links.dtype == np.int64


def test_a_full_net_of_another_hidden_size():
    net = Network.initial(np.random.default_rng(0), n_hidden=4, architecture="full")
    assert (net.n_in, net.n_hidden, net.n_out) == (26, 4, 8)
    h, o = net.forward(1)
    assert len(h) == 4 and len(o) == 8
    assert net.modules() == [(list(range(8)), [0, 1, 2, 3])]


def test_initial_takes_its_module_size():
    w = Network.initial(np.random.default_rng(0), module_size=4).weights()
    np.testing.assert_array_equal(w.mask, np.kron(np.eye(2), np.ones((4, 4))))
