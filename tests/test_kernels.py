"""The compiled kernels compute what the plain-Python code they replaced computed, to the bit.

The references below are that code (the network, the imitation rule, the servo, the readout and
the posture error as they stood before learner/kernels.py and sim/kernels.py), kept here as the
specification; each kernel is run on random inputs, including the branches' edges (the servo's
deadband and joint limits), and must give identical floats.
"""

import math

import numpy as np
import pytest

from grounding.learner import kernels
from grounding.learner.network import Network
from grounding.sim import kernels as sim_kernels


# ------------------------------------------------------------------ the plain-Python references
def ref_forward(w_in_cols, b_h, w_out_rows, b_o, links, unit):
    h = [math.tanh(0.5 * (c + b)) for c, b in zip(w_in_cols[unit], b_h, strict=True)]
    out = []
    for row, ks, s in zip(w_out_rows, links, b_o, strict=True):
        for k in ks:
            s += row[k] * h[k]
        out.append(math.tanh(0.5 * s))
    return h, out


def ref_backward(w_in_cols, b_h, w_out_rows, b_o, links, unit, h, out, target, lr):
    """(An output whose target is NaN is skipped: no weight of it changes and it sends no
    error back, as the kernel's ``untaught`` does.)"""
    back = [0.0] * len(b_h)
    for i, (t, o, row, ks) in enumerate(zip(target, out, w_out_rows, links, strict=True)):
        if math.isnan(t):
            continue
        di = (t - o) * 0.5 * (1.0 - o * o)
        for k in ks:
            back[k] += row[k] * di
            row[k] += lr * di * h[k]
        b_o[i] += lr * di
    col = w_in_cols[unit]
    for k, (bk, hk) in enumerate(zip(back, h, strict=True)):
        dk = bk * 0.5 * (1.0 - hk * hk)
        col[k] += lr * dk
        b_h[k] += lr * dk


def ref_imitation(output, x, y, alpha, beta, clamp=True):
    target = [f + alpha * math.tanh(beta * (a - b)) for f, a, b in zip(output, x, y, strict=True)]
    return [1.0 if t > 1.0 else -1.0 if t < -1.0 else t for t in target] if clamp else target


def ref_servo(out, spread, max_speed, limits, band, dt, hold, track, reference, moving,
              current):
    scale = 1.0 / (1.0 - band)
    velocity, gains = [], []
    for j, (i, speed, (lo, hi)) in enumerate(zip(spread, max_speed, limits, strict=True)):
        o = out[i]
        if -band < o < band or o == 0.0:
            if moving[j]:
                reference[j] = current[j]
                moving[j] = False
            velocity.append(0.0)
            gains.append(hold)
        else:
            if not moving[j]:
                reference[j] = current[j]
                moving[j] = True
            v = (o - band if o > 0 else o + band) * scale * speed
            r = reference[j] + v * dt
            if lo <= hi and not lo < r < hi:
                r = lo if r <= lo else hi
                v = 0.0
            reference[j] = r
            velocity.append(v)
            gains.append(track)
    return velocity, gains


def ref_rms(x, y):
    return math.sqrt(sum([(a - b) * (a - b) for a, b in zip(x, y, strict=True)]) / len(x))


# ------------------------------------------------------------------ the comparisons
@pytest.mark.parametrize("architecture", ["modular", "full"])
def test_forward_and_backward_match_plain_python_bit_for_bit(architecture):
    rng = np.random.default_rng(3)
    net = Network.initial(rng, architecture=architecture)
    w = net.weights()
    cols = [list(map(float, w.w_in[:, j])) for j in range(w.w_in.shape[1])]
    b_h, rows, b_o = list(map(float, w.b_hidden)), [list(map(float, r)) for r in w.w_out], \
        list(map(float, w.b_out))
    links = [[k for k in range(8) if w.mask[i, k]] for i in range(8)]
    for step in range(300):
        unit = int(rng.integers(26))
        target = rng.uniform(-1, 1, 8).tolist()
        lr = float(rng.choice([0.05, 0.01, 0.3]))
        h_ref, o_ref = ref_forward(cols, b_h, rows, b_o, links, unit)
        h, o = net.forward(unit)
        assert h == h_ref and o == o_ref, step
        ref_backward(cols, b_h, rows, b_o, links, unit, h_ref, o_ref, target, lr)
        net.backward(unit, h, o, target, lr)
        got = net.weights()
        assert got.w_in.T.tolist() == cols and got.b_hidden.tolist() == b_h
        assert got.w_out.tolist() == rows and got.b_out.tolist() == b_o


def test_an_untaught_output_is_skipped_and_a_taught_one_learns_as_before():
    """backward's ``untaught``: an output whose target is NaN changes nothing and sends no
    error back; every other output learns exactly as without the flag (so a cycle that
    teaches every output is the same step, to the bit)."""
    rng = np.random.default_rng(6)
    nets = [Network.initial(np.random.default_rng(3)) for _ in range(3)]
    w = nets[0].weights()
    cols = [list(map(float, w.w_in[:, j])) for j in range(w.w_in.shape[1])]
    b_h, rows, b_o = list(map(float, w.b_hidden)), [list(map(float, r)) for r in w.w_out], \
        list(map(float, w.b_out))
    links = [[k for k in range(8) if w.mask[i, k]] for i in range(8)]
    skipped = 0
    for step in range(300):
        unit = int(rng.integers(26))
        target = rng.uniform(-1, 1, 8)
        untaught = rng.random(8) < 0.4
        target[untaught] = math.nan
        skipped += int(untaught.sum())
        h, o = ref_forward(cols, b_h, rows, b_o, links, unit)
        ref_backward(cols, b_h, rows, b_o, links, unit, h, o, target.tolist(), 0.05)
        net = nets[0]
        hh, oo = np.array(h), np.array(o)
        kernels.backward(*net._params, unit, hh, oo, target, 0.05, net.back, True, True)
        got = net.weights()
        assert got.w_in.T.tolist() == cols and got.b_hidden.tolist() == b_h, step
        assert got.w_out.tolist() == rows and got.b_out.tolist() == b_o, step
        full = rng.uniform(-1, 1, 8)  # nothing untaught: the flag changes no float
        for flag, other in ((False, nets[1]), (True, nets[2])):
            hh, oo = (np.array(v) for v in other.forward(unit))
            kernels.backward(*other._params, unit, hh, oo, full, 0.05, other.back, True, flag)
        assert nets[1].weights().w_out.tolist() == nets[2].weights().w_out.tolist()
        assert nets[1].weights().w_in.tolist() == nets[2].weights().w_in.tolist()
    assert skipped > 500


@pytest.mark.parametrize("clamp", [True, False])
def test_the_imitation_rule_matches_plain_python(clamp):
    rng = np.random.default_rng(4)
    for _ in range(200):
        o, x, y = rng.uniform(-1, 1, 8), rng.normal(0, 2, 8), rng.normal(0, 2, 8)
        out = np.empty(8)
        kernels.imitation_target(o, x, y, 0.5, 0.5, clamp, out)
        assert out.tolist() == ref_imitation(o.tolist(), x.tolist(), y.tolist(), 0.5, 0.5, clamp)


def test_the_servo_matches_plain_python_across_its_branches():
    rng = np.random.default_rng(5)
    spread = [0, 1, 2, 3, 4, 5, 6, 6, 7, 7]
    max_speed = [3.0] * 4 + [4.0] * 6
    limits = [(0.0, 1.5708)] * 4 + [(-1.5708, 1.5708)] * 2 + [(0.0, -1.0)] * 4
    band, dt, hold, track = 0.05, 0.01, 1.0, 0.2
    table = np.zeros((sim_kernels.TABLE_ROWS, 10))
    table[sim_kernels.MAX_SPEED] = max_speed
    table[sim_kernels.LOWER] = [lo for lo, _ in limits]
    table[sim_kernels.UPPER] = [hi for _, hi in limits]
    state = np.zeros((sim_kernels.STATE_ROWS, 10))
    reference, moving = [0.0] * 10, [False] * 10
    for step in range(2000):
        # commands at and around the deadband's edges, zero, and large
        o = rng.choice([0.0, 0.05, -0.05, 0.0499999, 0.0500001, 1.0, -1.0], 8) \
            if step % 3 == 0 else rng.uniform(-1, 1, 8)
        current = rng.uniform(-1.7, 1.7, 10)
        state[sim_kernels.CURRENT] = current
        v_ref, g_ref = ref_servo(o.tolist(), spread, max_speed, limits, band, dt, hold, track,
                                 reference, moving, current.tolist())
        ok = sim_kernels.servo_targets(o, np.array(spread), table, band, 1.0 / (1.0 - band), dt,
                                       hold, track, state)
        assert ok
        assert state[sim_kernels.VELOCITY].tolist() == v_ref, step
        assert state[sim_kernels.GAINS].tolist() == g_ref, step
        assert state[sim_kernels.REFERENCE].tolist() == reference, step
        assert [bool(m) for m in state[sim_kernels.MOVING]] == moving, step


def test_a_command_outside_the_range_changes_no_motor_state():
    state = np.ones((sim_kernels.STATE_ROWS, 10))
    table = np.ones((sim_kernels.TABLE_ROWS, 10))
    spread = np.array([0, 1, 2, 3, 4, 5, 6, 6, 7, 7])
    for bad in (1.0000001, -2.0, math.nan):
        o = np.zeros(8)
        o[5] = bad
        assert not sim_kernels.servo_targets(o, spread, table, 0.05, 1.0, 0.01, 1.0, 0.2, state)
        assert not sim_kernels.torques(o, spread, table, state)
        assert np.all(state == 1.0)


def test_readout_and_posture_error_match_plain_python():
    rng = np.random.default_rng(6)
    first = np.array([0, 1, 2, 3, 4, 5, 6, 8])
    second = np.array([0, 1, 2, 3, 4, 5, 7, 9])
    for _ in range(500):
        q, start = rng.normal(0, 2, 10), rng.normal(0, 1, 8)
        start[:6] = 0.0
        angles = np.empty(8)
        sim_kernels.readout(q, first, second, start, angles)
        expected = [(q[a] + q[b]) * 0.5 - s for a, b, s in zip(first, second, start, strict=True)]
        assert angles.tolist() == expected
        x, y = rng.normal(0, 1, 8), rng.normal(0, 1, 8)
        assert kernels.rms(x, y) == ref_rms(x.tolist(), y.tolist())
