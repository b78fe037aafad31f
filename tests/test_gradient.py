"""One backprop step is one step down the exact gradient, in all four parameter groups.

The loss is (target - output)^2 / 2 summed over the outputs; a step with learning rate lr moves
every parameter by -lr * dLoss/dparameter.  Central differences of the network's own forward
pass give the gradient to compare with, for the input weights (only the heard word's column may
change), the hidden biases, the output weights (masked ones stay exactly 0) and the output
biases.  A wrong derivative anywhere (a hidden unit's 0.5, a sign, a missing bias) fails here.
"""

import numpy as np
import pytest

from grounding.learner.network import Network, Weights

GROUPS = ("w_in", "b_hidden", "w_out", "b_out")
EPS = 1e-6


def _loss(weights: Weights, unit: int, target: np.ndarray) -> float:
    _, out = Network(weights).forward(unit)
    return 0.5 * float(np.sum((target - np.array(out)) ** 2))


def _copy(w: Weights) -> Weights:
    return Weights(w.w_in.copy(), w.b_hidden.copy(), w.w_out.copy(), w.b_out.copy(),
                   w.mask.copy())


def numeric_gradient(net: Network, unit: int, target: np.ndarray) -> dict[str, np.ndarray]:
    base = net.weights()
    grads = {}
    for group in GROUPS:
        values = getattr(base, group)
        grad = np.zeros_like(values)
        for index in np.ndindex(values.shape):
            if group == "w_out" and base.mask[index] == 0:
                continue  # a connection that does not exist has no gradient
            plus, minus = _copy(base), _copy(base)
            getattr(plus, group)[index] += EPS
            getattr(minus, group)[index] -= EPS
            grad[index] = (_loss(plus, unit, target) - _loss(minus, unit, target)) / (2 * EPS)
        grads[group] = grad
    return grads


@pytest.mark.parametrize("architecture", ["modular", "full"])
@pytest.mark.parametrize("seed,unit", [(2, 3), (7, 0), (11, 25)])
def test_a_backprop_step_follows_the_numeric_gradient_of_every_group(architecture, seed, unit):
    rng = np.random.default_rng(seed)
    net = Network.initial(rng, architecture=architecture)
    target = rng.uniform(-0.9, 0.9, 8)
    expected = numeric_gradient(net, unit, target)
    before = net.weights()
    lr = 0.01
    h, out = net.forward(unit)
    net.backward(unit, h, out, target.tolist(), lr)
    after = net.weights()
    for group in GROUPS:
        step = (getattr(after, group) - getattr(before, group)) / -lr
        np.testing.assert_allclose(step, expected[group], rtol=1e-5, atol=1e-9,
                                   err_msg=f"{architecture} {group}")
    assert np.all(after.w_out[after.mask == 0] == 0)
    # the gradient is not trivially zero in any group, so each comparison tests something
    for group in GROUPS:
        assert np.abs(expected[group]).max() > 1e-4, group


def test_only_the_heard_words_input_column_has_a_gradient():
    net = Network.initial(np.random.default_rng(5))
    grads = numeric_gradient(net, 4, np.full(8, 0.5))
    others = [j for j in range(26) if j != 4]
    assert np.all(grads["w_in"][:, others] == 0)
    assert np.abs(grads["w_in"][:, 4]).max() > 1e-4
