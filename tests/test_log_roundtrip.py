"""Writer → reader: bit-exact round trips, metadata, levels, refusals and deterministic bytes."""

import numpy as np
import pytest
from fake_logs import (
    FAKE_URDF,
    FAKE_WORDS,
    block_times,
    run_blocks,
    write_fake_log,
)

from grounding.logging import schema
from grounding.logging.errors import LogExistsError, LogFormatError, LogWriteError
from grounding.logging.reader import read_log
from grounding.logging.sink import NullSink
from grounding.logging.writer import McapLogWriter, open_sink

KW = {"urdf": FAKE_URDF, "words": FAKE_WORDS, "metadata": {}}


def test_random_blocks_round_trip_bit_exact(tmp_path):
    path = tmp_path / "run.mcap"
    # small chunks: the file has many, and blocks straddle chunk boundaries
    steps, trials = write_fake_log(path, 60, noise=True, chunk_size=20_000)
    log = read_log(path, verify=True)
    assert log.complete and log.chunks > 10
    assert log.steps.dtype == schema.STEP_DTYPE and log.trials.dtype == schema.TRIAL_DTYPE
    assert log.steps.tobytes() == steps.tobytes()
    assert log.trials.tobytes() == trials.tobytes()
    assert (log.step_log_time_ns == block_times(steps)).all()
    assert (log.trial_log_time_ns == log.step_log_time_ns[99::100]).all()
    assert log.urdf == FAKE_URDF and log.words == FAKE_WORDS


def test_metadata_records(tmp_path):
    path = tmp_path / "run.mcap"
    meta = {"config": {"toml": "a = 1\n"}, "run": {"seed": "7", "numpy": np.__version__}}
    with McapLogWriter(path, urdf="<robot/>", words=["A", "B"], metadata=meta):
        pass
    log = read_log(path)
    assert log.metadata["config"] == meta["config"] and log.metadata["run"] == meta["run"]
    s = log.metadata["schema"]
    assert s["version"] == str(schema.SCHEMA_VERSION)
    assert (s["word.0"], s["word.1"], s["n_words"]) == ("A", "B", "2")
    assert s["stage.1"] == "HG1" and s["phase.2"] == "transfer"
    assert len(log.steps) == 0 and len(log.trials) == 0 and log.words == ["A", "B"]


def test_bad_metadata_is_refused(tmp_path):
    with pytest.raises(TypeError):
        McapLogWriter(tmp_path / "a.mcap", **{**KW, "metadata": {"run": {"seed": 7}}})
    with pytest.raises(ValueError):
        McapLogWriter(tmp_path / "b.mcap", **{**KW, "metadata": {"schema": {}}})


def test_trials_level_skips_steps(tmp_path):
    path = tmp_path / "run.mcap"
    _, trials = write_fake_log(path, 20, level="trials")
    log = read_log(path)
    assert len(log.steps) == 0 and log.trials.tobytes() == trials.tobytes()


def test_open_sink_levels(tmp_path):
    assert isinstance(open_sink(tmp_path / "x.mcap", "off"), NullSink)
    assert not (tmp_path / "x.mcap").exists()
    with open_sink(tmp_path / "x.mcap", "steps", **KW) as sink:
        assert isinstance(sink, McapLogWriter)
    with pytest.raises(ValueError):
        open_sink(tmp_path / "y.mcap", "everything", **KW)


def test_refuses_to_overwrite(tmp_path):
    path = tmp_path / "run.mcap"
    path.write_bytes(b"precious")
    with pytest.raises(LogExistsError, match="refusing to overwrite"):
        McapLogWriter(path, **KW)
    assert path.read_bytes() == b"precious"


def test_unwritable_folder_is_one_clear_error(tmp_path):
    with pytest.raises(LogWriteError) as info:
        McapLogWriter(tmp_path / "missing" / "run.mcap", **KW)
    assert "\n" not in str(info.value) and "missing" in str(info.value)
    (tmp_path / "file").write_text("")
    with pytest.raises(LogWriteError):
        McapLogWriter(tmp_path / "file" / "run.mcap", **KW)


def test_time_must_not_go_backwards(tmp_path):
    block, times, _, _ = next(run_blocks(1))
    with McapLogWriter(tmp_path / "run.mcap", **KW) as w:
        w.write_steps(block, times)
        w.write_steps(block, times[-1] + 0 * times)  # equal times are fine
        with pytest.raises(ValueError, match="backwards"):
            w.write_steps(block, times)
        with pytest.raises(ValueError, match="backwards"):
            w.write_trial(np.zeros((), schema.TRIAL_DTYPE), 0)
        with pytest.raises(ValueError, match="one log time per row"):
            w.write_steps(block, times[:-1] + times[-1])


def test_close_is_idempotent_and_final(tmp_path):
    w = McapLogWriter(tmp_path / "run.mcap", **KW)
    w.close()
    w.close()
    block, times, _, _ = next(run_blocks(1))
    with pytest.raises(LogWriteError):
        w.write_steps(block, times)
    assert read_log(tmp_path / "run.mcap").complete


def test_identical_input_gives_identical_file(tmp_path):
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    write_fake_log(a, 40, seed=3, chunk_size=50_000)
    write_fake_log(b, 40, seed=3, chunk_size=50_000)
    assert a.read_bytes() == b.read_bytes()


def test_not_a_log_is_a_format_error(tmp_path):
    text = tmp_path / "notes.mcap"
    text.write_text("hello, not an MCAP file\n")
    with pytest.raises(LogFormatError, match="not an MCAP file"):
        read_log(text)
    (tmp_path / "empty.mcap").write_bytes(b"")
    with pytest.raises(LogFormatError):
        read_log(tmp_path / "empty.mcap")


def test_foreign_mcap_is_a_format_error(tmp_path):
    from mcap.writer import Writer

    path = tmp_path / "foreign.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("x", "jsonschema", b"{}")
        cid = w.register_channel("/x", "json", sid)
        w.add_message(cid, 1, b"{}", 1)
        w.finish()
    with pytest.raises(LogFormatError, match="not a grounding log"):
        read_log(path)


def test_other_schema_version_is_a_format_error(tmp_path, monkeypatch):
    from grounding.logging import writer

    monkeypatch.setattr(
        writer, "schema_metadata", lambda *args: {"version": str(schema.SCHEMA_VERSION + 1)}
    )
    path = tmp_path / "future.mcap"
    write_fake_log(path, 2)
    with pytest.raises(LogFormatError, match="schema version"):
        read_log(path)


def test_damaged_chunk_is_a_format_error(tmp_path):
    from mcap.reader import make_reader

    path = tmp_path / "run.mcap"
    write_fake_log(path, 30, chunk_size=50_000)
    with open(path, "rb") as f:
        chunk = make_reader(f).get_summary().chunk_indexes[3]
    data = bytearray(path.read_bytes())
    mid = chunk.chunk_start_offset + chunk.chunk_length // 2
    data[mid : mid + 50] = b"\xff" * 50
    path.write_bytes(bytes(data))
    with pytest.raises(LogFormatError, match="damaged log"):
        read_log(path)
