"""The imitator's controller: the network of section 2.2 and its learning, as one part.

A step backend (sim/stepio/) runs an action for whatever controller it is given, through the
controller's step kernel: a typed record (sim/compiled.py) whose compiled methods it calls
per control step (sim/stepio/base.py):

- ``observe(t, x, y)``: both robots' 8 angles after ``t`` steps go into the action's trace
  (learner/action.py's layout), with the posture error between them (section 3's RMS);
- ``act(t)``: the network's output for the word heard (the command of step ``t``), and the
  teacher's target for it, from the angles the robots have now: the imitation rule of section
  2.2, a target recorded beforehand (grounding transfer, Fig. 3), or none (a test);
- ``learn(t)``: one step of online backprop toward that target (section 2.2: every step).

The session asks the controller for a kernel per action (``NetworkController.kernel``) and
knows nothing of what it holds.  Another controller (a recurrent net, say, whose context units
change from step to step) is another class of the same methods: its state lives in its own
arrays, its hidden units are as many as it says (``n_hidden``, the trace's width), and no
backend and no log changes for it.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from grounding.config.experiment import ImitationConfig
from grounding.sim.compiled import compiled_methods

from .action import COL_HIDDEN, COL_OUT, COL_PE, COL_TARGET, COL_X, COL_Y
from .kernels import backward, forward, imitation_target, jit, rms
from .network import Network

# What teaches an action's steps: nothing (a test), the imitation rule, a target recorded in
# the trace beforehand (transfer; NaN in an output the cycle does not teach), or a recorded
# target learned on the heard word's input column alone (backward's shared=False).
NO_TEACHER, IMITATE, RECORDED, RECORDED_INPUT = 0, 1, 2, 3


class NetworkStep(NamedTuple):
    """The network's step kernel for one action: its weights (the network's own arrays, so
    what it learns is the network's), the action's trace, and the action's named parameters."""

    w_in_t: np.ndarray
    b_h: np.ndarray
    w_out: np.ndarray
    b_o: np.ndarray
    links: np.ndarray
    n_links: np.ndarray
    back: np.ndarray  # backprop's scratch
    trace: np.ndarray  # (steps + 1, COL_HIDDEN + hidden units)
    unit: int  # the input unit of the word heard
    mode: int  # its teacher (NO_TEACHER, IMITATE, RECORDED, RECORDED_INPUT)
    learning_rate: float  # 0: no weight changes
    alpha: float  # the imitation rule's scale (section 2.2)
    beta: float  # its gain
    clamp: bool  # the rule's target kept in [-1, 1] (imitation.clamp_target)

    def observe(self, t, x, y) -> None:
        observe_into(self.trace[t], x, y)

    def act(self, t):
        n = self.b_o.size
        now, row = self.trace[t], self.trace[t + 1]
        o = row[COL_OUT:COL_OUT + n]
        forward(self.w_in_t, self.b_h, self.w_out, self.b_o, self.links, self.n_links,
                self.unit, row[COL_HIDDEN:COL_HIDDEN + self.b_h.size], o)
        imitate_into(self.mode, o, now, row, self.alpha, self.beta, self.clamp)
        return o

    def learn(self, t) -> None:
        if self.mode != NO_TEACHER and self.learning_rate > 0:
            n = self.b_o.size
            row = self.trace[t + 1]
            backward(self.w_in_t, self.b_h, self.w_out, self.b_o, self.links, self.n_links,
                     self.unit, row[COL_HIDDEN:COL_HIDDEN + self.b_h.size],
                     row[COL_OUT:COL_OUT + n], row[COL_TARGET:COL_TARGET + n],
                     self.learning_rate, self.back, self.mode != RECORDED_INPUT,
                     self.mode != IMITATE)


compiled_methods(NetworkStep, "observe", "act", "learn")


@jit
def observe_into(row, x, y) -> None:
    """Both robots' angles into a trace row, with the posture error between them."""
    n = x.size
    for i in range(n):
        row[COL_X + i] = x[i]
        row[COL_Y + i] = y[i]
    row[COL_PE] = rms(row[COL_X:COL_X + n], row[COL_Y:COL_Y + n])


@jit
def imitate_into(mode, o, now, row, alpha, beta, clamp) -> None:
    """Under the imitation rule, step ``row``'s target for output ``o`` from the angles the
    robots have ``now`` (trace rows t and t + 1)."""
    if mode == IMITATE:
        n = o.size
        imitation_target(o, now[COL_X:COL_X + n], now[COL_Y:COL_Y + n], alpha, beta, clamp,
                         row[COL_TARGET:COL_TARGET + n])


def teaching_mode(trace: np.ndarray, n: int, teacher, word_input: bool) -> int:
    """The kernel's ``mode`` for ``teacher`` (NetworkController.kernel), the targets the
    action does not compute put into the trace now."""
    if teacher is None:
        trace[1:, COL_TARGET:COL_TARGET + n] = np.nan
        return NO_TEACHER
    if isinstance(teacher, str):
        return IMITATE
    trace[1:, COL_TARGET:COL_TARGET + n] = teacher
    return RECORDED_INPUT if word_input else RECORDED


class NetworkController:
    """The paper's controller: ``network`` taught by imitation (``imitation``'s rule) or by a
    recorded target, one step of backprop a control step."""

    def __init__(self, network: Network, imitation: ImitationConfig):
        self.network = network
        self.imitation = imitation

    @property
    def n_hidden(self) -> int:
        return self.network.n_hidden

    def kernel(self, trace: np.ndarray, unit: int, learning_rate: float, teacher,
               word_input: bool = False) -> NetworkStep:
        """The step kernel of one action on input ``unit``, writing ``trace``.  ``teacher``:
        None (no learning), "imitate", or a recorded target per step ((steps, 8): grounding
        transfer); ``word_input``: a recorded target learns on ``unit``'s input column
        alone.  The targets the action does not compute go into the trace now."""
        mode = teaching_mode(trace, self.network.n_out, teacher, word_input)
        net, rule = self.network, self.imitation
        return NetworkStep(net.w_in_t, net.b_h, net.w_out, net.b_o, net.links, net.n_links,
                           net.back, trace, int(unit), mode, float(learning_rate),
                           float(rule.alpha), float(rule.beta), bool(rule.clamp_target))

    def recall(self, unit: int) -> tuple[list[float], list[float]]:
        """The hidden and output activations for the word on ``unit``, nothing learned."""
        return self.network.forward(unit)

    def recall_action(self, unit: int, steps: int, rest: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
        """Fig. 3's recall: the hidden and output activations of each of an action's
        ``steps`` ((steps, hidden), (steps, outputs)) for the word on ``unit``, the robot not
        moving, nothing learned.  The output is the same at every step, so one forward pass
        serves them all; ``rest``, the robots' angles at rest (a trace row's first columns),
        is what a controller that feels its body would feel."""
        h, o = self.recall(unit)
        return np.tile(np.array(h), (steps, 1)), np.tile(np.array(o), (steps, 1))

    def pattern(self, unit: int, steps: int, rest: np.ndarray) -> list[float]:
        """The output a word calls up, for the choices a transfer makes from the learner's
        own recall (learner/transfer.py): here the one it gives at every step."""
        return self.recall(unit)[1]

    def finite(self) -> bool:
        return self.network.finite()
