"""One channel's open chunk while the container fills it: the writer keeps a chunk per channel
(container.py), and each must know its own records, log-time span and Message Index."""

from __future__ import annotations

import numpy as np
from mcap.opcode import Opcode

from grounding.logging import message_records
from grounding.logging.mcap_layout import MESSAGE_HEADER
from grounding.logging.message_records import Part

_MESSAGE = int(Opcode.MESSAGE)  # a plain int: numba types an IntEnum member slowly


class Lane:
    """The open chunk of one channel: its Message records (blocks of them, in order), and per
    block their log times and offsets in the chunk, for its Message Index."""

    def __init__(self, channel_id: int):
        self.channel_id = channel_id
        self.pending: list[np.ndarray] = []
        self.index: list[tuple[np.ndarray, np.ndarray]] = []
        self.size = 0
        self.start = 0
        self.end = 0

    def add(self, parts: list[Part], first: int) -> None:
        """This channel's parts of one call, sequence numbers from ``first``."""
        sources = [message_records.as_bytes(p.rows) for p in parts]
        gathers = [p.gather or message_records.whole(src.shape[1])
                   for p, src in zip(parts, sources, strict=True)]
        # copies: the Message Index is built from them later, and the caller may reuse its own
        times = [np.array(p.log_time, np.uint64) for p in parts]
        sizes = [MESSAGE_HEADER + g.size for g in gathers]
        offsets, total = message_records.file_order(times, sizes)
        recs = np.zeros(total, np.uint8)
        for src, g, t, off, size in zip(sources, gathers, times, offsets, sizes, strict=True):
            message_records.pack_at(recs, off, size, _MESSAGE, self.channel_id, first, t, src,
                                    g.spans, g.prefix)
            first += len(t)
            self.index.append((t, off + np.uint64(self.size)))
        if not self.pending:
            self.start = min(int(t[0]) for t in times)
        self.end = max([self.end] + [int(t[-1]) for t in times])
        self.pending.append(recs)
        self.size += total
