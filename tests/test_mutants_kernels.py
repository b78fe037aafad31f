"""The control step and the servo at its edges, as plain functions.

Written for the mutation run (bench/mutation.py, docs/TESTING.md).  tests/test_kernels.py holds
each kernel to its plain-Python reference; these hold the step a backend runs between two
physics steps (``sim.stepio.base.between``: the readout, the network's kernel of
learner/controller.py, the motor) to the kernels it is made of, with every parameter set to a
distinct value, so that a parameter read from the wrong field, a teacher mode mixed up or a
step skipped shows; and the servo at the exact edges of its range.
"""

import math

import numpy as np
import pytest

from grounding.config.experiment import ImitationConfig
from grounding.learner import controller as lc
from grounding.learner import kernels as lk
from grounding.learner.action import COL_HIDDEN, COL_OUT, COL_PE, COL_TARGET, COL_X, COL_Y
from grounding.learner.network import Network
from grounding.sim import kernels as sk
from grounding.sim.motor import ServoMotor, TorqueMotor
from grounding.sim.stepio.base import between, finish
from grounding.sim.world import Readout

ALPHA, BETA, LR = 0.9, 0.7, 0.2
BAND, SCALE, DT, HOLD, TRACK = 0.3, 1.0 / 0.7, 0.01, 0.4, 0.9  # some outputs in the band
FIRST = np.array([0, 1, 2, 3, 4, 5, 6, 8])
SECOND = np.array([0, 1, 2, 3, 4, 5, 7, 9])


class Step:
    """One action's control steps of a fresh network, with every parameter its own value."""

    def __init__(self, teacher, clamp=True, torque=False, unit=3, seed=0, word_input=False):
        self.net = Network.initial(np.random.default_rng(seed))
        rng = np.random.default_rng(seed + 1)
        self.a = np.zeros((4, COL_HIDDEN + 8))
        spread = np.array([0, 1, 2, 3, 4, 5, 6, 6, 7, 7])
        table = np.zeros((sk.TABLE_ROWS, spread.size))
        table[sk.MAX_SPEED] = rng.uniform(0.5, 2.0, spread.size)
        table[sk.LOWER], table[sk.UPPER] = -10.0, 10.0
        table[sk.MAX_TORQUE] = rng.uniform(1.0, 5.0, spread.size)
        self.state = np.zeros((sk.STATE_ROWS, spread.size))
        self.state[sk.CURRENT] = rng.uniform(-2, 2, spread.size)  # far apart: targets leave
        self.x = rng.uniform(-2, 2, (4, 8))  # [-1, 1]
        self.readout = Readout(FIRST, SECOND, rng.uniform(-0.1, 0.1, 8))
        self.motor = (TorqueMotor(spread, table, np.zeros(spread.size), np.zeros(spread.size))
                      if torque else
                      ServoMotor(spread, table, np.ones(spread.size), np.ones(spread.size),
                                 BAND, SCALE, DT, HOLD, TRACK))
        if isinstance(teacher, str) and teacher == "recorded":
            teacher = rng.uniform(-0.9, 0.9, (3, 8))
        self.teacher = teacher
        rule = ImitationConfig(alpha=ALPHA, beta=BETA, clamp_target=clamp)
        self.kernel = lc.NetworkController(self.net, rule).kernel(self.a, unit, LR, teacher,
                                                                  word_input)
        self.y = np.empty(8)

    def __call__(self, t) -> bool:
        return between(t, self.kernel, self.readout, self.motor, self.state, self.x[t], self.y)

    def end(self, t) -> None:
        finish(t, self.kernel, self.readout, self.state, self.x[t], self.y)

    def angles(self) -> np.ndarray:
        """The imitator's 8 angles from the joints as they are now (the readout)."""
        q = self.state[sk.CURRENT]
        return (q[FIRST] + q[SECOND]) * 0.5 - self.readout.start


def _same(a: Network, b: Network) -> bool:
    return all(np.array_equal(x, y) for x, y in zip(
        (a.w_in_t, a.b_h, a.w_out, a.b_o), (b.w_in_t, b.b_h, b.w_out, b.b_o), strict=True))


@pytest.mark.parametrize("clamp", [True, False])
def test_an_imitation_step_is_forward_the_rule_the_servo_and_backward(clamp):
    s = Step("imitate", clamp=clamp)
    ref = Network(s.net.weights())
    ref_state = s.state.copy()
    y = s.angles()
    assert s(0)
    np.testing.assert_array_equal(s.a[0, COL_X:COL_X + 8], s.x[0])
    np.testing.assert_allclose(s.a[0, COL_Y:COL_Y + 8], y, rtol=0, atol=1e-15)
    h, o = ref.forward(3)
    target = np.empty(8)
    lk.imitation_target(np.array(o), s.x[0].copy(), s.a[0, COL_Y:COL_Y + 8].copy(), ALPHA,
                        BETA, clamp, target)
    assert (np.abs(target) > 1.0).any() == (not clamp)  # the rule's range matters here
    np.testing.assert_array_equal(s.a[1, COL_HIDDEN:], h)
    np.testing.assert_array_equal(s.a[1, COL_OUT:COL_OUT + 8], o)
    np.testing.assert_array_equal(s.a[1, COL_TARGET:COL_TARGET + 8], target)
    assert sk.servo_targets(np.array(o), s.motor.spread, s.motor.table, BAND, SCALE, DT, HOLD,
                            TRACK, ref_state)
    np.testing.assert_array_equal(s.state, ref_state)
    assert set(s.state[sk.GAINS]) == {HOLD, TRACK}  # joints held and joints moving
    ref.backward(3, h, o, target.tolist(), LR)
    assert _same(s.net, ref)


def test_each_step_first_reads_the_joints_into_its_row():
    s = Step("imitate")
    s(0)
    s.state[sk.CURRENT] = np.linspace(0.1, 1.0, s.state.shape[1])  # the joints, read back
    y = s.angles()
    s(1)
    np.testing.assert_array_equal(s.a[1, COL_X:COL_X + 8], s.x[1])
    np.testing.assert_allclose(s.a[1, COL_Y:COL_Y + 8], y, rtol=0, atol=1e-15)
    pe = math.sqrt(np.mean((s.x[1] - y) ** 2))
    assert s.a[1, COL_PE] == pytest.approx(pe, abs=1e-15)
    # and the step's target comes from those angles
    target = np.empty(8)
    lk.imitation_target(s.a[2, COL_OUT:COL_OUT + 8].copy(), s.x[1].copy(),
                        s.a[1, COL_Y:COL_Y + 8].copy(), ALPHA, BETA, True, target)
    np.testing.assert_array_equal(s.a[2, COL_TARGET:COL_TARGET + 8], target)


def test_the_last_row_is_only_read_out():
    s = Step("imitate")
    for t in range(3):
        assert s(t)
    assert np.all(s.a[1:, COL_OUT:COL_OUT + 8] != 0)  # every step computed its output
    before = Network(s.net.weights())
    out = s.a[3, COL_OUT:COL_OUT + 8].copy()
    s.end(3)
    assert _same(s.net, before) and np.array_equal(s.a[3, COL_OUT:COL_OUT + 8], out)
    np.testing.assert_array_equal(s.a[3, COL_X:COL_X + 8], s.x[3])
    assert s.a[3, COL_PE] > 0


@pytest.mark.parametrize("word_input", [False, True])
def test_a_recorded_step_learns_its_target_on_all_or_on_the_words_column(word_input):
    s = Step("recorded", word_input=word_input)
    ref = Network(s.net.weights())
    target = s.a[1, COL_TARGET:COL_TARGET + 8].copy()
    np.testing.assert_array_equal(target, s.teacher[0])  # written before the first step
    s(0)
    np.testing.assert_array_equal(s.a[1, COL_TARGET:COL_TARGET + 8], target)
    h, o = ref.forward(3)
    if word_input:
        ref.backward_input(3, h, o, target.tolist(), LR)
    else:
        ref.backward(3, h, o, target.tolist(), LR)
    assert _same(s.net, ref)


def test_without_a_teacher_nothing_is_learned_nor_written_as_target():
    s = Step(None)
    ref = Network(s.net.weights())
    s(0)
    assert _same(s.net, ref) and np.all(np.isnan(s.a[1:, COL_TARGET:COL_TARGET + 8]))
    assert s.kernel.mode == lc.NO_TEACHER


def test_a_torque_step_sends_output_times_max_torque():
    s = Step("imitate", torque=True)
    before = s.state.copy()
    s(0)
    o = s.a[1, COL_OUT:COL_OUT + 8]
    np.testing.assert_array_equal(s.state[sk.TORQUE],
                                  o[s.motor.spread] * s.motor.table[sk.MAX_TORQUE])
    np.testing.assert_array_equal(s.state[sk.VELOCITY], before[sk.VELOCITY])  # no servo


def test_a_step_whose_output_is_not_a_command_changes_nothing():
    s = Step("imitate")
    s.net.b_o[2] = math.nan
    ref, before = Network(s.net.weights()), s.state.copy()
    assert not s(0)
    np.testing.assert_array_equal(s.state, before)
    assert np.array_equal(s.net.w_in_t, ref.w_in_t) and np.array_equal(s.net.w_out, ref.w_out)


# ------------------------------------------------------------------ the servo at its edges
def _servo(v, ref, lo, hi, speed=1.0, dt=0.25, moving=1.0):
    spread = np.array([0])
    table = np.zeros((sk.TABLE_ROWS, 1))
    table[sk.MAX_SPEED], table[sk.LOWER], table[sk.UPPER] = speed, lo, hi
    state = np.zeros((sk.STATE_ROWS, 1))
    state[sk.REFERENCE], state[sk.MOVING], state[sk.CURRENT] = ref, moving, ref
    assert sk.servo_targets(np.array([v]), spread, table, 0.0, 1.0, dt, 0.1, 0.2, state)
    return state[sk.REFERENCE, 0], state[sk.VELOCITY, 0], state[sk.GAINS, 0]


def test_a_reference_that_lands_exactly_on_a_stop_stops_there():
    assert _servo(1.0, 0.5, -1.0, 0.75) == (0.75, 0.0, 0.2)  # 0.5 + 1 * 0.25 = the upper stop
    assert _servo(-1.0, -0.5, -0.75, 1.0) == (-0.75, 0.0, 0.2)
    assert _servo(1.0, 0.25, -1.0, 0.75) == (0.5, 1.0, 0.2)  # inside: moves at full speed


def test_a_range_of_zero_width_holds_the_joint_at_its_one_angle():
    assert _servo(1.0, 0.5, 0.5, 0.5) == (0.5, 0.0, 0.2)
    # lower > upper: no range, the reference moves freely
    assert _servo(1.0, 0.5, 1.0, -1.0) == (0.75, 1.0, 0.2)
