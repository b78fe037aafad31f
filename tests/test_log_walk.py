"""The compiled chunk walk and field copy (logging/walk.py) against the plain paths they
replaced: the reader's Python walk (``_Walk.walk_records``) and numpy's fancy indexing.

Chunks are built record by record (steps, trials, the robot, other channels and opcodes, in
random orders) and then damaged: cut anywhere, bytes changed, a /step message of another length,
a Schema or Channel record inside.  Whatever the chunk, the walk must find the same rows and
take in the same messages as the Python walk, or raise the same error; the kernel must hand
every chunk it cannot judge to the Python walk."""

import struct
from pathlib import Path

import numpy as np
import pytest
from mcap.opcode import Opcode

from grounding.logging import cdr, schema, walk
from grounding.logging.reader import _Walk, read_log, step_length
from grounding.logging.synthetic import FAKE_URDF, run_blocks, write_fake_log

compiled = pytest.mark.skipif(not walk.COMPILED, reason="numba is off (NUMBA_DISABLE_JIT)")
STEP, TRIAL, ROBOT, OTHER = 1, 2, 3, 9  # channel ids of the walker below


def _walker() -> _Walk:
    w = _Walk(Path("test.mcap"), verify_chunks=False)
    w.schemas = {1: schema.SCHEMA_NAME, 2: schema.TRIAL_SCHEMA_NAME, 3: "std_msgs/msg/String"}
    w.step_channel, w.trial_channel, w.robot_channel = STEP, TRIAL, ROBOT
    return w


def _record(op: int, body: bytes) -> bytes:
    return struct.pack("<BQ", op, len(body)) + body


def _message(channel: int, time: int, payload: bytes) -> bytes:
    return _record(Opcode.MESSAGE, struct.pack("<HIQQ", channel, 0, time, time) + payload)


def _string(text: str) -> bytes:
    return struct.pack("<I", len(text)) + text.encode()


def _channel(cid: int, sid: int, topic: str) -> bytes:
    return _record(Opcode.CHANNEL, struct.pack("<HH", cid, sid) + _string(topic)
                   + _string("cdr") + struct.pack("<I", 0))


def _payloads(rng) -> tuple[list[bytes], list[bytes]]:
    blocks = [b for b, _, _, _ in run_blocks(3, seed=int(rng.integers(1 << 30)), noise=True)]
    steps = cdr.encode(np.concatenate(blocks), cdr.STEP_LAYOUT)
    trials = cdr.encode(np.array([r for _, _, r, _ in run_blocks(3)], schema.TRIAL_DTYPE),
                        cdr.TRIAL_LAYOUT)
    return [bytes(p) for p in steps], [bytes(p) for p in trials]


def _chunk(rng, odd: bool) -> bytes:
    """Records in random runs; ``odd``: also what only the Python walk judges."""
    steps, trials = _payloads(rng)
    kinds = ["steps", "trial", "robot", "other", "opcode", "bad header"]
    kinds += ["wrong length", "schema", "channel", "step channel", "short"] if odd else []
    out, t = [], 0
    for kind in rng.choice(kinds, size=int(rng.integers(1, 12))):
        t += int(rng.integers(0, 3))
        if kind == "steps":
            out += [_message(STEP, t + i, steps[int(rng.integers(len(steps)))])
                    for i in range(int(rng.integers(1, 40)))]
        elif kind == "trial":
            out.append(_message(TRIAL, t, trials[int(rng.integers(len(trials)))]))
        elif kind == "robot":
            out.append(_message(ROBOT, t, cdr.encode_string(FAKE_URDF)))
        elif kind == "other":
            out.append(_message(OTHER, t, bytes(rng.integers(0, 256, int(rng.integers(0, 50)),
                                                             np.uint8))))
        elif kind == "opcode":
            out.append(_record(Opcode.MESSAGE_INDEX, bytes(int(rng.integers(0, 30)))))
        elif kind == "bad header":
            out.append(_message(STEP, t, b"\x00\x00" + steps[0][2:]))
        elif kind == "wrong length":
            out.append(_message(STEP, t, steps[0][:-4]))
        elif kind == "schema":
            out.append(_record(Opcode.SCHEMA, struct.pack("<H", 7) + _string("x/msg/Y")
                               + _string("ros2msg") + struct.pack("<I", 0)))
        elif kind == "channel":
            out.append(_channel(12, 3, "/elsewhere"))
        elif kind == "step channel":  # /step moves to channel 11 from here on
            out.append(_channel(11, 1, "/step"))
        else:
            out.append(_record(Opcode.MESSAGE, struct.pack("<H", TRIAL)))
    return b"".join(out)


def _outcome(data: bytes, compiled_walk: bool):
    w = _walker()
    try:
        rows = w.chunk_records(data) if compiled_walk else w.walk_records(data)
    except Exception as e:  # the error a damaged chunk gives is part of the outcome
        return type(e), str(e)
    return (rows.pos.tolist(), rows.log_time.tolist(), rows.headers_ok, rows.buf.tobytes(),
            w.trial_payloads, w.trial_times, w.urdf, w.step_channel)


def _damaged(rng, data: bytes) -> bytes:
    """``data`` cut at a random byte, or with a few bytes changed."""
    if rng.random() < 0.5:
        return data[: int(rng.integers(0, len(data) + 1))]
    out = bytearray(data)
    for at in rng.integers(0, len(out), int(rng.integers(1, 4))):
        out[at] = int(rng.integers(256))
    return bytes(out)


@compiled
def test_the_kernel_walks_an_ordinary_chunk_as_python_does():
    rng = np.random.default_rng(1)
    for _ in range(60):
        data = _chunk(rng, odd=False)
        assert _walker().index(data) is not None  # the compiled path, not a fallback
        assert _outcome(data, True) == _outcome(data, False)


def test_any_chunk_gives_the_rows_or_the_error_the_python_walk_gives():
    rng = np.random.default_rng(2)
    fallbacks = 0
    for _ in range(300):
        data = _chunk(rng, odd=rng.random() < 0.5)
        if rng.random() < 0.6:
            data = _damaged(rng, data)
        fallbacks += _walker().index(data) is None
        assert _outcome(data, True) == _outcome(data, False)
    assert fallbacks > 50  # the odd and damaged chunks did reach the Python walk


@compiled
def test_the_kernel_leaves_what_it_cannot_judge_to_python():
    rng = np.random.default_rng(3)
    steps, _ = _payloads(rng)
    ok = _message(STEP, 5, steps[0])
    for odd in (ok[:-1], ok + b"\x05\x00", _message(STEP, 5, steps[0][:-4]),
                _channel(12, 3, "/elsewhere"), _record(Opcode.MESSAGE, b"\x02\x00")):
        assert _walker().index(ok + odd) is None
    assert _walker().index(ok + _record(Opcode.MESSAGE_INDEX, b"")) is not None


def test_a_damaged_chunk_is_the_same_error_as_before():
    rng = np.random.default_rng(4)
    steps, _ = _payloads(rng)
    cut = (_message(STEP, 1, steps[0]) * 3)[:-10]
    with pytest.raises(Exception, match="record runs past the end of its chunk"):
        _walker().chunk_records(cut)
    with pytest.raises(Exception, match="/step message of 328 bytes, expected 332"):
        _walker().chunk_records(_message(STEP, 1, steps[0][:-4]))
    with pytest.raises(Exception, match="chunk ends inside a record header"):
        _walker().chunk_records(_message(STEP, 1, steps[0]) + b"\x05\x00")


@pytest.mark.parametrize("nbytes", [1, 2, 3, 4, 5, 7, 8, 9, 16, 28, 32, 33, 100])
def test_the_copier_copies_what_numpy_indexing_copies(nbytes):
    rng = np.random.default_rng(nbytes)
    buf = rng.integers(0, 256, 5000, np.uint8)
    pos = np.sort(rng.choice(4800 - nbytes, 300, replace=False)).astype(np.int64)
    offsets = [0, 3, int(rng.integers(0, 100))]
    columns = [np.zeros((400, nbytes), np.uint8) for _ in offsets]
    packed = np.zeros((400, 3 * nbytes + 5), np.uint8)  # fields of packed rows: strided
    rows = [packed[:, 5 + i * nbytes:5 + (i + 1) * nbytes] for i in range(3)]
    for outs in (columns, rows):
        copier = walk.Copier(offsets, outs)
        copier.copy(buf, pos[:120], 7)
        copier.copy(buf, pos[120:], 127)
        copier.copy(buf, pos[:0], 400)
        for offset, out in zip(offsets, outs, strict=True):
            assert (out[7:307] == walk.copy_reference(buf, pos, offset, nbytes)).all()
            assert not out[:7].any() and not out[307:].any()
    assert not packed[:, :5].any()
    with pytest.raises(IndexError):  # past the destination's rows
        walk.Copier(offsets, columns).copy(buf, pos, 101)
    with pytest.raises(IndexError):  # past the buffer's end
        walk.Copier(offsets, columns).copy(buf, np.array([len(buf) - nbytes - 1]), 0)
    with pytest.raises(ValueError):
        walk.Copier(offsets, columns).copy(buf.view(np.int8), pos, 0)


def test_a_copier_refuses_a_destination_it_cannot_write_by_address():
    with pytest.raises(ValueError):
        walk.Copier([0], [np.zeros((4, 8), np.float32)])
    with pytest.raises(ValueError):
        walk.Copier([0], [np.zeros((4, 16), np.uint8)[:, ::2]])
    with pytest.raises(ValueError):
        walk.byte_rows(np.zeros((4, 8), np.float32)[::2])


@pytest.mark.parametrize("compression", ["zstd", ""])
def test_read_log_is_the_same_without_numba(tmp_path, monkeypatch, compression):
    path = tmp_path / "log.mcap"
    steps, trials = write_fake_log(path, 40, chunk_size=30_000, compression=compression,
                                   noise=True)
    fast = read_log(path)
    monkeypatch.setattr(walk, "COMPILED", False)
    plain = read_log(path)
    assert fast.steps.tobytes() == plain.steps.tobytes() == steps.tobytes()
    assert (fast.step_log_time_ns == plain.step_log_time_ns).all()
    assert fast.trials.tobytes() == plain.trials.tobytes() == trials.tobytes()
    assert fast.chunks == plain.chunks > 5


def test_a_block_splits_and_gives_its_fields():
    rows = schema.empty_steps(10)
    rows["step"] = np.arange(10)
    rows["hidden"] = np.arange(80).reshape(10, 8)
    buf = cdr.encode(rows, cdr.STEP_LAYOUT).reshape(-1)
    block = walk.Block(cdr.STEP_LAYOUT, buf, np.arange(10) * cdr.STEP_LAYOUT.size,
                       np.arange(10, dtype=np.uint64))
    head, tail = block.split(4)
    assert len(head) == 4 and len(tail) == 6
    assert tail.field("step").tolist() == list(range(4, 10))
    got = walk.gather([head, tail], ["hidden", "step"])
    assert (got["hidden"] == rows["hidden"]).all() and got["hidden"].dtype == "<f4"
    assert step_length(cdr.STEP_LAYOUT) == cdr.STEP_LAYOUT.size + 22
