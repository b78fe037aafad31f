"""The imitator's neural controller (section 2.2).

26 localist input units (one per word), 8 hidden and 8 output bipolar-sigmoid units.  Input to
hidden is fully connected; hidden to output is either modular (four groups of two hidden units,
each feeding only its own pair of outputs: left arm, right arm, lifts, wheels) or fully
connected, for the ablation the paper cites but does not show.  All weights and biases learn by
one step of online backprop at every control step.

The input is always exactly one active unit, so the forward pass reads one column of the input
weights and backprop changes only that column: this is the exact gradient of the full network
(every other input is 0), just without multiplying by zeros.  The arithmetic is compiled
(learner/kernels.py): the network runs once per physics step, and at this size numpy's per-call
overhead would cost more than the physics.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import get_args

import numpy as np

from grounding.config.experiment import Architecture

from . import kernels

# The bipolar sigmoid 2 / (1 + e^-x) - 1 is tanh(x / 2), and its derivative (1 - f^2) / 2:
# forward and backward below use it in that form.
ARCHITECTURES: tuple[str, ...] = get_args(Architecture)


@dataclass
class Weights:
    """The network's parameters as numpy arrays: what checkpoints store and tests compare."""

    w_in: np.ndarray  # (hidden, inputs)
    b_hidden: np.ndarray  # (hidden,)
    w_out: np.ndarray  # (outputs, hidden); masked entries are exactly 0
    b_out: np.ndarray  # (outputs,)
    mask: np.ndarray  # (outputs, hidden) 1 where a connection exists
    # the recurrent network's (None in a feed-forward one): the context units' weights into
    # the hidden units (hidden, hidden) and the proprioceptive angles' (hidden, 0 or 8)
    w_context: np.ndarray | None = None
    w_proprio: np.ndarray | None = None

    @property
    def recurrent(self) -> bool:
        return self.w_context is not None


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
                module_size: int = 2, recurrent_outputs: str = "modular",
                n_proprio: int = 0) -> Network:
        """Weights and biases uniform in +-init_range (section 3: "initialized in the range
        +-1.0"), drawn in one fixed order from the replication's generator; a recurrent
        network's context and proprioceptive weights after the rest, so that its other
        weights are the feed-forward network's of the same seed."""
        recurrent = architecture == "recurrent"
        mask = connection_mask(n_out, n_hidden, recurrent_outputs if recurrent else architecture,
                               module_size)
        w_in = rng.uniform(-init_range, init_range, (n_hidden, n_in))
        b_h = rng.uniform(-init_range, init_range, n_hidden)
        w_out = rng.uniform(-init_range, init_range, (n_out, n_hidden)) * mask
        b_o = rng.uniform(-init_range, init_range, n_out)
        if not recurrent:
            return cls(Weights(w_in, b_h, w_out, b_o, mask))
        w_context = rng.uniform(-init_range, init_range, (n_hidden, n_hidden))
        w_proprio = rng.uniform(-init_range, init_range, (n_hidden, n_proprio))
        return cls(Weights(w_in, b_h, w_out, b_o, mask, w_context, w_proprio))

    # --------------------------------------------------------------- state
    def load(self, w: Weights) -> None:
        self.n_hidden, self.n_in = w.w_in.shape
        self.n_out = w.w_out.shape[0]
        self.mask = w.mask.copy()
        # Row j of w_in_t is input unit j's column of input weights (the only one a step
        # reads or changes); every array is float64, C-contiguous, as the kernels take them.
        self.w_in_t = np.ascontiguousarray(w.w_in.T, dtype=np.float64)
        self.b_h = np.array(w.b_hidden, dtype=np.float64)
        self.w_out = np.array(w.w_out, dtype=np.float64)
        self.b_o = np.array(w.b_out, dtype=np.float64)
        # Per output, the hidden units it is connected to, in increasing order (masked ones
        # never exist): the first n_links[i] entries of links[i].
        self.n_links = np.array([int(np.count_nonzero(w.mask[i])) for i in range(self.n_out)],
                                dtype=np.int64)
        self.links = np.zeros((self.n_out, self.n_hidden), dtype=np.int64)
        for i in range(self.n_out):
            ks = np.flatnonzero(w.mask[i])
            self.links[i, :ks.size] = ks
        self.back = np.zeros(self.n_hidden)  # backprop's scratch
        self._params = (self.w_in_t, self.b_h, self.w_out, self.b_o, self.links, self.n_links)
        self.recurrent = w.recurrent
        self.w_context = self.w_proprio = None
        if self.recurrent:
            self.w_context = np.array(w.w_context, dtype=np.float64, order="C")
            self.w_proprio = np.array(w.w_proprio, dtype=np.float64, order="C")

    @property
    def n_proprio(self) -> int:
        return self.w_proprio.shape[1] if self.recurrent else 0

    def weights(self) -> Weights:
        extra = (self.w_context.copy(), self.w_proprio.copy()) if self.recurrent else ()
        return Weights(self.w_in_t.T.copy(), self.b_h.copy(), self.w_out.copy(),
                       self.b_o.copy(), self.mask.copy(), *extra)

    def modules(self) -> list[tuple[list[int], list[int]]]:
        """The groups of outputs that hang on the same hidden units, with those units: the
        four pairs of a modular net, one group of every output in a full one."""
        groups: dict[tuple[int, ...], list[int]] = {}
        for i in range(self.n_out):
            groups.setdefault(tuple(self.links[i, :self.n_links[i]].tolist()), []).append(i)
        return [(outputs, list(hidden)) for hidden, outputs in groups.items()]

    def copy_input(self, source: int, unit: int, hidden: list[int]) -> None:
        """Set ``unit``'s input weights to ``source``'s on the ``hidden`` units: on them, the
        two words then call up the same activations."""
        self.w_in_t[unit, hidden] = self.w_in_t[source, hidden]

    def finite(self) -> bool:
        arrays = (self.w_in_t, self.b_h, self.w_out, self.b_o)
        if self.recurrent:
            arrays += (self.w_context, self.w_proprio)
        return all(np.isfinite(a).all() for a in arrays)

    # --------------------------------------------------------------- compute
    def forward_into(self, unit: int, h: np.ndarray, out: np.ndarray) -> None:
        """The forward pass into preallocated arrays (the hot loop's form); a recurrent
        network's first step of an action, from an empty context and no proprioception."""
        if self.recurrent:
            kernels.forward_recurrent(self.w_in_t, self.w_context, self.w_proprio, self.b_h,
                                      self.w_out, self.b_o, self.links, self.n_links, unit,
                                      np.zeros(self.n_hidden), np.zeros(self.n_proprio), h, out)
            return
        kernels.forward(*self._params, unit, h, out)

    def backward_arrays(self, unit: int, h: np.ndarray, out: np.ndarray, target: np.ndarray,
                        lr: float) -> None:
        kernels.backward(*self._params, unit, h, out, target, lr, self.back)

    def forward(self, unit: int) -> tuple[list[float], list[float]]:
        """Hidden and output activations for the word on input unit ``unit``."""
        h, out = np.empty(self.n_hidden), np.empty(self.n_out)
        self.forward_into(unit, h, out)
        return h.tolist(), out.tolist()

    def backward(self, unit: int, h, out, target, lr: float) -> None:
        """One step of gradient descent on (target - out)^2 / 2 for the last forward pass."""
        self.backward_arrays(unit, np.asarray(h, dtype=np.float64),
                             np.asarray(out, dtype=np.float64),
                             np.asarray(target, dtype=np.float64), lr)

    def backward_input(self, unit: int, h, out, target, lr: float) -> None:
        """The same step as ``backward``, applied to the heard word's input column alone.

        Every other parameter (the hidden biases, the hidden-to-output weights, the output
        biases, the other columns) is shared with, or owned by, another word; leaving them as
        they are is what lets a word be taught without moving any other word's output
        (docs/INTERFERENCE.md).  In the modular net each output pair hangs on its own two
        hidden units, and the column sets those two freely, so the column alone can still
        reach any pair's target that the pair's fixed weights can produce.
        """
        kernels.backward(*self._params, unit, np.asarray(h, dtype=np.float64),
                         np.asarray(out, dtype=np.float64),
                         np.asarray(target, dtype=np.float64), lr, self.back, False)
