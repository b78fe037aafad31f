"""The Python step backend's live demonstrator, the backend choice's note, a motor's spread and
the records' offsets, each on a small constructed input.

Written for the mutation run (bench/mutation.py, docs/TESTING.md): one action of a live world
with a hand-made demonstrator program (a run of one command, a run of another, the first
again), so what the backend sends, observes and hands its ``physics`` shows against the
program itself; the fallback note's words and its way onto stderr; the dtypes the compiled
code is typed by, where a mutant would change them and nothing else.
"""

from __future__ import annotations

import io
import sys

import numpy as np
import pybullet as p
import pytest
from episode_support import config, session

from grounding.learner.action import COL_X, COL_Y, ActionBuffer
from grounding.learner.replication import open_world
from grounding.logging import cdr, message_records
from grounding.logging.mcap_layout import MESSAGE_HEADER
from grounding.sim import kernels
from grounding.sim.body import OUTPUT_KINDS, per_kind
from grounding.sim.motor import ServoMotor, TorqueMotor
from grounding.sim.stepio import choice
from grounding.sim.stepio.base import Live, Replay
from grounding.sim.stepio.pyapi import PythonStepIO

RUN = 5  # steps of each command of the program below
SHOULDER = "shoulder_upper_arm_left"  # the URDF joint of output 0


@pytest.fixture(scope="module")
def live_cfg():
    return config(demonstrator_replay=False)


@pytest.fixture(scope="module")
def world(live_cfg):
    with open_world(live_cfg) as w:
        yield w


def program() -> np.ndarray:
    """(3 * RUN, 8): output 0 at +0.5 for RUN steps, at -0.5 for RUN, at +0.5 again for RUN;
    the other outputs 0 throughout.  Three commands: the third equals the first, not its
    neighbour."""
    a, b = np.zeros(8), np.zeros(8)
    a[0], b[0] = 0.5, -0.5
    return np.array([a] * RUN + [b] * RUN + [a] * RUN)


def act(world, live_cfg, demonstration):
    """One action of seed 0's untrained network (no learning) beside ``demonstration``,
    through pybullet's Python functions: (ActionRun, the action's trace)."""
    s, _ = session(world, live_cfg)
    buf = ActionBuffer(demonstration.steps, s.controller.n_hidden)
    kernel = s.controller.kernel(buf.a, 0, 0.0, None)
    return PythonStepIO(world).run_action(kernel, demonstration), buf


# ------------------------------------------------------------------ the live demonstrator
def test_a_live_demonstrators_commands_are_sent_as_they_change(world, live_cfg, monkeypatch):
    """The demonstrator is told a command when its program's row differs from the row before
    (and at step 0): for the program above, +0.5, -0.5, +0.5 once each, after the reset's
    zeros.  Sending every step, or comparing with the first row instead of the one before,
    sends another list."""
    prog = program()
    sent = []
    real = world.command

    def spy(role, output):
        if role == 0:
            sent.append(np.array(output, dtype=np.float64))
        real(role, output)

    monkeypatch.setattr(world, "command", spy)
    run, _ = act(world, live_cfg, Live(prog))
    assert run.steps == len(prog) and run.error is None and not run.refused
    # independently: the first row of each run of equal rows
    starts = [t for t in range(len(prog)) if t == 0 or tuple(prog[t]) != tuple(prog[t - 1])]
    assert starts == [0, RUN, 2 * RUN]
    expected = [np.zeros(8)] + [prog[t] for t in starts]  # the reset commands zeros first
    assert len(sent) == len(expected)
    for got, want in zip(sent, expected, strict=True):
        np.testing.assert_array_equal(got, want)


def test_physics_gets_a_live_programs_change_mask_and_none_for_a_replay(world, live_cfg,
                                                                        monkeypatch):
    """``physics(t, live, changed)``: for a live demonstrator, ``changed`` is the bool mask of
    the steps whose command differs from the step before's (True at 0, RUN and 2 * RUN);
    for a replayed one there are no commands to send, and it is None (sim/stepio/pyapi.py's
    signature)."""
    given = []
    real = PythonStepIO.physics

    def spy(self, t, live, changed):
        given.append((t, live, changed))
        real(self, t, live, changed)

    monkeypatch.setattr(PythonStepIO, "physics", spy)
    prog = program()
    act(world, live_cfg, Live(prog))
    masks = [changed for _, _, changed in given]
    assert [t for t, _, _ in given] == list(range(len(prog)))
    assert all(m is masks[0] for m in masks)  # one mask for the action
    want = np.zeros(len(prog), dtype=bool)
    want[[0, RUN, 2 * RUN]] = True
    assert masks[0].dtype == np.bool_ and masks[0].tolist() == want.tolist()

    given.clear()
    n = 4
    replay = Replay(np.zeros((n + 1, 8)), np.zeros((n, 7)), np.zeros((n, 7)))
    act(world, live_cfg, replay)
    assert [(t, live, changed) for t, live, changed in given] == [(t, None, None)
                                                                  for t in range(n)]


def test_a_live_demonstrators_first_observation_is_its_own_posture(world, live_cfg,
                                                                   monkeypatch):
    """Before the first step the controller observes the demonstrator's angles as the
    demonstrator stands.  Both robots reset to the same posture, so here the demonstrator's
    shoulder is turned 0.2 rad after every reset: trace row 0's demonstrator columns must be
    its reading (the shoulder 0.2 rad from the imitator's), the imitator's its own."""
    real = world.reset

    def turned():
        real()
        joint = world.joint_index[SHOULDER]
        q = p.getJointState(world.robots[0], joint, physicsClientId=world.client)[0]
        p.resetJointState(world.robots[0], joint, q + 0.2, 0.0, physicsClientId=world.client)

    monkeypatch.setattr(world, "reset", turned)
    turned()
    demonstrator, imitator = world.angles(0), world.angles(1)
    assert demonstrator[0] == pytest.approx(imitator[0] + 0.2)
    np.testing.assert_array_equal(demonstrator[1:], imitator[1:])
    _, buf = act(world, live_cfg, Live(program()))
    np.testing.assert_array_equal(buf.a[0, COL_X:COL_X + 8], demonstrator)
    np.testing.assert_array_equal(buf.a[0, COL_Y:COL_Y + 8], imitator)


# ------------------------------------------------------------------ the backend's note
def test_the_fallback_note_says_why_and_what_the_world_does_instead():
    """The note a user reads when the C API is not used: the reason in parentheses, then
    what the world does instead, word for word."""
    assert choice.fallback_note("a reason") == (
        "pybullet's C API is not used here (a reason); the world steps through pybullet's "
        "Python functions: the same data, slower")


def test_a_note_is_written_through_at_once_even_to_a_block_buffered_stderr(monkeypatch):
    """``announce`` flushes: its line is in the stream's bytes when it returns, even where
    stderr is a block-buffered stream (a redirected one that is not line buffered), not
    whenever that buffer next fills or the process exits.  Said once, prefixed ``note:``."""
    raw = io.BytesIO()
    monkeypatch.setattr(sys, "stderr", io.TextIOWrapper(raw, encoding="utf-8",
                                                        line_buffering=False))
    monkeypatch.setattr(choice, "_announced", set())
    choice.announce("a note")
    assert raw.getvalue() == b"note: a note\n"
    choice.announce("a note")
    assert raw.getvalue() == b"note: a note\n"


# ------------------------------------------------------------------ what compiled code is typed by
@pytest.mark.parametrize("motor", [TorqueMotor, ServoMotor], ids=lambda m: m.__name__)
def test_a_motor_built_from_int32_outputs_spreads_them_as_int64(live_cfg, motor):
    """A motor is a typed record (sim/compiled.py): the compiled loop is typed by its fields,
    and ``spread`` is int64 whatever integers it was built from (an int32 array is numpy's
    default int on some platforms), so one cached loop serves every world.  Its values and
    the per-kind constants it picks are the outputs' own."""
    sim = live_cfg.sim
    outputs = [0, 1, 2, 3, 4, 5, 6, 6, 7, 7]
    limits = [(-1.0 - i, 1.0 + i) for i in range(len(outputs))]
    m = motor.build(sim, np.array(outputs, dtype=np.int32), limits)
    assert m.spread.dtype == np.int64 and m.spread.tolist() == outputs
    kinds = [OUTPUT_KINDS[o] for o in outputs]
    if motor is TorqueMotor:
        scale = per_kind(sim, "max_torque")
        np.testing.assert_array_equal(m.table[kernels.MAX_TORQUE], [scale[k] for k in kinds])
        np.testing.assert_array_equal(m.damping,
                                      [per_kind(sim, "joint_damping")[k] for k in kinds])
    np.testing.assert_array_equal(m.table[kernels.LOWER], [lo for lo, _ in limits])
    np.testing.assert_array_equal(m.table[kernels.UPPER], [hi for _, hi in limits])


def test_records_hands_the_kernel_unsigned_offsets_one_record_apart(monkeypatch):
    """``records`` packs one channel's block in row order: record ``i`` at ``i * size``, the
    offsets uint64 (pack_at's docstring: unsigned indices are what lets numba compile its
    byte loops to vector copies), the buffer flat; and the records are the rows' payloads
    behind their headers."""
    seen = []
    real = message_records.pack_at

    def spy(out, offsets, size, *rest):
        seen.append((out.shape, offsets.dtype, offsets.tolist(), size))
        real(out, offsets, size, *rest)

    monkeypatch.setattr(message_records, "pack_at", spy)
    layout = cdr.TRIAL_LAYOUT
    n = 3
    rows = np.random.default_rng(1).integers(0, 256, n * layout.rows.itemsize,
                                             np.uint8).view(layout.rows)
    gather = cdr.gather(layout)
    times = np.array([5, 6, 7], np.uint64)
    got = message_records.records(gather, 0x05, 2, 0, times, rows)
    size = MESSAGE_HEADER + gather.size
    assert seen == [((n * size,), np.dtype(np.uint64), [0, size, 2 * size], size)]
    payloads = cdr.encode(rows, layout)
    assert got.shape == (n, size)
    assert got[:, MESSAGE_HEADER:].tobytes() == payloads.tobytes()
