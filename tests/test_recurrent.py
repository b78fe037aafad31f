"""The recurrent controller (network.architecture = "recurrent"): its one-step gradient, its
context, and its runs under both motors.

Elman's one-step gradient takes the context as an input (the previous step's hidden
activations, copied): the loss of step t is (target - output)^2 / 2 for that step's word,
context and proprioception, and a step with learning rate lr moves every parameter by
-lr * dLoss/dparameter.  Central differences of the network's own forward pass, with the
context and the angles held, give the gradient to compare with, in all six groups.
"""

import dataclasses

import numpy as np
import pytest

from grounding.config.experiment import ImitationConfig, load_config, to_toml
from grounding.experiment.runner import run
from grounding.learner import kernels
from grounding.learner.action import COL_HIDDEN, COL_OUT, COL_Y, ActionBuffer
from grounding.learner.checkpoint import Checkpoint, CheckpointError
from grounding.learner.lexicon import Lexicon
from grounding.learner.network import Network, Weights
from grounding.learner.recurrent import RecurrentController, controller_for
from grounding.logging.reader import read_log

GROUPS = ("w_in", "b_hidden", "w_out", "b_out", "w_context", "w_proprio")
EPS = 1e-6


def _outputs(w: Weights, unit: int, context: np.ndarray, proprio: np.ndarray) -> np.ndarray:
    net = Network(w)
    h, o = np.empty(net.n_hidden), np.empty(net.n_out)
    kernels.forward_recurrent(net.w_in_t, net.w_context, net.w_proprio, net.b_h, net.w_out,
                              net.b_o, net.links, net.n_links, unit, context, proprio, h, o)
    return h, o


def _loss(w: Weights, unit, context, proprio, target) -> float:
    return 0.5 * float(np.sum((target - _outputs(w, unit, context, proprio)[1]) ** 2))


def _copy(w: Weights) -> Weights:
    return Weights(*(None if a is None else a.copy() for a in dataclasses.astuple(w)))


def numeric_gradient(w: Weights, unit, context, proprio, target) -> dict[str, np.ndarray]:
    grads = {}
    for group in GROUPS:
        values = getattr(w, group)
        grad = np.zeros_like(values)
        for index in np.ndindex(values.shape):
            if group == "w_out" and w.mask[index] == 0:
                continue
            plus, minus = _copy(w), _copy(w)
            getattr(plus, group)[index] += EPS
            getattr(minus, group)[index] -= EPS
            grad[index] = (_loss(plus, unit, context, proprio, target)
                           - _loss(minus, unit, context, proprio, target)) / (2 * EPS)
        grads[group] = grad
    return grads


@pytest.mark.parametrize("outputs", ["modular", "full"])
@pytest.mark.parametrize("seed,unit", [(2, 3), (11, 25)])
def test_a_recurrent_step_follows_the_numeric_gradient_of_every_group(outputs, seed, unit):
    rng = np.random.default_rng(seed)
    net = Network.initial(rng, architecture="recurrent", recurrent_outputs=outputs, n_proprio=8)
    context, proprio = rng.uniform(-1, 1, 8), rng.uniform(-1.5, 1.5, 8)
    target = rng.uniform(-0.9, 0.9, 8)
    before = net.weights()
    expected = numeric_gradient(before, unit, context, proprio, target)
    h, o = _outputs(before, unit, context, proprio)
    lr = 0.01
    kernels.backward_recurrent(net.w_in_t, net.w_context, net.w_proprio, net.b_h, net.w_out,
                               net.b_o, net.links, net.n_links, unit, context, proprio, h, o,
                               target, lr, net.back)
    after = net.weights()
    for group in GROUPS:
        step = (getattr(after, group) - getattr(before, group)) / -lr
        np.testing.assert_allclose(step, expected[group], rtol=1e-5, atol=1e-9,
                                   err_msg=f"{outputs} {group}")
        assert np.abs(expected[group]).max() > 1e-4, group  # each comparison tests something
    assert np.all(after.w_out[after.mask == 0] == 0)


def test_the_word_input_step_leaves_every_shared_weight_alone():
    rng = np.random.default_rng(4)
    net = Network.initial(rng, architecture="recurrent", n_proprio=8)
    context, proprio, target = rng.uniform(-1, 1, 8), rng.uniform(-1, 1, 8), np.zeros(8)
    before = net.weights()
    h, o = _outputs(before, 5, context, proprio)
    kernels.backward_recurrent(net.w_in_t, net.w_context, net.w_proprio, net.b_h, net.w_out,
                               net.b_o, net.links, net.n_links, 5, context, proprio, h, o,
                               target, 0.1, net.back, False)
    after = net.weights()
    for group in ("b_hidden", "w_out", "b_out", "w_context", "w_proprio"):
        assert np.array_equal(getattr(after, group), getattr(before, group)), group
    changed = np.flatnonzero((after.w_in != before.w_in).any(axis=0))
    assert changed.tolist() == [5]


def _action(net: Network, unit: int, steps: int, teacher, lr: float, angles: np.ndarray):
    """An action's steps as a backend calls them, the robots held at ``angles``."""
    controller = controller_for(net, ImitationConfig())
    action = ActionBuffer(steps, net.n_hidden)
    kernel = controller.kernel(action.a, unit, lr, teacher)
    x = np.zeros(8)
    for t in range(steps):
        kernel.observe(t, x, angles[t])
        kernel.act(t)
        kernel.learn(t)
    return action


def test_the_context_is_the_last_steps_hidden_layer_and_starts_empty():
    rng = np.random.default_rng(3)
    net = Network.initial(rng, architecture="recurrent", n_proprio=8)
    angles = rng.uniform(-1, 1, (30, 8))
    a = _action(net, 2, 30, None, 0.0, angles).a
    hidden = a[1:, COL_HIDDEN:]
    assert np.abs(np.diff(hidden, axis=0)).max() > 1e-3  # it changes within the action
    for t in range(30):
        context = a[t, COL_HIDDEN:]  # row 0: zeros
        h, o = _outputs(net.weights(), 2, context, angles[t])
        np.testing.assert_array_equal(hidden[t], h)
        np.testing.assert_array_equal(a[t + 1, COL_OUT:COL_OUT + 8], o)
    assert not a[0, COL_HIDDEN:].any()


def _sequence_error(n_proprio: int, epochs: int) -> tuple[float, float]:
    """A target that changes half-way through an action, learned step by step while the
    body's angles (held here, as a recall holds them) change or not with it: the mean error
    of output 0 before and after ``epochs`` training actions."""
    net = Network.initial(np.random.default_rng(0), architecture="recurrent",
                          n_proprio=n_proprio)
    steps = 40
    target = np.zeros((steps, 8))
    target[:20, 0], target[20:, 0] = 0.8, -0.8
    angles = np.zeros((steps, 8))
    angles[20:, 0] = 1.0  # the joint a first part moves has arrived

    def error() -> float:
        a = _action(net, 1, steps, None, 0.0, angles).a
        return float(np.abs(a[1:, COL_OUT] - target[:, 0]).mean())

    first = error()
    for _ in range(epochs):
        _action(net, 1, steps, target, 0.05, angles)
    return first, error()


def test_a_sequence_is_learned_step_by_step_from_what_the_body_feels():
    first, last = _sequence_error(8, 200)
    assert last < 0.3 * first


def test_without_proprioception_the_one_step_gradient_cannot_time_a_switch():
    """The context alone settles within a few steps of an action whose word does not change,
    and the one-step gradient does not reach back to make it count: the output ends near the
    target's mean, the limit docs/RECURRENT.md states."""
    first, last = _sequence_error(0, 200)
    assert last > 0.6


def test_a_recall_runs_the_context_on_and_feels_the_body_at_rest():
    rng = np.random.default_rng(9)
    net = Network.initial(rng, architecture="recurrent", n_proprio=8)
    controller = RecurrentController(net, ImitationConfig())
    rest = np.zeros(COL_OUT)
    rest[COL_Y:COL_Y + 8] = rng.uniform(-1, 1, 8)
    h, o = controller.recall_action(4, 25, rest)
    held = _action(net, 4, 25, None, 0.0, np.tile(rest[COL_Y:COL_Y + 8], (25, 1))).a
    np.testing.assert_array_equal(h, held[1:, COL_HIDDEN:])
    np.testing.assert_array_equal(o, held[1:, COL_OUT:COL_OUT + 8])
    assert controller.pattern(4, 25, rest) == o.mean(axis=0).tolist()


def test_a_recurrent_checkpoint_without_its_proprioceptive_weights_is_refused(tmp_path):
    rng = np.random.default_rng(1)
    net = Network.initial(rng, architecture="recurrent", n_proprio=8)
    config = load_config(overrides={"network": {"architecture": "recurrent"}})
    path = Checkpoint(net, Lexicon.load(), to_toml(config), rng.bit_generator.state, "BG", 0,
                      1).save(tmp_path / "cp.npz")
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files if k != "w_proprio"}
    np.savez(tmp_path / "half.npz", **arrays)
    with pytest.raises(CheckpointError, match="come together"):
        Checkpoint.load(tmp_path / "half.npz")


@pytest.mark.parametrize("motor", ["servo", "torque"])
def test_a_recurrent_run_learns_through_the_compiled_loop_under_both_motors(motor, tmp_path):
    """A short run of the recurrent net with proprioception under each motor: the step
    backend is the compiled one, and the hidden units change within a test action."""
    config = load_config(preset="smoke", overrides={
        "network": {"architecture": "recurrent", "proprioception": True},
        "sim": {"motor": motor}, "run": {"jobs": 1, "report": False, "replay": False}})
    outcome = run(config, tmp_path / "run", show_progress=False)
    assert outcome.status == "complete"
    assert set(outcome.summary["step_io"]) == {"c_api"}  # the compiled loop, not the fallback
    steps = read_log(outcome.run_dir / "rep-000.mcap").steps
    test = steps[steps["stage"] == 3]
    first = test[test["trial"] == 0]["hidden"]
    assert np.abs(np.diff(first, axis=0)).max() > 1e-3


@pytest.mark.parametrize("proprioception", [False, True])
def test_fig3_records_each_recalled_step_and_trains_towards_that_sequence(proprioception):
    """Fig. 3 with the recurrent net: each recall is the network's output step by step, the
    robots standing at rest (and, with proprioception, felt at rest), nothing learned; each
    training cycle's target is its recall, step for step."""
    from episode_support import STEPS, TINY, ctx, session

    from grounding.learner.replication import open_world

    cfg = load_config(preset="learning", overrides={
        "curriculum": {"steps_per_action": STEPS, "transfer": "sequential"},
        "network": {"architecture": "recurrent", "proprioception": proprioception}})
    with open_world(cfg) as world:
        s, sink = session(world, cfg)
        world.reset()
        rest = np.zeros(COL_OUT)
        world.read(0, rest[:8])
        world.read(1, rest[COL_Y:COL_Y + 8])
        before = s.net.weights()
        expected = {p: s.controller.recall_action(TINY.words[p].unit, STEPS, rest)
                    for p in ("CLOSE_LEFT_ARM",)}
        s.transfer(ctx("HG1", "GRAB"), 0.03)
    steps = sink.steps()
    recall, train = steps[:STEPS], steps[STEPS:2 * STEPS]
    h, o = expected["CLOSE_LEFT_ARM"]
    np.testing.assert_allclose(recall["output"], o, atol=1e-6)
    np.testing.assert_allclose(recall["hidden"], h, atol=1e-6)
    assert np.abs(np.diff(recall["output"], axis=0)).max() > 1e-4  # a sequence, not a copy
    assert np.all(recall["imitator_angles"] == recall["imitator_angles"][:1])
    assert np.all(recall["learning_rate"] == 0)
    taught = np.isfinite(train["target"])  # the outputs this cycle teaches (cycle_teaches)
    assert taught.any()
    np.testing.assert_array_equal(train["target"][taught], recall["output"][taught])
    assert not np.array_equal(s.net.weights().w_context, before.w_context)
