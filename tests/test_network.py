"""The controller of section 2.2, the imitation rule and the transfer merge."""

import math

import numpy as np
import pytest

from grounding.learner import kernels
from grounding.learner.network import Network
from grounding.learner.transfer import merge


def test_initial_weights_in_the_papers_range_and_modular_mask():
    net = Network.initial(np.random.default_rng(1))
    w = net.weights()
    assert w.w_in.shape == (8, 26) and w.w_out.shape == (8, 8)
    for a in (w.w_in, w.b_hidden, w.w_out[w.mask == 1], w.b_out):
        assert np.all(np.abs(a) <= 1.0)
    blocks = np.kron(np.eye(4), np.ones((2, 2)))
    np.testing.assert_array_equal(w.mask, blocks)
    assert np.all(w.w_out[w.mask == 0] == 0)


def _numeric(net: Network, unit: int, target: list[float]) -> np.ndarray:
    """The loss gradient w.r.t. the output weights by central differences."""
    w = net.weights()
    grad = np.zeros_like(w.w_out)
    for i, k in zip(*np.nonzero(w.mask), strict=True):
        for sign in (1, -1):
            w2 = net.weights()
            w2.w_out[i, k] += sign * 1e-6
            _, o = Network(w2).forward(unit)
            loss = 0.5 * sum((t - x) ** 2 for t, x in zip(target, o, strict=True))
            grad[i, k] += sign * loss / 2e-6
    return grad


@pytest.mark.parametrize("architecture", ["modular", "full"])
def test_backprop_is_the_gradient_and_masked_weights_stay_zero(architecture):
    net = Network.initial(np.random.default_rng(2), architecture=architecture)
    target = [0.3, -0.2, 0.9, 0.0, -0.7, 0.1, 0.5, -0.4]
    expected = net.weights().w_out - 0.01 * _numeric(net, 3, target)
    h, o = net.forward(3)
    net.backward(3, h, o, target, 0.01)
    w = net.weights()
    np.testing.assert_allclose(w.w_out, expected, atol=1e-9)
    assert np.all(w.w_out[w.mask == 0] == 0)
    untouched = Network.initial(np.random.default_rng(2), architecture=architecture).weights()
    cols = [j for j in range(26) if j != 3]
    np.testing.assert_array_equal(w.w_in[:, cols], untouched.w_in[:, cols])


def test_bipolar_sigmoid_units():
    net = Network.initial(np.random.default_rng(3))
    h, o = net.forward(0)
    w = net.weights()
    pre = w.w_in[:, 0] + w.b_hidden
    np.testing.assert_allclose(h, 2 / (1 + np.exp(-pre)) - 1)


def imitation_target(o, x, y, alpha, beta):
    out = np.empty(len(o))
    kernels.imitation_target(np.array(o, float), np.array(x, float), np.array(y, float),
                             alpha, beta, True, out)
    return out.tolist()


def test_imitation_rule():
    assert imitation_target([0.2], [0.4], [0.4], 0.5, 0.5) == [0.2]  # no error, no change
    t = imitation_target([0.2], [1.0], [0.0], 0.5, 0.5)[0]
    assert t == pytest.approx(0.2 + 0.5 * math.tanh(0.5))
    assert imitation_target([0.9], [10.0], [0.0], 0.5, 0.5) == [1.0]  # kept in range


def test_merge_takes_each_output_from_the_word_driving_it():
    left = [[0.8, 0.7, 0.01, -0.02]] * 3
    right = [[0.02, 0.0, -0.9, 0.6]] * 3
    assert merge([left, right]) == [[0.8, 0.7, -0.9, 0.6]] * 3
