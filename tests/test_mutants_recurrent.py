"""The recurrent controller's step kernel, called directly, and the session's programs.

Written for the mutation run (bench/mutation.py, docs/TESTING.md), where NUMBA_DISABLE_JIT
makes learner/recurrent.py's RecurrentStep plain Python.  The whole-action tests of
tests/test_recurrent.py run it without a teacher or with a recorded target on every weight;
these take each teaching mode through ``act`` and ``learn`` on a small constructed trace, with
the imitation rule's parameters set to values of their own (and a clamp that bites), and hold
each step to the kernels of learner/kernels.py called on the trace rows the step should read.
"""

import math
from types import SimpleNamespace

import numpy as np
import pytest
from episode_support import STEPS, TINY, config
from test_recurrent import _outputs

from grounding.config.experiment import ImitationConfig
from grounding.learner import kernels, recurrent
from grounding.learner.action import COL_HIDDEN, COL_OUT, COL_TARGET, COL_Y, ActionBuffer
from grounding.learner.controller import IMITATE, NO_TEACHER, RECORDED_INPUT
from grounding.learner.episode import Session
from grounding.learner.network import Network
from grounding.learner.recurrent import RecurrentController
from grounding.sim.demonstrator import combined_program
from grounding.sim.motor import ServoMotor

ALPHA, BETA, LR, UNIT = 0.9, 0.7, 0.2, 3
SHARED = ("b_h", "w_out", "b_o", "w_context", "w_proprio")


def _net(seed: int = 0) -> Network:
    return Network.initial(np.random.default_rng(seed), architecture="recurrent", n_proprio=8)


def _arrays(net: Network) -> dict[str, np.ndarray]:
    """Every weight and bias of ``net``, as its step kernel holds them."""
    return {name: getattr(net, name).copy() for name in ("w_in_t", *SHARED)}


def _assert_bits(after: dict, before: dict, names=None) -> None:
    """The arrays ``names`` (all) unchanged bit for bit (a -0.0 turned +0.0 would show)."""
    for name in names or before:
        assert after[name].tobytes() == before[name].tobytes(), name


def _step_kernel(net: Network, teacher, lr: float, clamp: bool = True, word_input=False):
    """An action's trace of 3 steps and the recurrent controller's kernel writing it, under
    a rule whose alpha, beta and clamp are each their own value."""
    rule = ImitationConfig(alpha=ALPHA, beta=BETA, clamp_target=clamp)
    trace = ActionBuffer(3, net.n_hidden).a
    return trace, RecurrentController(net, rule).kernel(trace, UNIT, lr, teacher, word_input)


def _far_apart(seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Demonstrator and imitator angles 3 rad apart on every joint, half one way and half the
    other: the rule's correction (about +-0.9) pushes most targets past +-1."""
    rng = np.random.default_rng(seed)
    y = rng.uniform(-0.5, 0.5, 8)
    return y + 3.0 * np.array([1, -1, 1, -1, 1, -1, 1, -1]), y


def _rule(o, x, y, clamp: bool) -> np.ndarray:
    """Section 2.2's target f + alpha * tanh(beta * (x - y)), written out per output."""
    t = np.array([o[i] + ALPHA * math.tanh(BETA * (x[i] - y[i])) for i in range(8)])
    return np.clip(t, -1.0, 1.0) if clamp else t


def _reference_step(net: Network, trace: np.ndarray, t: int, lr: float, shared: bool,
                    untaught: bool) -> None:
    """Step ``t``'s learning as the module docstring defines it, on ``net``: Elman's one-step
    gradient for the context row ``t`` holds, the angles row ``t`` felt, the hidden units and
    output row ``t + 1`` holds and its target."""
    row = trace[t + 1]
    kernels.backward_recurrent(net.w_in_t, net.w_context, net.w_proprio, net.b_h, net.w_out,
                               net.b_o, net.links, net.n_links, UNIT, trace[t, COL_HIDDEN:],
                               trace[t, COL_Y:COL_Y + 8], row[COL_HIDDEN:],
                               row[COL_OUT:COL_OUT + 8], row[COL_TARGET:COL_TARGET + 8], lr,
                               net.back, shared, untaught)


# ------------------------------------------------------------------ the imitation rule
@pytest.mark.parametrize("clamp", [True, False])
def test_an_imitation_step_targets_the_rule_of_the_angles_the_robots_have_now(clamp):
    """The target act writes into row t + 1 is the rule's, from row t's angles and the
    output it has just computed (what the feed-forward step does), with the config's alpha,
    beta and clamp; the output is forward_recurrent's for the word, the context of row t and
    the angles felt.  The angles are far apart, so the clamp changes some targets both ways
    and the unclamped ones leave [-1, 1]."""
    net = _net()
    trace, kernel = _step_kernel(net, "imitate", 0.0, clamp)
    assert kernel.mode == IMITATE
    for t in range(2):
        x, y = _far_apart(seed=t + 1)
        kernel.observe(t, x, y)
        o = kernel.act(t)
        h_ref, o_ref = _outputs(net.weights(), UNIT, trace[t, COL_HIDDEN:], y)
        np.testing.assert_array_equal(trace[t + 1, COL_HIDDEN:], h_ref)
        np.testing.assert_array_equal(o, o_ref)
        np.testing.assert_array_equal(trace[t + 1, COL_OUT:COL_OUT + 8], o_ref)
        expected = _rule(o_ref, x, y, clamp)
        target = trace[t + 1, COL_TARGET:COL_TARGET + 8]
        np.testing.assert_allclose(target, expected, rtol=0, atol=1e-12)
        unclamped = _rule(o_ref, x, y, False)
        assert unclamped.max() > 1.05 and unclamped.min() < -1.05  # the clamp bites
    assert not trace[3, COL_TARGET:].any()  # the step not acted has no target yet


def test_an_imitation_step_learns_the_one_step_gradient_towards_its_target():
    """learn after act is backward_recurrent on every weight (the imitation rule's targets
    are all taught) from the rows the module docstring names: the context of row t, the
    angles row t felt, the hidden and output units of row t + 1 and its target.  Step 1, whose
    context is step 0's hidden layer, is compared weight for weight with that computation."""
    net = _net(5)
    trace, kernel = _step_kernel(net, "imitate", LR)
    for t in range(2):
        x, y = _far_apart(seed=t + 7)
        kernel.observe(t, x, y)
        kernel.act(t)
        if t == 0:
            kernel.learn(t)
    ref = Network(net.weights())
    before = _arrays(net)
    kernel.learn(1)
    _reference_step(ref, trace, 1, LR, shared=True, untaught=False)
    after = _arrays(net)
    _assert_bits(after, _arrays(ref))
    for name in SHARED:
        assert not np.array_equal(after[name], before[name]), name  # each group learned
    rows = np.flatnonzero((after["w_in_t"] != before["w_in_t"]).any(axis=1))
    assert rows.tolist() == [UNIT]  # the heard word's input weights, no other word's


# ------------------------------------------------------------------ the recorded targets
def test_a_recorded_target_on_the_word_input_teaches_only_that_words_column():
    """word_input=True: a recorded target learns on the heard word's input weights alone,
    backward_recurrent's shared=False step (an output the cycle does not teach, NaN, left
    out); every weight another word uses, context and proprioception included, is unchanged
    bit for bit."""
    net = _net(2)
    teacher = np.random.default_rng(3).uniform(-0.9, 0.9, (3, 8))
    teacher[:, 5] = np.nan
    trace, kernel = _step_kernel(net, teacher, LR, word_input=True)
    assert kernel.mode == RECORDED_INPUT
    ref = Network(net.weights())
    before = _arrays(net)
    x, y = _far_apart()
    kernel.observe(0, x, y)
    kernel.act(0)
    np.testing.assert_array_equal(trace[1, COL_TARGET:COL_TARGET + 8], teacher[0])
    kernel.learn(0)
    _reference_step(ref, trace, 0, LR, shared=False, untaught=True)
    after = _arrays(net)
    _assert_bits(after, _arrays(ref))
    _assert_bits(after, before, SHARED)
    rows = np.flatnonzero((after["w_in_t"] != before["w_in_t"]).any(axis=1))
    assert rows.tolist() == [UNIT] and np.isfinite(after["w_in_t"]).all()


# ------------------------------------------------------------------ when nothing is learned
def test_a_step_without_a_teacher_learns_nothing_whatever_its_trace_holds():
    """A kernel whose mode says no teacher never learns, even at a learning rate above 0 and
    with finite targets in its trace (here a recorded teacher's, the mode then set to
    NO_TEACHER): every weight is unchanged bit for bit, and so is backprop's scratch."""
    net = _net(4)
    teacher = np.random.default_rng(6).uniform(-0.9, 0.9, (3, 8))
    trace, kernel = _step_kernel(net, teacher, LR)
    kernel = kernel._replace(mode=NO_TEACHER)
    net.back[:] = 0.25  # what a last step left there
    before = _arrays(net)
    x, y = _far_apart()
    for t in range(2):
        kernel.observe(t, x, y)
        kernel.act(t)
        kernel.learn(t)
    _assert_bits(_arrays(net), before)
    assert np.all(net.back == 0.25)
    np.testing.assert_array_equal(trace[1:, COL_TARGET:COL_TARGET + 8], teacher)


def test_at_learning_rate_zero_not_even_a_non_finite_target_reaches_a_weight():
    """Learning rate 0 means no backprop step at all, not a step of size 0: an imitation
    target made NaN by a NaN demonstrator angle (a physics blow-up, which the session
    reports as such after the action) leaves every weight as it was, bit for bit and finite;
    a step of size 0 would have made the weights NaN (0 * NaN)."""
    net = _net(8)
    trace, kernel = _step_kernel(net, "imitate", 0.0)
    before = _arrays(net)
    x, y = _far_apart()
    x[2] = np.nan
    kernel.observe(0, x, y)
    kernel.act(0)
    assert np.isnan(trace[1, COL_TARGET + 2])  # the target the step would learn from
    kernel.learn(0)
    _assert_bits(_arrays(net), before)


def test_backward_recurrent_by_default_lets_a_nan_target_reach_the_weights():
    """Without ``untaught`` a NaN target is a fault, not an untaught output (kernels.py's
    docstring): it spreads to that output's weights and bias and, through the error sent
    back, to the word's input weights and the shared context weights, where the run's
    checks find it."""
    net = _net(9)
    rng = np.random.default_rng(10)
    context, proprio = rng.uniform(-1, 1, 8), rng.uniform(-1, 1, 8)
    h, o = _outputs(net.weights(), UNIT, context, proprio)
    target = rng.uniform(-0.9, 0.9, 8)
    target[4] = np.nan
    kernels.backward_recurrent(net.w_in_t, net.w_context, net.w_proprio, net.b_h, net.w_out,
                               net.b_o, net.links, net.n_links, UNIT, context, proprio, h, o,
                               target, LR, net.back)
    assert np.isnan(net.b_o[4]) and np.isnan(net.w_out[4, net.links[4, 0]])
    assert np.isnan(net.w_in_t[UNIT]).any() and np.isnan(net.w_context).any()
    assert np.isfinite(np.delete(net.b_o, 4)).all()


def test_a_recall_runs_a_kernel_that_could_not_learn(monkeypatch):
    """A recall learns nothing twice over: its kernel has no teacher and a learning rate of
    0, so not even a step that learned could change a weight (a spy keeps the kernel
    run_still is given, and runs it)."""
    kept = []
    run = recurrent.run_still

    def spy(kernel, steps):
        kept.append(kernel)
        run(kernel, steps)

    monkeypatch.setattr(recurrent, "run_still", spy)
    net = _net(11)
    before = _arrays(net)
    RecurrentController(net, ImitationConfig()).recall_action(UNIT, 4, np.zeros(COL_OUT))
    (kernel,) = kept
    assert kernel.mode == NO_TEACHER and kernel.learning_rate == 0.0 and kernel.unit == UNIT
    _assert_bits(_arrays(net), before)


# ------------------------------------------------------------------ the session's programs
def _session() -> Session:
    """A session without a network in a world without physics: the sim config and a real
    servo (whose programs are the basic words' half-sine pushes, sim/demonstrator.py: no
    physics step is needed to write one), all the session's demonstrator reads."""
    cfg = config(motor="servo")
    motor = ServoMotor.build(cfg.sim, range(8), [(-1.0, 1.0)] * 8)
    return Session(SimpleNamespace(config=cfg.sim, motor=motor), None, TINY, cfg)


def test_a_sessions_program_is_the_demonstrators_for_each_word_asked():
    """Session.program gives, word after word, the servo's program of the basic words the
    lexicon says the word is made of (tiny lexicon: GRAB is both arms closing at once, CARRY
    GRAB's arms and MOVE_FORWARD), each word's own, not the first word's asked."""
    s = _session()
    basic = {"CLOSE_LEFT_ARM": ["CLOSE_LEFT_ARM"],
             "GRAB": ["CLOSE_LEFT_ARM", "CLOSE_RIGHT_ARM"],
             "CARRY": ["CLOSE_LEFT_ARM", "CLOSE_RIGHT_ARM", "MOVE_FORWARD"]}
    programs = {word: s.program(word) for word in basic}
    for word, words in basic.items():
        expected = combined_program(words, STEPS, s.config.sim)
        np.testing.assert_array_equal(programs[word], expected, err_msg=word)
    assert not np.array_equal(programs["GRAB"], programs["CLOSE_LEFT_ARM"])
    assert not np.array_equal(programs["CARRY"], programs["GRAB"])
