"""The motors' and the readout's arithmetic per control step, compiled (learner/kernels.py says
why, and promises the bits; tests/test_kernels.py holds it).

A robot's motor state is one (6, joints) array, shared by the world and the compiled control
loop: the rows below.  The motor's constants are one (4, joints) table: max speed, the joint's
lower and upper limit (lower > upper: none) and max torque.
"""

from __future__ import annotations

import numba

jit = numba.njit(cache=True, nogil=True)

# rows of a robot's motor state
REFERENCE, MOVING, CURRENT, VELOCITY, GAINS, TORQUE = range(6)
STATE_ROWS = 6
# rows of a motor's table
MAX_SPEED, LOWER, UPPER, MAX_TORQUE = range(4)
TABLE_ROWS = 4


@jit
def valid(o) -> bool:
    """Every command a number in [-1, 1] (a NaN fails the comparison)."""
    for i in range(o.size):
        if not abs(o[i]) <= 1.0:
            return False
    return True


@jit
def servo_targets(o, spread, table, band, scale, dt, hold, track, state) -> bool:
    """Per driven joint, the servo's speed (VELOCITY), reference angle (REFERENCE, its position
    target) and position gain (GAINS) for the commands ``o``; ``Motor.targets`` in
    sim/motor.py says why each branch is there.  REFERENCE and MOVING are the servo's memory,
    CURRENT the joints' positions at the last readout.  False, changing nothing, if a command
    is not a number in [-1, 1]."""
    if not valid(o):
        return False
    for j in range(spread.size):
        v = o[spread[j]]
        if (-band < v < band) or v == 0.0:
            if state[MOVING, j]:
                state[REFERENCE, j] = state[CURRENT, j]
                state[MOVING, j] = 0.0
            state[VELOCITY, j] = 0.0
            state[GAINS, j] = hold
        else:
            if not state[MOVING, j]:
                state[REFERENCE, j] = state[CURRENT, j]
                state[MOVING, j] = 1.0
            if v > 0:
                speed = (v - band) * scale * table[MAX_SPEED, j]
            else:
                speed = (v + band) * scale * table[MAX_SPEED, j]
            r = state[REFERENCE, j] + speed * dt
            lo, hi = table[LOWER, j], table[UPPER, j]
            if lo <= hi and not (lo < r < hi):
                r = lo if r <= lo else hi
                speed = 0.0
            state[REFERENCE, j] = r
            state[VELOCITY, j] = speed
            state[GAINS, j] = track
    return True


@jit
def torques(o, spread, table, state) -> bool:
    """Section 2.2 as printed: each driven joint's torque (TORQUE) is its output times max
    torque.  False, changing nothing, if a command is not a number in [-1, 1]."""
    if not valid(o):
        return False
    for j in range(spread.size):
        state[TORQUE, j] = o[spread[j]] * table[MAX_TORQUE, j]
    return True


@jit
def readout(q, first, second, start, angles):
    """The 8 driven angles from the driven joints' positions: per output the mean of its one
    or two joints ((q + q) / 2 is q exactly), less its angle at the action's start (wheels)."""
    for i in range(angles.size):
        angles[i] = (q[first[i]] + q[second[i]]) * 0.5 - start[i]
