"""The fused control step and the servo at its edges, as plain functions.

Written for the mutation run (bench/mutation.py, docs/TESTING.md).  tests/test_kernels.py holds
each kernel to its plain-Python reference; these hold ``control_step`` (what the episode loop
calls) to the kernels it is made of, with every parameter set to a distinct value, so that a
parameter read from the wrong slot, a teacher mode mixed up or a step skipped shows; and the
servo at the exact edges of its range.
"""

import math

import numpy as np
import pytest

from grounding.learner import kernels as lk
from grounding.learner.network import Network
from grounding.sim import kernels as sk

ALPHA, BETA, LR = 0.9, 0.7, 0.2
BAND, SCALE, DT, HOLD, TRACK = 0.3, 1.0 / 0.7, 0.01, 0.4, 0.9  # some outputs in the band


def _setup(mode, clamp=1, torque=0, unit=3, seed=0):
    net = Network.initial(np.random.default_rng(seed))
    rng = np.random.default_rng(seed + 1)
    a = np.zeros((4, lk.COL_HIDDEN + 8))
    a[0, lk.COL_X:lk.COL_X + 8] = rng.uniform(-2, 2, 8)  # far apart: targets leave [-1, 1]
    a[0, lk.COL_Y:lk.COL_Y + 8] = rng.uniform(-2, 2, 8)
    if mode in (lk.RECORDED, lk.RECORDED_INPUT):
        a[1:, lk.COL_TARGET:lk.COL_TARGET + 8] = rng.uniform(-0.9, 0.9, 8)
    spread = np.array([0, 1, 2, 3, 4, 5, 6, 6, 7, 7])
    table = np.zeros((sk.TABLE_ROWS, spread.size))
    table[sk.MAX_SPEED] = rng.uniform(0.5, 2.0, spread.size)
    table[sk.LOWER], table[sk.UPPER] = -10.0, 10.0
    table[sk.MAX_TORQUE] = rng.uniform(1.0, 5.0, spread.size)
    state = np.zeros((sk.STATE_ROWS, spread.size))
    state[sk.CURRENT] = rng.uniform(-1, 1, spread.size)
    start = rng.uniform(-0.1, 0.1, 8)
    fpar = np.array([ALPHA, BETA, LR, BAND, SCALE, DT, HOLD, TRACK, *start])
    first = np.array([0, 1, 2, 3, 4, 5, 6, 8])
    second = np.array([0, 1, 2, 3, 4, 5, 7, 9])
    ipar = np.array([unit, mode, clamp, torque, *first, *second], dtype=np.int64)
    return net, a, spread, table, state, fpar, ipar


def _step(t, net, a, spread, table, state, fpar, ipar):
    return lk.control_step(t, net.w_in_t, net.b_h, net.w_out, net.b_o, net.links, net.n_links,
                           net.back, a, spread, table, state, fpar, ipar)


def _same(a: Network, b: Network) -> bool:
    return all(np.array_equal(x, y) for x, y in zip(
        (a.w_in_t, a.b_h, a.w_out, a.b_o), (b.w_in_t, b.b_h, b.w_out, b.b_o), strict=True))


@pytest.mark.parametrize("clamp", [1, 0])
def test_an_imitation_step_is_forward_the_rule_the_servo_and_backward(clamp):
    net, a, spread, table, state, fpar, ipar = _setup(lk.IMITATE, clamp=clamp)
    ref = Network(net.weights())
    ref_state = state.copy()
    assert _step(0, net, a, spread, table, state, fpar, ipar)
    h, o = ref.forward(3)
    target = np.empty(8)
    lk.imitation_target(np.array(o), a[0, :8].copy(), a[0, 8:16].copy(), ALPHA, BETA,
                        bool(clamp), target)
    assert (np.abs(target) > 1.0).any() == (not clamp)  # the rule's range matters here
    np.testing.assert_array_equal(a[1, lk.COL_HIDDEN:], h)
    np.testing.assert_array_equal(a[1, lk.COL_OUT:lk.COL_OUT + 8], o)
    np.testing.assert_array_equal(a[1, lk.COL_TARGET:lk.COL_TARGET + 8], target)
    assert sk.servo_targets(np.array(o), spread, table, BAND, SCALE, DT, HOLD, TRACK,
                            ref_state)
    np.testing.assert_array_equal(state, ref_state)
    assert set(state[sk.GAINS]) == {HOLD, TRACK}  # joints held and joints moving
    ref.backward(3, h, o, target.tolist(), LR)
    assert _same(net, ref)


def test_the_next_step_first_reads_the_joints_into_its_row():
    net, a, spread, table, state, fpar, ipar = _setup(lk.IMITATE)
    _step(0, net, a, spread, table, state, fpar, ipar)
    a[1, lk.COL_X:lk.COL_X + 8] = np.linspace(-0.5, 0.5, 8)  # the demonstrator, after step 0
    state[sk.CURRENT] = np.linspace(0.1, 1.0, spread.size)  # the imitator's joints, read back
    _step(1, net, a, spread, table, state, fpar, ipar)
    first, second, start = ipar[4:12], ipar[12:20], fpar[8:16]
    y = (state[sk.CURRENT][first] + state[sk.CURRENT][second]) * 0.5 - start
    np.testing.assert_allclose(a[1, lk.COL_Y:lk.COL_Y + 8], y, rtol=0, atol=1e-15)
    pe = math.sqrt(np.mean((a[1, :8] - y) ** 2))
    assert a[1, lk.COL_PE] == pytest.approx(pe, abs=1e-15)
    # and the step's target comes from those angles
    target = np.empty(8)
    lk.imitation_target(a[2, lk.COL_OUT:lk.COL_OUT + 8].copy(), a[1, :8].copy(),
                        a[1, 8:16].copy(), ALPHA, BETA, True, target)
    np.testing.assert_array_equal(a[2, lk.COL_TARGET:lk.COL_TARGET + 8], target)


def test_the_last_row_is_only_read_out():
    net, a, spread, table, state, fpar, ipar = _setup(lk.IMITATE)
    for t in range(3):
        assert _step(t, net, a, spread, table, state, fpar, ipar)
    assert np.all(a[1:, lk.COL_OUT:lk.COL_OUT + 8] != 0)  # every step computed its output
    before = Network(net.weights())
    out = a[3, lk.COL_OUT:lk.COL_OUT + 8].copy()
    assert _step(3, net, a, spread, table, state, fpar, ipar)
    assert _same(net, before) and np.array_equal(a[3, lk.COL_OUT:lk.COL_OUT + 8], out)
    assert a[3, lk.COL_PE] > 0


@pytest.mark.parametrize("mode", [lk.RECORDED, lk.RECORDED_INPUT])
def test_a_recorded_step_learns_its_target_on_all_or_on_the_words_column(mode):
    net, a, spread, table, state, fpar, ipar = _setup(mode)
    ref = Network(net.weights())
    target = a[1, lk.COL_TARGET:lk.COL_TARGET + 8].copy()
    _step(0, net, a, spread, table, state, fpar, ipar)
    np.testing.assert_array_equal(a[1, lk.COL_TARGET:lk.COL_TARGET + 8], target)
    h, o = ref.forward(3)
    if mode == lk.RECORDED:
        ref.backward(3, h, o, target.tolist(), LR)
    else:
        ref.backward_input(3, h, o, target.tolist(), LR)
    assert _same(net, ref)


def test_without_a_teacher_nothing_is_learned_nor_written_as_target():
    net, a, spread, table, state, fpar, ipar = _setup(lk.NO_TEACHER)
    a[1:, lk.COL_TARGET:lk.COL_TARGET + 8] = math.nan
    ref = Network(net.weights())
    _step(0, net, a, spread, table, state, fpar, ipar)
    assert _same(net, ref) and np.all(np.isnan(a[1, lk.COL_TARGET:lk.COL_TARGET + 8]))


def test_a_torque_step_sends_output_times_max_torque():
    net, a, spread, table, state, fpar, ipar = _setup(lk.IMITATE, torque=1)
    before = state.copy()
    _step(0, net, a, spread, table, state, fpar, ipar)
    o = a[1, lk.COL_OUT:lk.COL_OUT + 8]
    np.testing.assert_array_equal(state[sk.TORQUE], o[spread] * table[sk.MAX_TORQUE])
    np.testing.assert_array_equal(state[sk.VELOCITY], before[sk.VELOCITY])  # no servo


def test_a_step_whose_output_is_not_a_command_changes_nothing():
    net, a, spread, table, state, fpar, ipar = _setup(lk.IMITATE)
    net.b_o[2] = math.nan
    ref, before = Network(net.weights()), state.copy()
    assert not _step(0, net, a, spread, table, state, fpar, ipar)
    np.testing.assert_array_equal(state, before)
    assert np.array_equal(net.w_in_t, ref.w_in_t) and np.array_equal(net.w_out, ref.w_out)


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
