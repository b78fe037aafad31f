"""The follow-up's controller: an Elman simple recurrent network (network.architecture =
"recurrent"; Stramandinoli, Marocco & Cangelosi 2012 moved the 2006 model to one), not the
2006 paper's.

Its hidden units hear the word (the same localist input), the context (the previous step's
hidden activations, empty before an action's first step) and, with
``network.proprioception``, the imitator's own 8 driven angles as it observes them before
the step.  So its output can change within an action, where the paper's network, which hears
only the word, gives one output for a whole action.  It learns at every control step, as
section 2.2 says, by Elman's one-step gradient (learner/kernels.py ``backward_recurrent``):
the context is an input like any other, copied from the last step and never differentiated
through (config/experiment.py NetworkConfig says why that and not truncated backprop).

The context needs no array of its own: the trace's hidden columns of row ``t`` are the hidden
activations of step ``t - 1`` (row 0: zeros, before the first step), so step ``t`` reads its
context from row ``t`` and writes its hidden units into row ``t + 1``; the proprioceptive
angles are row ``t``'s imitator angles, which ``observe(t)`` has just written.  The step
kernel is another class of the same three methods as the paper's (learner/controller.py),
compiled into the same backend loops.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from grounding.sim.compiled import compiled_methods

from .action import COL_HIDDEN, COL_OUT, COL_TARGET, COL_Y
from .controller import (
    IMITATE,
    NO_TEACHER,
    RECORDED_INPUT,
    NetworkController,
    imitate_into,
    observe_into,
    teaching_mode,
)
from .kernels import backward_recurrent, forward_recurrent, jit


class RecurrentStep(NamedTuple):
    """The recurrent network's step kernel for one action (NetworkStep's fields, and the
    context and proprioceptive weights)."""

    w_in_t: np.ndarray
    w_context: np.ndarray  # (hidden, hidden): context unit j into hidden unit k at [k, j]
    w_proprio: np.ndarray  # (hidden, 0 or 8)
    b_h: np.ndarray
    w_out: np.ndarray
    b_o: np.ndarray
    links: np.ndarray
    n_links: np.ndarray
    back: np.ndarray
    trace: np.ndarray
    unit: int
    mode: int
    learning_rate: float
    alpha: float
    beta: float
    clamp: bool

    def observe(self, t, x, y) -> None:
        observe_into(self.trace[t], x, y)

    def act(self, t):
        n, m = self.b_o.size, self.b_h.size
        now, row = self.trace[t], self.trace[t + 1]
        o = row[COL_OUT:COL_OUT + n]
        forward_recurrent(self.w_in_t, self.w_context, self.w_proprio, self.b_h, self.w_out,
                          self.b_o, self.links, self.n_links, self.unit,
                          now[COL_HIDDEN:COL_HIDDEN + m],
                          now[COL_Y:COL_Y + self.w_proprio.shape[1]],
                          row[COL_HIDDEN:COL_HIDDEN + m], o)
        imitate_into(self.mode, o, now, row, self.alpha, self.beta, self.clamp)
        return o

    def learn(self, t) -> None:
        if self.mode != NO_TEACHER and self.learning_rate > 0:
            n, m = self.b_o.size, self.b_h.size
            now, row = self.trace[t], self.trace[t + 1]
            backward_recurrent(self.w_in_t, self.w_context, self.w_proprio, self.b_h,
                               self.w_out, self.b_o, self.links, self.n_links, self.unit,
                               now[COL_HIDDEN:COL_HIDDEN + m],
                               now[COL_Y:COL_Y + self.w_proprio.shape[1]],
                               row[COL_HIDDEN:COL_HIDDEN + m], row[COL_OUT:COL_OUT + n],
                               row[COL_TARGET:COL_TARGET + n], self.learning_rate, self.back,
                               self.mode != RECORDED_INPUT, self.mode != IMITATE)


compiled_methods(RecurrentStep, "observe", "act", "learn")


@jit
def run_still(kernel, steps) -> None:
    """A recall's steps: the kernel acts ``steps`` times on the rows its trace holds (the
    robots at rest), nothing observed, nothing learned."""
    for t in range(steps):
        kernel.act(t)


class RecurrentController(NetworkController):
    """The recurrent network taught as the paper's is (NetworkController): by imitation or a
    recorded target, one step of backprop a control step."""

    def kernel(self, trace: np.ndarray, unit: int, learning_rate: float, teacher,
               word_input: bool = False) -> RecurrentStep:
        mode = teaching_mode(trace, self.network.n_out, teacher, word_input)
        net, rule = self.network, self.imitation
        return RecurrentStep(net.w_in_t, net.w_context, net.w_proprio, net.b_h, net.w_out,
                             net.b_o, net.links, net.n_links, net.back, trace, int(unit), mode,
                             float(learning_rate), float(rule.alpha), float(rule.beta),
                             bool(rule.clamp_target))

    def recall_action(self, unit: int, steps: int, rest: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
        """Fig. 3's recall, step by step: the network runs ``steps`` steps on the word with
        its context carried from step to step, the robot not moving (its proprioception, if
        it has one, reads the rest posture ``rest`` at every step), nothing learned."""
        m, n = self.network.n_hidden, self.network.n_out
        trace = np.zeros((steps + 1, COL_HIDDEN + m))
        trace[:, :COL_OUT] = rest
        run_still(self.kernel(trace, unit, 0.0, None), steps)
        return trace[1:, COL_HIDDEN:].copy(), trace[1:, COL_OUT:COL_OUT + n].copy()

    def pattern(self, unit: int, steps: int, rest: np.ndarray) -> list[float]:
        """The output a word calls up over its recall, step by step, averaged."""
        return self.recall_action(unit, steps, rest)[1].mean(axis=0).tolist()


def controller_for(network, imitation) -> NetworkController:
    """The controller of ``network``: the paper's, or the recurrent one (a session without
    a network, which only asks for the demonstrator's programs, gets the paper's)."""
    recurrent = network is not None and network.recurrent
    return (RecurrentController if recurrent else NetworkController)(network, imitation)
