"""The compiled record paths against their numpy references, byte for byte.

logging/message_records.py builds a block's Message records in one pass, and
logging/step_records.py fills a block's step records in one compiled loop; both replaced numpy
code that is kept here as the reference.  Random rows cover
every byte, NaNs included; the edge cases are the ones the compiled code could get wrong where
numpy would not: a sequence number past 2**32, log times beyond int64, poses that are views
with a zero stride (a recall's), and inputs numpy would have refused.
"""

import numpy as np
import pytest

from grounding.learner.action import (
    COL_HIDDEN,
    COL_OUT,
    COL_PE,
    COL_TARGET,
    COL_X,
    COL_Y,
    ActionBuffer,
    TrialContext,
)
from grounding.learner.records import ActionRecord
from grounding.logging import cdr, message_records
from grounding.logging.mcap_layout import MESSAGE_HEADER, RECORD_PREFIX, message_record_dtype
from grounding.logging.schema import PHASE_CODE, STAGE_CODE, empty_steps
from grounding.logging.step_records import fill
from grounding.logging.writer import McapLogWriter
from grounding.sim.stepio.base import Poses

OPCODE = 0x05  # MCAP's Message


def _random_rows(layout, n, seed):
    raw = np.random.default_rng(seed).integers(0, 256, n * layout.rows.itemsize, np.uint8)
    return raw.view(layout.rows)


def _reference(payloads, channel, first, times):
    """What logging/container.py built with numpy before (mcap_layout's structured dtype)."""
    n, size = payloads.shape
    recs = np.empty(n, dtype=message_record_dtype(size))
    recs["opcode"] = OPCODE
    recs["record_length"] = MESSAGE_HEADER - RECORD_PREFIX + size
    recs["channel_id"] = channel
    recs["sequence"] = np.arange(first, first + n, dtype=np.uint64) & 0xFFFFFFFF
    recs["log_time"] = times
    recs["publish_time"] = times
    recs["payload"] = payloads.view(f"V{size}").reshape(n)
    return recs.view(np.uint8).reshape(n, -1)


@pytest.mark.parametrize("layout", [cdr.STEP_LAYOUT, cdr.TRIAL_LAYOUT], ids=lambda x: x.name)
def test_records_from_rows_are_the_cdr_payloads_with_their_headers(layout):
    rows = _random_rows(layout, 37, seed=len(layout.name))
    times = np.arange(37, dtype=np.uint64) * 10_000_000 + 5
    got = message_records.records(cdr.gather(layout), OPCODE, 3, 11, times, rows)
    assert got.tobytes() == _reference(cdr.encode(rows, layout), 3, 11, times).tobytes()


def test_records_of_whole_payloads_and_the_sequence_past_32_bits():
    payloads = np.random.default_rng(1).integers(0, 256, (5, 9), np.uint8)
    first = 2**32 - 2
    times = np.array([1, 2**40, 2**63 + 7, 2**64 - 2, 2**64 - 1], np.uint64)
    got = message_records.records(message_records.whole(9), OPCODE, 65535, first, times,
                                  payloads)
    assert got.tobytes() == _reference(payloads, 65535, first, times).tobytes()
    sequences = got[:, 11:15].copy().view("<u4").ravel()
    assert sequences.tolist() == [2**32 - 2, 2**32 - 1, 0, 1, 2]


@pytest.mark.parametrize("times, last, back", [
    ([1, 2, 3], 0, False), ([5, 5, 5], 5, False), ([1, 2, 3], 2, True), ([3, 2], 0, True),
    ([-1, 2], 0, True), ([0], 0, False)])
def test_goes_back(times, last, back):
    t = np.array(times, np.int64)
    assert message_records.goes_back(t, np.int64(last)) is back


def test_goes_back_compares_uint64_exactly():
    t = np.array([2**63 + 1, 2**63 + 2], np.uint64)
    assert not message_records.goes_back(t, np.uint64(2**63 + 1))
    assert message_records.goes_back(t, np.uint64(2**63 + 2))
    # beyond 2**53, a float comparison could not tell these apart
    assert message_records.goes_back(np.array([2**60], np.uint64), np.uint64(2**60 + 1))


def _writer(tmp_path):
    return McapLogWriter(tmp_path / "a.mcap", urdf="<robot/>", words=["W"], metadata={})


def test_writer_log_times_of_any_integer_dtype_and_the_order_checked(tmp_path):
    rows = _random_rows(cdr.STEP_LAYOUT, 2, seed=0)
    with _writer(tmp_path) as w:
        w.write_steps(rows, np.array([10, 20], np.int32))
        w.write_steps(rows, np.array([20, 30], np.uint16))
        with pytest.raises(ValueError, match="backwards"):
            w.write_steps(rows, np.array([29, 40], np.int8))
        w.write_steps(rows, np.array([2**63, 2**64 - 1], np.uint64))
        with pytest.raises(ValueError, match="backwards"):  # int64 cannot reach the last time
            w.write_steps(rows, np.array([2**62, 2**62], np.int64))
        with pytest.raises(ValueError, match="backwards"):
            w.write_trial(np.zeros(1, cdr.TRIAL_LAYOUT.rows)[0], 5)
        with pytest.raises(TypeError):
            w.write_steps(rows, np.array([2.0**64, 2.0**64]))


def test_writer_refuses_rows_of_another_dtype(tmp_path):
    with _writer(tmp_path) as w, pytest.raises(TypeError, match="dtype"):
        w.write_steps(np.zeros(2, [("step", "<u4")]), np.array([1, 2]))


# ------------------------------------------------------------------ the step records
def _block_reference(action, rows, first_step, ctx, phase, unit, cycle, lr, poses):
    """The numpy block that the compiled fill replaced."""
    b = empty_steps(rows)
    b["step"] = np.arange(first_step, first_step + rows)
    b["stage"] = STAGE_CODE[ctx.stage]
    b["epoch"] = ctx.epoch
    b["trial"] = ctx.trial
    b["trial_step"] = np.arange(rows)
    b["phase"] = PHASE_CODE[phase]
    b["word"] = unit
    b["cycle"] = cycle
    b["demonstrator_angles"] = action.column(COL_X, rows)
    b["imitator_angles"] = action.column(COL_Y, rows)
    out, target = action.column(COL_OUT, rows), action.column(COL_TARGET, rows)
    b["output"] = out
    b["target"] = target
    b["hidden"] = action.column(COL_HIDDEN, rows, action.n_hidden)
    b["error"] = target - out
    b["posture_error"] = action.a[1:rows + 1, COL_PE]
    b["learning_rate"] = lr
    if poses is not None:
        b["demonstrator_base_pose"] = poses.demonstrator_base[:rows]
        b["imitator_base_pose"] = poses.imitator_base[:rows]
        b["demonstrator_object_pose"] = poses.demonstrator_object[:rows]
        b["imitator_object_pose"] = poses.imitator_object[:rows]
    return b


def _action(pose_form, seed=0):
    rng = np.random.default_rng(seed)
    n = 30
    action = ActionBuffer(n, 8)
    action.a[:] = rng.normal(0, 3, action.a.shape)
    action.a[5:9, COL_TARGET:COL_TARGET + 8] = np.nan  # no teacher there
    action.a[3, COL_OUT] = np.inf
    action.a[4, COL_Y] = 1e300  # beyond float32: inf, as numpy rounds it
    if pose_form is None:  # not logged
        return action, None
    if pose_form == "broadcast":  # a recall's: one pose for every step
        return action, Poses(*(np.broadcast_to(rng.random(7), (n, 7)) for _ in range(4)))
    return action, Poses(*(rng.random((n, 7)) for _ in range(4)))  # the backends' rows


def _filled(action, rows, first_step, ctx, phase, unit, cycle, lr, poses, dt_ns=10_000_000):
    """``step_records.fill`` of an action's record into a block of its own: the records and
    their log times."""
    block = empty_steps(rows)  # the paper's 8 hidden units
    times = np.empty(rows, np.uint64)
    record = ActionRecord(action.a, action.columns, rows, first_step, ctx.stage, ctx.epoch,
                          ctx.trial, phase, unit, cycle, lr, poses)
    fill(block, times, dt_ns, record)
    return block, times


@pytest.mark.filterwarnings("ignore:overflow encountered in cast")  # numba off: the 1e300
@pytest.mark.parametrize("pose_form", ["arrays", "broadcast", None])
@pytest.mark.parametrize("rows", [30, 17, 1])
def test_block_is_numpys_block(pose_form, rows):
    action, poses = _action(pose_form)
    ctx = TrialContext("HG2", 149, 12, "GRAB")
    args = (rows, 2**32 + 5, ctx, "transfer", 11, 1, 0.05, poses)
    with np.errstate(over="ignore", invalid="ignore"):
        expect = _block_reference(action, *args)
    block, times = _filled(action, *args)
    assert block.tobytes() == expect.tobytes()
    # each row's log time: the sim time after its step
    assert times.tolist() == [(2**32 + 5 + 1 + i) * 10_000_000 for i in range(rows)]


def test_block_refuses_what_numpy_refused():
    action, poses = _action("arrays")
    ctx = TrialContext("BG", 0, 0, "W")
    for cut in (poses.demonstrator_base[:20], poses.demonstrator_base[:, :6]):
        bad = Poses(poses.imitator_base, poses.imitator_object, cut, poses.demonstrator_object)
        with pytest.raises(ValueError, match="poses"):
            _filled(action, 30, 0, ctx, "imitate", 0, 0, 0.1, bad)
    with pytest.raises(ValueError, match="hidden"):
        _filled(ActionBuffer(30, 6), 30, 0, ctx, "imitate", 0, 0, 0.1, poses)
