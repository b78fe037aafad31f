"""A chunk's rows two ways: our own layout's fast path (logging/chunk_rows.py, one
``np.frombuffer`` over a structured dtype) and the general walk (``records.walk_chunk``) that
reads every other chunk.

Chunks are built record by record (steps, trials, the robot, other channels and opcodes, in
random orders) and then damaged: cut anywhere, bytes changed, a /step message of another length,
a Schema or Channel record inside.  Whatever the chunk, the reader must find the same rows and
take in the same messages with the fast path as with the general walk alone, or raise the same
error; the fast path takes only a chunk that is one channel's records of one stride, checked
record by record, and leaves every other chunk to the walk."""

import struct
from pathlib import Path

import numpy as np
import pytest
from fake_logs import FAKE_URDF, run_blocks, write_fake_log
from mcap.opcode import Opcode

from grounding.logging import cdr, chunk_rows, schema
from grounding.logging.reader import _Walk, read_log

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


def _damaged(rng, data: bytes) -> bytes:
    """``data`` cut at a random byte, or with a few bytes changed."""
    if rng.random() < 0.5:
        return data[: int(rng.integers(0, len(data) + 1))]
    out = bytearray(data)
    for at in rng.integers(0, len(out), int(rng.integers(1, 4))):
        out[at] = int(rng.integers(256))
    return bytes(out)


def _outcome(data: bytes, fast: bool):
    w = _walker()
    try:
        if fast:
            w.rows_of(data)
        else:
            with pytest.MonkeyPatch.context() as m:
                m.setattr(chunk_rows, "strided", lambda data, layouts: None)
                w.rows_of(data)
    except Exception as e:  # the error a damaged chunk gives is part of the outcome
        return type(e), str(e)
    return ([r.tobytes() for r in w.step_rows], [r.tobytes() for r in w.trial_rows], w.urdf,
            w.step_channel)


def _strided(rng, channel: int) -> bytes:
    steps, trials = _payloads(rng)
    payloads = steps if channel == STEP else trials
    n = int(rng.integers(1, 200))
    return b"".join(_message(channel, i, payloads[int(rng.integers(len(payloads)))])
                    for i in range(n))


def test_our_chunks_are_one_view_that_holds_the_walks_rows():
    rng = np.random.default_rng(1)
    for _ in range(60):
        channel = STEP if rng.random() < 0.7 else TRIAL
        data = _strided(rng, channel)
        found = chunk_rows.strided(data, _walker().layouts())
        assert found is not None and found[0] == channel
        assert found[1].base is not None  # a view of the chunk, not a copy
        assert _outcome(data, True) == _outcome(data, False)


def test_any_chunk_gives_the_rows_or_the_error_the_general_walk_gives():
    rng = np.random.default_rng(2)
    walked = 0
    for _ in range(300):
        data = _chunk(rng, odd=rng.random() < 0.5) if rng.random() < 0.7 else \
            _strided(rng, STEP)
        if rng.random() < 0.6:
            data = _damaged(rng, data)
        walked += chunk_rows.strided(data, _walker().layouts()) is None
        assert _outcome(data, True) == _outcome(data, False)
    assert walked > 150  # the mixed and damaged chunks did reach the general walk


def test_the_fast_path_takes_only_one_channels_records_of_one_stride():
    rng = np.random.default_rng(3)
    steps, trials = _payloads(rng)
    ok = _message(STEP, 5, steps[0]) * 3
    layouts = _walker().layouts()
    assert chunk_rows.strided(ok, layouts) is not None
    for odd in (ok[:-1], ok + b"\x05\x00", ok + _message(STEP, 5, steps[0][:-4]),
                ok + _message(TRIAL, 6, trials[0]), ok + _channel(12, 3, "/elsewhere"),
                _message(STEP, 5, steps[0][:-4]) * 3, _message(ROBOT, 1, steps[0]) * 3,
                ok + _record(Opcode.MESSAGE_INDEX, bytes(len(ok) // 3 - 9)), b""):
        assert chunk_rows.strided(odd, layouts) is None
    # a record of the stride that is not a Message of the channel, in the middle
    bad = bytearray(ok)
    bad[len(ok) // 3] = Opcode.SCHEMA
    assert chunk_rows.strided(bytes(bad), layouts) is None


def test_a_damaged_chunk_is_one_error():
    rng = np.random.default_rng(4)
    steps, _ = _payloads(rng)
    cut = (_message(STEP, 1, steps[0]) * 3)[:-10]
    with pytest.raises(Exception, match="record runs past the end of its chunk"):
        _walker().rows_of(cut)
    with pytest.raises(Exception, match="of 350 bytes, expected 354 .another schema version"):
        _walker().rows_of(_message(STEP, 1, steps[0][:-4]) + _message(TRIAL, 1, b"x"))
    with pytest.raises(Exception, match="chunk ends inside a record header"):
        _walker().rows_of(_message(STEP, 1, steps[0]) + b"\x05\x00")
    with pytest.raises(Exception, match="lacks the CDR little-endian header"):
        _walker().rows_of(_message(STEP, 1, b"\x00\x00" + steps[0][2:]))


@pytest.mark.parametrize("compression", ["zstd", ""])
def test_read_log_is_the_same_through_the_general_walk(tmp_path, monkeypatch, compression):
    path = tmp_path / "log.mcap"
    steps, trials = write_fake_log(path, 40, chunk_size=30_000, compression=compression,
                                   noise=True)
    fast = read_log(path)
    monkeypatch.setattr(chunk_rows, "strided", lambda data, layouts: None)
    walked = read_log(path)
    assert fast.steps.tobytes() == walked.steps.tobytes() == steps.tobytes()
    assert (fast.step_log_time_ns == walked.step_log_time_ns).all()
    assert fast.trials.tobytes() == walked.trials.tobytes() == trials.tobytes()
    assert fast.chunks == walked.chunks > 5


def test_a_record_dtype_is_the_record_header_then_the_payloads_fields():
    dtype = chunk_rows.record_dtype(cdr.STEP_LAYOUT)
    assert dtype.itemsize == chunk_rows.body_length(cdr.STEP_LAYOUT) + 9
    assert dtype.fields["log_time"][1] == 15
    assert dtype.fields["step"][1] == 31 + cdr.STEP_LAYOUT.wire.fields["step"][1]
    assert set(cdr.STEP_LAYOUT.wire.names) < set(dtype.names)


@pytest.mark.parametrize("walk", ["fast", "general"])
def test_a_read_of_some_fields_holds_exactly_those_fields_of_every_step(tmp_path, monkeypatch,
                                                                        walk):
    """read_log(fields=...) keeps the fields asked for (``step`` always, first; a name given
    twice once) from every chunk, equal to the whole read's, through either walk; a name that
    is no /step field is refused before the file is read."""
    path = tmp_path / "log.mcap"
    write_fake_log(path, 40, chunk_size=30_000, noise=True)
    whole = read_log(path)
    if walk == "general":
        monkeypatch.setattr(chunk_rows, "strided", lambda data, layouts: None)
    some = read_log(path, fields=["hidden", "word", "hidden", "imitator_angles"])
    assert some.steps.dtype.names == ("step", "hidden", "word", "imitator_angles")
    for name in some.steps.dtype.names:
        assert some.steps[name].tobytes() == whole.steps[name].tobytes()
    assert (some.step_log_time_ns == whole.step_log_time_ns).all()
    assert some.trials.tobytes() == whole.trials.tobytes()
    assert some.chunks == whole.chunks > 5
    with pytest.raises(ValueError, match=r"unknown step fields \['hiden'\]"):
        read_log(tmp_path / "not-even-there.mcap", fields=["hiden"])


def test_a_read_of_some_fields_of_a_log_without_steps_is_empty_of_those_fields(tmp_path):
    from grounding.logging.writer import McapLogWriter

    path = tmp_path / "log.mcap"
    with McapLogWriter(path, urdf=FAKE_URDF, words=["A"], metadata={}):
        pass
    log = read_log(path, fields=["output"])
    assert log.steps.dtype.names == ("step", "output") and len(log.steps) == 0


@pytest.mark.parametrize("room_rows", [0, 1, 7, 100])
def test_a_selection_holds_every_row_added_whatever_room_it_was_given(room_rows):
    """``Selection`` is sized for ``room`` bytes of records and grows for rows past them (a
    foreign log's messages outside chunks): the rows come out in order, fields and log times
    equal to the records', and the room left over is not part of them."""
    rng = np.random.default_rng(3)
    dtype = chunk_rows.record_dtype(cdr.STEP_LAYOUT)
    blocks = []
    for n in (5, 3, 0, 9):
        block = np.zeros(n, dtype)
        block["step"] = rng.integers(0, 1 << 30, n)
        block["hidden"] = rng.random((n, schema.N_HIDDEN))
        block["log_time"] = rng.integers(0, 1 << 60, n, dtype=np.uint64)
        blocks.append(block)
    selection = chunk_rows.Selection(("step", "hidden"), room_rows * dtype.itemsize)
    for block in blocks:
        selection.add(block)
    rows, times = selection.result(cdr.STEP_LAYOUT)
    whole = np.concatenate(blocks)
    assert len(rows) == len(times) == 17
    assert rows.dtype.names == ("step", "hidden")
    assert rows["step"].tobytes() == whole["step"].tobytes()
    assert rows["hidden"].tobytes() == whole["hidden"].tobytes()
    assert times.tobytes() == whole["log_time"].tobytes()


def test_a_read_of_some_fields_is_sized_by_the_chunks_it_reads(tmp_path, monkeypatch):
    """The room is what the file's chunks decompress to (the mcap library's chunk index says
    the same): every /step row of a log fits in it, so the read writes them in place."""
    from mcap.reader import make_reader

    from grounding.logging.reader import chunk_room

    path = tmp_path / "log.mcap"
    steps, _ = write_fake_log(path, 40, chunk_size=30_000, noise=True)
    with open(path, "rb") as f:
        index = make_reader(f).get_summary().chunk_indexes
    assert chunk_room(path.read_bytes()) == sum(c.uncompressed_size for c in index)
    grown = []
    original = chunk_rows.Selection._reserve

    def reserve(self, capacity):
        grown.append(capacity)
        original(self, capacity)

    monkeypatch.setattr(chunk_rows.Selection, "_reserve", reserve)
    some = read_log(path, fields=["output"])
    record = chunk_rows.record_dtype(cdr.STEP_LAYOUT).itemsize
    assert grown == [chunk_room(path.read_bytes()) // record]
    assert grown[0] >= len(steps) == len(some.steps)


@pytest.mark.parametrize("fields", [None, ["output"]])
def test_a_ctrl_c_while_a_log_is_read_is_a_ctrl_c(tmp_path, monkeypatch, fields):
    """A KeyboardInterrupt (a Ctrl-C, or SIGTERM's Terminated) that lands inside the walk
    leaves it as it came, once the file's map is closed: not the BufferError of a map closed
    while the walk's frames still hold slices of it."""
    path = tmp_path / "log.mcap"
    write_fake_log(path, 40, chunk_size=30_000)
    calls = []
    original = _Walk.chunk

    def chunk(self, buf, pos, end):
        calls.append(pos)
        body = buf[pos:end]  # a slice of the map, held by this frame  # noqa: F841
        if len(calls) == 3:
            raise KeyboardInterrupt
        return original(self, buf, pos, end)

    monkeypatch.setattr(_Walk, "chunk", chunk)
    with pytest.raises(KeyboardInterrupt):
        read_log(path, fields=fields)
