"""A logged replication against the same replication with ``--log off``, in one run.

    python bench/bench_logged.py [--repeat R] [--epochs BG HG1 HG2]
                                 [--compression zstd|lz4|none] [--level L]

Both run the same replication (by default a paper-sized one: 50, 100 and 150 epochs) in this
process, alternating, best of R.  "Logged" is everything ``--log steps`` does: the pose readout,
the step blocks (recall rows included), CDR packing and the MCAP file; "off" skips all of it.
Prints steps/s, the ratio (budget: >= 0.95), the bytes per step on disk and the chunk thread's
CPU per step as it ran beside the training thread (in one process it has an idle core to
itself; in a sweep that fills every core it costs wall time); then what the
chunk thread's compression costs at each setting, measured on the chunks of the log just
written (CPU µs per step of compressing them again, and the bytes per step on disk it gives).
"""

from __future__ import annotations

import argparse
import tempfile
import threading
import time
from pathlib import Path

import lz4.frame
import zstandard
from mcap.records import Chunk
from mcap.stream_reader import StreamReader

from grounding.learner.config import load_config, to_toml
from grounding.learner.lexicon import Lexicon
from grounding.learner.replication import run_replication
from grounding.logging.container import WORKER
from grounding.logging.mcap_layout import ZSTD_LEVEL
from grounding.logging.sink import NullSink
from grounding.logging.writer import McapLogWriter
from grounding.sim.urdf import robot_urdf


def one(config, lexicon, folder: Path | None, **writer) -> tuple[float, int, int, float]:
    """(steps/s, steps, bytes on disk, the chunk thread's CPU seconds) of one replication."""
    t = time.perf_counter()
    if folder is None:
        result, _ = run_replication(config, lexicon, 0, NullSink(), log_steps=False)
        size, chunk_cpu = 0, 0.0
    else:
        path = folder / f"bench-{time.perf_counter_ns()}.mcap"
        with McapLogWriter(path, urdf=robot_urdf(), words=lexicon.by_unit(),
                           metadata={"config": {"toml": to_toml(config)}}, **writer) as sink:
            result, _ = run_replication(config, lexicon, 0, sink, log_steps=True)
            chunk_cpu = chunk_thread_cpu()  # before the writer's end stops the thread
        size = path.stat().st_size
        (folder / "last.mcap").unlink(missing_ok=True)
        path.rename(folder / "last.mcap")  # for compression_costs
    return result.steps / (time.perf_counter() - t), result.steps, size, chunk_cpu


def chunk_thread_cpu() -> float:
    """CPU seconds of the log's chunk thread so far, as it ran beside the training thread
    (compressing, the CRCs, writing), which compression_costs' offline figures leave out."""
    return sum(time.clock_gettime(time.pthread_getcpuclockid(t.ident))
               for t in threading.enumerate() if t.name.startswith(WORKER))


def compression_costs(path: Path, steps: int, size: int) -> list[str]:
    """Each compression setting on the log's own chunks: CPU µs per step to compress them
    all (best of 3) and the file's bytes per step with it (its other records as they are)."""
    chunks, packed = [], 0
    with open(path, "rb") as f:
        for record in StreamReader(f, skip_magic=False, emit_chunks=True).records:
            if isinstance(record, Chunk):
                packed += len(record.data)
                chunks.append(zstandard.ZstdDecompressor().decompress(
                    record.data, max_output_size=record.uncompressed_size))
    settings = [(f"zstd {lv}", zstandard.ZstdCompressor(level=lv, write_checksum=True).compress)
                for lv in (3, 2, 1, -1)]
    settings.append(("lz4 0", lambda d: lz4.frame.compress(d, compression_level=0)))
    lines = []
    for name, compress in settings:
        best, out = float("inf"), 0
        for _ in range(3):
            t = time.thread_time()
            out = sum(len(compress(d)) for d in chunks)
            best = min(best, time.thread_time() - t)
        mark = "  (the default)" if name == f"zstd {ZSTD_LEVEL}" else ""
        lines.append(f"  {name:7s}: {best / steps * 1e6:5.2f} CPU µs/step, "
                     f"{(size - packed + out) / steps:6.1f} bytes/step on disk{mark}")
    return lines

def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--epochs", type=int, nargs=3, default=[50, 100, 150],
                    metavar=("BG", "HG1", "HG2"))
    # what the chunk thread's compression costs (issue 16): the default is zstd at ZSTD_LEVEL
    ap.add_argument("--compression", choices=("zstd", "lz4", "none"), default="zstd")
    ap.add_argument("--level", type=int, default=None, help="compression level")
    args = ap.parse_args()
    writer = {"compression": "" if args.compression == "none" else args.compression,
              "compression_level": args.level}
    bg, hg1, hg2 = args.epochs
    config = load_config(overrides={"curriculum": {"bg_epochs": bg, "hg1_epochs": hg1,
                                                   "hg2_epochs": hg2}})
    lexicon = Lexicon.load()
    off, logged, chunk_cpu, size, steps = [], [], [], 0, 0
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeat):
            off.append(one(config, lexicon, None)[0])
            rate, steps, size, cpu = one(config, lexicon, Path(tmp), **writer)
            logged.append(rate)
            chunk_cpu.append(cpu)
        costs = compression_costs(Path(tmp) / "last.mcap", steps, size)
    best_off, best_logged = max(off), max(logged)
    print(f"steps per replication: {steps}; compression {args.compression}, level "
          f"{'default' if args.level is None else args.level}")
    print(f"--log off   : {best_off:9.0f} steps/s")
    print(f"--log steps : {best_logged:9.0f} steps/s   ratio {best_logged / best_off:.3f} "
          f"(budget >= 0.95)")
    print(f"on disk     : {size / steps:9.1f} bytes/step")
    print(f"chunk thread: {min(chunk_cpu) / steps * 1e6:9.2f} CPU µs/step in place, beside the "
          f"training thread (a core that is idle here and busy in a sweep)")
    print("the chunk thread's compression, on this log's chunks (best of 3):")
    for line in costs:
        print(line)

if __name__ == "__main__":
    main()
