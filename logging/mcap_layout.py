"""The MCAP byte layout our writer and our readers share: one owner for the facts both sides
must agree on (the magic, a record's prefix, a Message record's fixed header, the chunk
compressions), so a reader never imports the writer to learn them."""

from __future__ import annotations

import numpy as np

MAGIC = b"\x89MCAP0\r\n"
RECORD_PREFIX = 9  # opcode u8 + record length u64
MESSAGE_HEADER = RECORD_PREFIX + 2 + 4 + 8 + 8  # + channel id, sequence, log time, publish time
COMPRESSIONS = ("zstd", "lz4", "")
# zstd's level for a chunk that names none.  A step log's chunk thread spends most of its time
# compressing, and in a sweep that fills every core that time is the run's: level 1 costs about
# half of level 3's CPU for a few per cent more bytes on disk (`python bench/bench_logged.py`
# prints every level from one run; bench/RESULTS.md).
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
