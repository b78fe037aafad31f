"""The learner's arithmetic of one control step, compiled: the network and the imitation rule.

A training step does a few hundred floating-point operations on 8-element vectors: in plain
Python they would cost a good share of the physics, compiled with numba next to nothing
(bench/bench_sim.py).  Every function here performs the same IEEE operations in the same order
as the plain-Python code it replaced (sums accumulate left to right, no fused multiply-add,
libm's tanh), so the step data are the same to the bit: tests/test_kernels.py checks each one
against a plain-Python reference on random inputs.

The network keeps, per input unit, its column of input weights as one row of ``w_in_t``
(inputs x hidden), and per output the hidden units it is connected to (``links``, the first
``n_links`` of each row): a masked connection is never read, so a modular net computes exactly
what its modules do.
"""

from __future__ import annotations

import math

import numba

jit = numba.njit(cache=True, nogil=True)


@jit
def forward(w_in_t, b_h, w_out, b_o, links, n_links, unit, h, o):
    """Hidden and output activations for the word on input ``unit`` (the bipolar sigmoid
    2 / (1 + e^-x) - 1 is tanh(x / 2)), written into ``h`` and ``o``."""
    for k in range(b_h.size):
        h[k] = math.tanh(0.5 * (w_in_t[unit, k] + b_h[k]))
    outputs(w_out, b_o, links, n_links, h, o)


@jit
def outputs(w_out, b_o, links, n_links, h, o):
    """The output units from the hidden activations ``h``, into ``o``."""
    for i in range(b_o.size):
        s = b_o[i]
        for j in range(n_links[i]):
            k = links[i, j]
            s += w_out[i, k] * h[k]
        o[i] = math.tanh(0.5 * s)


@jit
def backward(w_in_t, b_h, w_out, b_o, links, n_links, unit, h, o, target, lr, back,
             shared=True, untaught=False):
    """One step of gradient descent on (target - o)^2 / 2 for the last forward pass (the
    bipolar sigmoid's derivative is (1 - f^2) / 2).  ``back``: scratch, one per hidden unit.
    ``shared=False``: the step on the heard word's input column alone, no change to any
    weight or bias another word uses (``transfer_learns = "word_input"``,
    docs/INTERFERENCE.md).  ``untaught``: an output whose target is NaN is not taught: its
    weights and bias stay as they are and it sends no error back to the hidden units (a
    transfer cycle that corrects only some outputs, ``curriculum.cycle_teaches``); without
    it a NaN target is a fault, and spreads to the weights where the run's checks find it."""
    for k in range(b_h.size):
        back[k] = 0.0
    for i in range(b_o.size):
        if untaught and math.isnan(target[i]):
            continue
        d = (target[i] - o[i]) * 0.5 * (1.0 - o[i] * o[i])
        for j in range(n_links[i]):
            k = links[i, j]
            back[k] += w_out[i, k] * d
            if shared:
                w_out[i, k] += lr * d * h[k]
        if shared:
            b_o[i] += lr * d
    for k in range(b_h.size):
        dk = back[k] * 0.5 * (1.0 - h[k] * h[k])
        w_in_t[unit, k] += lr * dk
        if shared:
            b_h[k] += lr * dk


@jit
def forward_recurrent(w_in_t, w_context, w_proprio, b_h, w_out, b_o, links, n_links, unit,
                      context, proprio, h, o):
    """The simple recurrent network's step (learner/recurrent.py): the word's column, the
    context (the previous step's hidden activations) and the proprioceptive angles into the
    hidden units, then the same outputs as ``forward``."""
    for k in range(b_h.size):
        s = w_in_t[unit, k] + b_h[k]
        for j in range(context.size):
            s += w_context[k, j] * context[j]
        for j in range(proprio.size):
            s += w_proprio[k, j] * proprio[j]
        h[k] = math.tanh(0.5 * s)
    outputs(w_out, b_o, links, n_links, h, o)


@jit
def backward_recurrent(w_in_t, w_context, w_proprio, b_h, w_out, b_o, links, n_links, unit,
                       context, proprio, h, o, target, lr, back, shared=True, untaught=False):
    """Elman's one-step gradient for ``forward_recurrent``: ``backward``'s step, and the
    context and proprioceptive weights by the same hidden deltas, the context taken as the
    input it was (copied, not differentiated through).  Those weights are shared by every
    word, so ``shared=False`` leaves them alone."""
    backward(w_in_t, b_h, w_out, b_o, links, n_links, unit, h, o, target, lr, back, shared,
             untaught)
    if shared:
        for k in range(b_h.size):
            dk = lr * (back[k] * 0.5 * (1.0 - h[k] * h[k]))
            for j in range(context.size):
                w_context[k, j] += dk * context[j]
            for j in range(proprio.size):
                w_proprio[k, j] += dk * proprio[j]


@jit
def imitation_target(o, x, y, alpha, beta, clamp, target):
    """The imitation algorithm of section 2.2, the teaching input for the network:

        f(t+1) = f(t) + g(x(t), y(t)),   g = alpha * tanh(beta * (x - y))

    with x the demonstrator's and y the imitator's joint angles and f the imitator's motor
    output.  The paper prints g as alpha * (2 / (1 + exp(-2 beta (x - y)))) - 1, whose
    bracket would give -0.5 at x = y; the intended alpha * tanh(beta (x - y)) is what is used
    (README, "Readings of silences").  With ``clamp`` (imitation.clamp_target, a departure:
    the paper does not bound it) the estimate is kept inside the output range [-1, 1] of the
    bipolar units."""
    for i in range(o.size):
        t = o[i] + alpha * math.tanh(beta * (x[i] - y[i]))
        if clamp:
            if t > 1.0:
                t = 1.0
            elif t < -1.0:
                t = -1.0
        target[i] = t


@jit
def rms(x, y) -> float:
    """Section 3's posture error: the RMS over the driven joints of demonstrator - imitator."""
    s = 0.0
    for i in range(x.size):
        d = x[i] - y[i]
        s += d * d
    return math.sqrt(s / x.size)
