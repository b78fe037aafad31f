"""Logging cost and reading speed, measured in one run (issue 4's "what it must show").

Writes a fake run (``tools/fake_logs.py``: trial-shaped 100-step blocks, so compression
sees realistic data) through ``McapLogWriter`` and reports, all from this one process:
  * writer µs/step alone, against a NullSink pass over the same blocks, and as a share of the
    ~110 µs step of docs/ARCHITECTURE.md's "Performance budget" (budget ≤ 15 %);
    mcap.Writer.add_message per step for reference;
  * bytes per step on disk;
  * ``read_log`` steps/s, against mcap's ``iter_messages`` over the same file (the ratio);
  * ``steps_arrow`` and ``pl.from_arrow``, and the whole file → polars rate;
  * optionally rerun's ``McapReader`` to Arrow.

    .venv/bin/python bench/bench_logging.py [--trials 3000] [--repeat 3] [--rerun]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from grounding.logging import cdr
from grounding.logging.reader import read_log
from grounding.logging.sink import NullSink

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))  # fakes, sliced
from fake_logs import FAKE_URDF, FAKE_WORDS, run_blocks  # noqa: E402

from grounding.logging.tables import steps_arrow  # noqa: E402
from grounding.logging.writer import McapLogWriter  # noqa: E402

STEP_US = 110.0  # docs/ARCHITECTURE.md, "Performance budget": a control step


def _write(sink, blocks) -> float:
    t = time.perf_counter()
    for block, times, row, tt in blocks:
        sink.write_steps(block, times)
        sink.write_trial(row, tt)
    sink.close()
    return time.perf_counter() - t


def _best(fn, repeat: int) -> float:
    return min(fn() for _ in range(repeat))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--trials", type=int, default=3000, help="100-step trials (default 3000)")
    ap.add_argument("--repeat", type=int, default=3, help="best of N for each timing")
    ap.add_argument("--compression", default="zstd", choices=["zstd", "lz4", ""])
    ap.add_argument("--rerun", action="store_true", help="also time rerun's McapReader")
    args = ap.parse_args()

    blocks = list(run_blocks(args.trials))
    n = sum(len(b[0]) for b in blocks)
    tmp = Path(tempfile.mkdtemp(prefix="bench_logging_"))
    print(
        f"fake run: {args.trials} trials, {n} steps, blocks of {len(blocks[0][0])} rows; "
        f"compression {args.compression or 'none'}; best of {args.repeat}"
    )

    # -- writing --------------------------------------------------------------------------
    null = _best(lambda: _write(NullSink(), blocks), args.repeat)
    counter = iter(range(10**6))

    def logged() -> float:
        path = tmp / f"w{next(counter)}.mcap"
        sink = McapLogWriter(
            path,
            urdf=FAKE_URDF,
            words=FAKE_WORDS,
            metadata={"run": {"seed": "0"}},
            compression=args.compression,
        )
        dt = _write(sink, blocks)
        final = tmp / "run.mcap"
        if final.exists():
            path.unlink()
        else:
            path.rename(final)
        return dt

    wrote = _best(logged, args.repeat)
    path = tmp / "run.mcap"
    us = (wrote - null) / n * 1e6
    size = path.stat().st_size
    print(
        f"write   McapLogWriter      {n / wrote:12,.0f} steps/s  {wrote / n * 1e6:6.2f} µs/step "
        f"(NullSink loop {null / n * 1e6:.2f}); logging adds {us:.2f} µs = "
        f"{us / STEP_US:.1%} of a {STEP_US:.0f} µs step (budget 15 %)"
    )
    print(
        f"disk    {size / n:.1f} bytes/step ({size / 2**20:.1f} MiB; CDR payload "
        f"{cdr.STEP_LAYOUT.size} B, record {cdr.STEP_LAYOUT.size + 31} B)"
    )

    from mcap.writer import Writer

    sub = min(n, 50_000)
    payloads = [
        bytes(p) for p in cdr.encode(np.concatenate([b[0] for b in blocks])[:sub], cdr.STEP_LAYOUT)
    ]

    def mcap_writer() -> float:
        with open(tmp / "ref.mcap", "wb") as f:
            w = Writer(f)
            w.start()
            cid = w.register_channel("/step", "cdr", w.register_schema("s", "ros2msg", b""))
            t = time.perf_counter()
            for i, p in enumerate(payloads):
                w.add_message(cid, i, p, i)
            w.finish()
            return time.perf_counter() - t

    ref = _best(mcap_writer, args.repeat)
    print(
        f"write   mcap.Writer (ref.)  {sub / ref:12,.0f} msg/s    {ref / sub * 1e6:6.2f} µs/msg "
        f"(payloads pre-packed; one add_message per step)"
    )

    # -- reading --------------------------------------------------------------------------
    timings = {}

    def ours() -> float:
        t = time.perf_counter()
        timings["log"] = read_log(path)
        return time.perf_counter() - t

    read = _best(ours, args.repeat)
    log = timings["log"]
    assert len(log.steps) == n and log.complete

    from mcap.reader import make_reader

    def theirs() -> float:
        t = time.perf_counter()
        with open(path, "rb") as f:
            k = sum(1 for _ in make_reader(f).iter_messages(topics=["/step"]))
        assert k == n
        return time.perf_counter() - t

    base = _best(theirs, max(1, args.repeat - 1))
    print(f"read    read_log           {n / read:12,.0f} steps/s  ({read * 1e3:.0f} ms)")
    print(
        f"read    mcap iter_messages {n / base:12,.0f} msg/s    (raw records, no decoding); "
        f"read_log is {base / read:.1f}x faster"
    )

    def arrow() -> float:
        t = time.perf_counter()
        timings["table"] = steps_arrow(log)
        return time.perf_counter() - t

    conv = _best(arrow, args.repeat)
    import polars as pl

    t = time.perf_counter()
    frame = pl.from_arrow(timings["table"])
    to_pl = time.perf_counter() - t
    assert frame.height == n
    total = read + conv + to_pl
    print(
        f"arrow   steps_arrow        {n / conv:12,.0f} steps/s  ({conv * 1e3:.0f} ms); "
        f"pl.from_arrow {to_pl * 1e3:.0f} ms"
    )
    print(f"total   file → polars      {n / total:12,.0f} steps/s  (target ≥ 400,000)")

    if args.rerun:
        from rerun.chunk import McapReader

        t = time.perf_counter()
        rows = sum(
            c.num_rows
            for c in McapReader(path, include_topic_regex=["^/step$"]).stream()
            if not c.is_static
        )
        dt = time.perf_counter() - t
        print(f"read    rerun McapReader   {rows / dt:12,.0f} msg/s    (to Arrow chunks)")

    for p in tmp.iterdir():
        p.unlink()
    os.rmdir(tmp)


if __name__ == "__main__":
    main()
