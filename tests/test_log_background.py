"""Chunks compressed and written on a background thread make the same file, and lose no data.

The container hands each full chunk to one worker thread (logging/container.py) so that the
control loop need not wait for zstd; order and bytes must not depend on it.
"""

import numpy as np
import pytest
from mcap.reader import make_reader

from grounding.logging.container import McapContainer
from grounding.logging.errors import LogWriteError


def _write(path, background: bool, blocks: int = 40) -> None:
    rng = np.random.default_rng(0)
    f = McapContainer(path, library="test", chunk_size=1 << 12, background=background)
    schema = f.add_schema("s", "ros2msg", b"")
    channel = f.add_channel("/x", schema, "cdr")
    t = 0
    for b in range(blocks):
        payloads = rng.integers(0, 256, (37, 64), dtype=np.uint8)
        times = np.arange(t, t + 37, dtype=np.uint64)
        t += 37
        f.add_messages(channel, payloads, times)
        if b == blocks // 2:
            f.add_metadata("middle", {"k": "v"})  # must land after the chunks before it
    f.finish()


def test_the_background_writer_makes_the_same_bytes(tmp_path):
    _write(tmp_path / "a.mcap", background=True)
    _write(tmp_path / "b.mcap", background=False)
    a, b = (tmp_path / "a.mcap").read_bytes(), (tmp_path / "b.mcap").read_bytes()
    assert a == b
    with open(tmp_path / "a.mcap", "rb") as fh:
        reader = make_reader(fh)
        assert sum(1 for _ in reader.iter_messages()) == 40 * 37
        assert reader.get_summary().statistics.chunk_count > 10


def test_a_failed_background_write_is_raised_to_the_caller(tmp_path, monkeypatch):
    f = McapContainer(tmp_path / "c.mcap", library="test", chunk_size=1 << 10)
    schema = f.add_schema("s", "ros2msg", b"")
    channel = f.add_channel("/x", schema, "cdr")

    def full(*args):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(f, "_compress", full)
    f.add_messages(channel, np.zeros((64, 64), np.uint8), np.arange(64, dtype=np.uint64))
    with pytest.raises((LogWriteError, OSError)):
        f.finish()
    assert f.closed
