"""The imitator's neural controller (section 2.2).

26 localist input units (one per word), 8 hidden and 8 output bipolar-sigmoid units.  Input to
hidden is fully connected; hidden to output is either modular (four groups of two hidden units,
each feeding only its own pair of outputs: left arm, right arm, lifts, wheels) or fully
connected, for the ablation the paper cites but does not show.  All weights and biases learn by
one step of online backprop at every control step.

The input is always exactly one active unit, so the forward pass reads one column of the input
weights and backprop changes only that column: this is the exact gradient of the full network
(every other input is 0), just without multiplying by zeros.  Plain Python floats over 8-element
lists are used because at this size they beat numpy's per-call overhead several times over,
and the network runs once per physics step (DESIGN.md: network per step, Python ~5 µs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np

# The bipolar sigmoid 2 / (1 + e^-x) - 1 is tanh(x / 2), and its derivative (1 - f^2) / 2:
# forward and backward below use it in that form.
Architecture = Literal["modular", "full"]
ARCHITECTURES: tuple[str, ...] = get_args(Architecture)


@dataclass
class Weights:
    """The network's parameters as numpy arrays: what checkpoints store and tests compare."""

    w_in: np.ndarray  # (hidden, inputs)
    b_hidden: np.ndarray  # (hidden,)
    w_out: np.ndarray  # (outputs, hidden); masked entries are exactly 0
    b_out: np.ndarray  # (outputs,)
    mask: np.ndarray  # (outputs, hidden) 1 where a connection exists


def connection_mask(n_out: int, n_hidden: int, architecture: str, module_size: int = 2):
    if architecture == "full":
        return np.ones((n_out, n_hidden))
    if architecture != "modular":
        raise ValueError(f"architecture must be one of {ARCHITECTURES}, not {architecture!r}")
    mask = np.zeros((n_out, n_hidden))
    for start in range(0, n_out, module_size):
        mask[start:start + module_size, start:start + module_size] = 1.0
    return mask


class Network:
    def __init__(self, weights: Weights):
        self.load(weights)

    @classmethod
    def initial(cls, rng: np.random.Generator, n_in: int = 26, n_hidden: int = 8,
                n_out: int = 8, architecture: str = "modular", init_range: float = 1.0,
                module_size: int = 2) -> Network:
        """Weights and biases uniform in +-init_range (section 3: "initialized in the range
        +-1.0"), drawn in one fixed order from the replication's generator."""
        mask = connection_mask(n_out, n_hidden, architecture, module_size)
        w_in = rng.uniform(-init_range, init_range, (n_hidden, n_in))
        b_h = rng.uniform(-init_range, init_range, n_hidden)
        w_out = rng.uniform(-init_range, init_range, (n_out, n_hidden)) * mask
        b_o = rng.uniform(-init_range, init_range, n_out)
        return cls(Weights(w_in, b_h, w_out, b_o, mask))

    # --------------------------------------------------------------- state
    def load(self, w: Weights) -> None:
        self.n_hidden, self.n_in = w.w_in.shape
        self.n_out = w.w_out.shape[0]
        self.mask = w.mask.copy()
        # Column-major input weights: unit j's column is one list.
        self._w_in = [list(map(float, w.w_in[:, j])) for j in range(self.n_in)]
        self._b_h = list(map(float, w.b_hidden))
        self._w_out = [list(map(float, row)) for row in w.w_out]
        self._b_o = list(map(float, w.b_out))
        # Per output, the hidden units it is connected to (masked ones never exist).
        self._links = [[k for k in range(self.n_hidden) if w.mask[i, k]]
                       for i in range(self.n_out)]

    def weights(self) -> Weights:
        w_in = np.array(self._w_in).T.copy()
        return Weights(w_in, np.array(self._b_h), np.array(self._w_out), np.array(self._b_o),
                       self.mask.copy())

    def finite(self) -> bool:
        w = self.weights()
        return all(np.isfinite(a).all() for a in (w.w_in, w.b_hidden, w.w_out, w.b_out))

    # --------------------------------------------------------------- compute
    def forward(self, unit: int) -> tuple[list[float], list[float]]:
        """Hidden and output activations for the word on input unit ``unit``."""
        tanh = math.tanh
        h = [tanh(0.5 * (c + b)) for c, b in zip(self._w_in[unit], self._b_h, strict=True)]
        out = []
        for row, links, s in zip(self._w_out, self._links, self._b_o, strict=True):
            for k in links:
                s += row[k] * h[k]
            out.append(tanh(0.5 * s))
        return h, out

    def backward(self, unit: int, h: list[float], out: list[float], target: list[float],
                 lr: float) -> None:
        """One step of gradient descent on (target - out)^2 / 2 for the last forward pass."""
        back = [0.0] * self.n_hidden
        b_o = self._b_o
        rows = zip(target, out, self._w_out, self._links, strict=True)
        for i, (t, o, row, links) in enumerate(rows):
            di = (t - o) * 0.5 * (1.0 - o * o)
            for k in links:
                back[k] += row[k] * di
                row[k] += lr * di * h[k]
            b_o[i] += lr * di
        col, b_h = self._w_in[unit], self._b_h
        for k, (bk, hk) in enumerate(zip(back, h, strict=True)):
            dk = bk * 0.5 * (1.0 - hk * hk)
            col[k] += lr * dk
            b_h[k] += lr * dk
