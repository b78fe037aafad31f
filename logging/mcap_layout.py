"""The MCAP byte layout our writer and our readers share: one owner for the facts both sides
must agree on (the magic, a record's prefix, a Message record's fixed header, the chunk
compressions), so a reader never imports the writer to learn them."""

from __future__ import annotations

import numpy as np

MAGIC = b"\x89MCAP0\r\n"
RECORD_PREFIX = 9  # opcode u8 + record length u64
MESSAGE_HEADER = RECORD_PREFIX + 2 + 4 + 8 + 8  # + channel id, sequence, log time, publish time
COMPRESSIONS = ("zstd", "lz4", "")
# zstd's level for a chunk that names none.  A step log's chunk thread (2.36 CPU µs a step in
# place) spends most of its time compressing, and in a sweep that fills every core (issue 16)
# that time is the run's: on a paper replication's chunks, level 1 takes 0.83 CPU µs a step
# against level 3's 1.56 (about 1 % of a 73 µs logged step) for 168 bytes a step on disk
# against 162 (+4 %): `python bench/bench_logged.py`, which prints every level from one run
# (bench/RESULTS.md, 2026-12-23).
ZSTD_LEVEL = 1


def message_record_dtype(payload_size: int) -> np.dtype:
    """One Message record with a ``payload_size``-byte payload, as a packed structured dtype."""
    return np.dtype(
        {
            "names": [
                "opcode",
                "record_length",
                "channel_id",
                "sequence",
                "log_time",
                "publish_time",
                "payload",
            ],
            "formats": ["u1", "<u8", "<u2", "<u4", "<u8", "<u8", f"V{payload_size}"],
            "offsets": [0, 1, 9, 11, 15, 23, MESSAGE_HEADER],
            "itemsize": MESSAGE_HEADER + payload_size,
        }
    )


class Compressor:
    """A chunk compressor by its MCAP name (zstd, lz4 or none)."""

    def __init__(self, name: str, level: int | None):
        if name not in COMPRESSIONS:
            raise ValueError(f"compression must be one of {COMPRESSIONS}, not {name!r}")
        self.name = name
        if name == "zstd":
            import zstandard

            # the frame checksum (xxhash, ~free) makes a damaged chunk fail to decompress
            self._zstd = zstandard.ZstdCompressor(
                level=ZSTD_LEVEL if level is None else level, write_checksum=True
            )
        elif name == "lz4":
            import lz4.frame

            self._lz4 = lz4.frame
            self._level = 0 if level is None else level

    def __call__(self, data: bytes) -> bytes:
        if self.name == "zstd":
            return self._zstd.compress(data)
        if self.name == "lz4":
            return self._lz4.compress(data, compression_level=self._level)
        return data
