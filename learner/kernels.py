"""The learner's arithmetic of one control step, compiled: the network and the imitation rule.

A training step does a few hundred floating-point operations on 8-element vectors.  In plain
Python they cost more than half as much as the physics; compiled with numba, about a
microsecond (bench/bench_sim.py).  Every function here performs the same IEEE operations in the
same order as the plain-Python code it replaced (sums accumulate left to right, no fused
multiply-add, libm's tanh), so the step data are the same to the bit: tests/test_kernels.py
checks each one against a plain-Python reference on random inputs, and a run's /step payload
hash did not change.

The network keeps, per input unit, its column of input weights as one row of ``w_in_t``
(inputs x hidden), and per output the hidden units it is connected to (``links``, the first
``n_links`` of each row): a masked connection is never read, so a modular net computes exactly
what its modules do.
"""

from __future__ import annotations

import math

import numba

from grounding.sim import direct
from grounding.sim import kernels as sim_kernels

jit = numba.njit(cache=True, nogil=True)


@jit
def forward(w_in_t, b_h, w_out, b_o, links, n_links, unit, h, o):
    """Hidden and output activations for the word on input ``unit`` (the bipolar sigmoid
    2 / (1 + e^-x) - 1 is tanh(x / 2)), written into ``h`` and ``o``."""
    for k in range(b_h.size):
        h[k] = math.tanh(0.5 * (w_in_t[unit, k] + b_h[k]))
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
def imitation_target(o, x, y, alpha, beta, clamp, target):
    """The imitation algorithm of section 2.2, the teaching input for the network:

        f(t+1) = f(t) + g(x(t), y(t)),   g = alpha * tanh(beta * (x - y))

    with x the demonstrator's and y the imitator's joint angles and f the imitator's motor
    output.  The paper prints g as alpha * (2 / (1 + exp(-2 beta (x - y)))) - 1, whose
    bracket would give -0.5 at x = y; the intended alpha * tanh(beta (x - y)) is what is used
    (DESIGN.md).  With ``clamp`` (imitation.clamp_target, a departure: the paper does not bound
    it) the estimate is kept inside the output range [-1, 1] of the bipolar units."""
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


# ---------------------------------------------------------------- one control step, fused
# The action buffer A of the hot loop: row 0 holds the angles before the first step; row r the
# record of step r - 1 (the angles after it, and the output, target, posture error and hidden
# activations it computed).  Columns:
# demonstrator, imitator, output, target, posture error, hidden
COL_X, COL_Y, COL_OUT, COL_TARGET, COL_PE, COL_HIDDEN = 0, 8, 16, 24, 32, 33
# Modes of a step's teacher: none (a test), the imitation rule, a recorded target (transfer,
# written into A's target columns beforehand; NaN in an output the cycle does not teach), and
# a recorded target that learns on the heard word's input column alone (backward's
# shared=False).
NO_TEACHER, IMITATE, RECORDED, RECORDED_INPUT = 0, 1, 2, 3
# ipar: unit, mode, clamp, torque motor, then the readout pairs (first[8], second[8]);
# fpar: alpha, beta, lr, deadband, scale, dt, hold gain, track gain, then start angles[8].
IPAR_PAIRS, FPAR_START = 4, 8


@jit
def control_step(t, w_in_t, b_h, w_out, b_o, links, n_links, back, A, spread, table, state,
                 fpar, ipar) -> bool:
    """Everything between two physics steps but the physics and pybullet's I/O.

    First the end of step t - 1 (t > 0): the imitator's 8 angles from the joint positions the
    loop has just read (the motor state's CURRENT row) into row t, and row t's posture error.
    Then step t (t < rows - 1): the network's output for the word heard, the teacher's target
    from the angles of row t, the motor targets for that output, and one backprop step (the
    command goes out before the weights change, as section 2.2 orders them).  False, with the
    motor state unchanged, if the output is not a valid command (a NaN weight).
    """
    unit, mode, clamp, torque = ipar[0], ipar[1], ipar[2], ipar[3]
    n_out = b_o.size
    if t > 0:
        sim_kernels.readout(state[sim_kernels.CURRENT], ipar[IPAR_PAIRS:IPAR_PAIRS + n_out],
                            ipar[IPAR_PAIRS + n_out:IPAR_PAIRS + 2 * n_out],
                            fpar[FPAR_START:FPAR_START + n_out], A[t, COL_Y:COL_Y + n_out])
        A[t, COL_PE] = rms(A[t, COL_X:COL_X + n_out], A[t, COL_Y:COL_Y + n_out])
    if t >= A.shape[0] - 1:
        return True
    row = A[t + 1]
    h = row[COL_HIDDEN:COL_HIDDEN + b_h.size]
    o = row[COL_OUT:COL_OUT + n_out]
    target = row[COL_TARGET:COL_TARGET + n_out]
    forward(w_in_t, b_h, w_out, b_o, links, n_links, unit, h, o)
    if mode == IMITATE:
        imitation_target(o, A[t, COL_X:COL_X + n_out], A[t, COL_Y:COL_Y + n_out], fpar[0],
                         fpar[1], clamp != 0, target)
    if torque:
        ok = sim_kernels.torques(o, spread, table, state)
    else:
        ok = sim_kernels.servo_targets(o, spread, table, fpar[3], fpar[4], fpar[5], fpar[6],
                                       fpar[7], state)
    if not ok:
        return False
    lr = fpar[2]
    if mode != NO_TEACHER and lr > 0:
        backward(w_in_t, b_h, w_out, b_o, links, n_links, unit, h, o, target, lr, back,
                 mode != RECORDED_INPUT, mode != IMITATE)
    return True


# What ``action_loop`` returns beside the steps done: sim/direct.py's DONE or a failed call's
# code, or REFUSED (step t's output was not a valid command).
REFUSED = -1


@jit
def action_loop(n, w_in_t, b_h, w_out, b_o, links, n_links, back, A, spread, table, state,
                fpar, ipar, fn, handle, robot, obj, joints, q_index, u_index, velocity_gains,
                forces, torque, pointer, clock, base, object_pose):
    """A whole action of ``n`` steps in compiled code, the robot's I/O through pybullet's C
    API (sim/direct.py): per step ``control_step`` then ``sim.direct.step``, and after the
    last one the end of it, exactly as the Python loop of learner/episode.py does.  ``base``
    and ``object_pose``: (n, 7) rows for the poses, or (n, 0) when they are not logged.
    Returns the steps whose I/O completed and DONE, or the step at which it stopped and why."""
    for t in range(n):
        if not control_step(t, w_in_t, b_h, w_out, b_o, links, n_links, back, A, spread,
                            table, state, fpar, ipar):
            return t, REFUSED
        code = direct.step(fn, handle, robot, obj, joints, q_index, u_index, velocity_gains,
                           forces, torque, pointer, clock, state, base[t], object_pose[t])
        if code != direct.DONE:
            return t, code
    control_step(n, w_in_t, b_h, w_out, b_o, links, n_links, back, A, spread, table, state,
                 fpar, ipar)
    return n, direct.DONE
