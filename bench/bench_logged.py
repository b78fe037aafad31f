"""A logged replication against the same replication with ``--log off``, in one run.

    python bench/bench_logged.py [--repeat R] [--slice S] [--epochs BG HG1 HG2]
                                 [--compression zstd|lz4|none] [--level L]

Both run the same replication (by default a paper-sized one: 50, 100 and 150 epochs), each in a
process of its own, *time-sliced*: the two processes take turns of S seconds (default 1), the
other one stopped (SIGSTOP) meanwhile, so each meets the same spells of a noisy host.  Run one
after the other, a 40 s replication's speed on this shared machine moves by up to 10 % between
runs, more than the 5 % under test (best-of-2 alternating runs of the same code gave 0.917,
0.999 and 1.069; in turns, 0.919 and 0.924).  Each process's time is the sum of its turns;
R rounds of the pair, each side taking the first turn in half of them, the ratio from all of them
together (each round's is printed too).
"Logged" is everything ``--log steps`` does: the pose readout, the step blocks (recall rows
included), CDR packing and the MCAP file; "off" skips all of it.  When the logged process
runs, its chunk thread has the other core, as in a single run.

Prints steps/s, the ratio (budget: >= 0.95), the bytes per step on disk and the chunk thread's
CPU per step as it ran beside the training thread (in one process it has an idle core to
itself; in a sweep that fills every core it costs wall time); then what the
chunk thread's compression costs at each setting, measured on the chunks of the log just
written (CPU µs per step of compressing them again, and the bytes per step on disk it gives).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import threading
import time
from pathlib import Path

import lz4.frame
import zstandard
from mcap.records import Chunk
from mcap.stream_reader import StreamReader

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))  # fakes, sliced
from sliced import last_json, run_sliced, stop_here  # noqa: E402

from grounding.config.experiment import load_config, to_toml
from grounding.learner.lexicon import Lexicon
from grounding.learner.replication import run_replication
from grounding.logging.container import WORKER
from grounding.logging.mcap_layout import ZSTD_LEVEL
from grounding.logging.step_records import StepRecorder
from grounding.logging.writer import McapLogWriter
from grounding.sim.urdf import robot_urdf


def one(config, lexicon, log: Path | None, **writer) -> dict:
    """Steps, bytes on disk and the chunk thread's CPU seconds of one replication (logged to
    ``log``, or ``--log off`` if None)."""
    if log is None:
        result, _ = run_replication(config, lexicon, 0)
        return {"steps": result.steps, "size": 0, "chunk_cpu": 0.0}
    with McapLogWriter(log, urdf=robot_urdf(), words=lexicon.by_unit(),
                       metadata={"config": {"toml": to_toml(config)}}, **writer) as sink:
        result, _ = run_replication(config, lexicon, 0,
                                    StepRecorder(sink, time_step=config.sim.time_step))
        chunk_cpu = chunk_thread_cpu()  # before the writer's end stops the thread
    return {"steps": result.steps, "size": log.stat().st_size, "chunk_cpu": chunk_cpu}


def child(config, lexicon, log: Path | None, writer: dict) -> None:
    """One side of a pair: stopped, imports done, until its first turn; then the
    replication, and its figures on stdout as one JSON line."""
    stop_here()
    print(json.dumps(one(config, lexicon, log, **writer)), flush=True)


def sliced_pair(argv: list[str], log: Path, turn_s: float, logged_first: bool = False
                ) -> dict[str, tuple[float, dict]]:
    """The off and the logged replication in turns of ``turn_s``: per side, the seconds it
    ran (the sum of its turns) and its figures.  ``logged_first``: the logged side takes the
    first turn of each cycle (main() alternates, so that an edge of either place cancels:
    two identical replications gave 1.031 x for the second place, in 5 rounds)."""
    base = [sys.executable, __file__, *argv, "--child"]
    sides = {"off": [*base, "off"], "steps": [*base, str(log)]}
    if logged_first:
        sides = dict(reversed(sides.items()))
    got = run_sliced(sides, turn_s, self_stopping=("off", "steps"))
    return {name: (t.seconds, last_json(t.stdout)) for name, t in got.items()}


def chunk_thread_cpu() -> float:
    """CPU seconds of the log's chunk thread so far, as it ran beside the training thread
    (compressing, the CRCs, writing), which compression_costs' offline figures leave out."""
    return sum(time.clock_gettime(time.pthread_getcpuclockid(t.ident))
               for t in threading.enumerate() if t.name.startswith(WORKER))


def inflate(chunk: Chunk) -> bytes:
    """A chunk's records, whichever of the writer's compressions it was written with."""
    if chunk.compression == "zstd":
        return zstandard.ZstdDecompressor().decompress(
            chunk.data, max_output_size=chunk.uncompressed_size)
    return lz4.frame.decompress(chunk.data) if chunk.compression == "lz4" else chunk.data


def compression_costs(path: Path, steps: int, size: int) -> list[str]:
    """Each compression setting on the log's own chunks: CPU µs per step to compress them
    all (best of 3) and the file's bytes per step with it (its other records as they are)."""
    chunks, packed = [], 0
    with open(path, "rb") as f:
        for record in StreamReader(f, skip_magic=False, emit_chunks=True).records:
            if isinstance(record, Chunk):
                packed += len(record.data)
                chunks.append(inflate(record))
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


def _rate(rounds: list[dict], side: str) -> float:
    """Steps/s of one side over the given rounds: all its steps over all its turns."""
    return sum(r[side][1]["steps"] for r in rounds) / sum(r[side][0] for r in rounds)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=4,
                    help="rounds of the sliced pair, each side first in half of them")
    ap.add_argument("--slice", type=float, default=1.0, metavar="S",
                    help="seconds of each turn (default 1)")
    ap.add_argument("--epochs", type=int, nargs=3, default=[50, 100, 150],
                    metavar=("BG", "HG1", "HG2"))
    # what the chunk thread's compression costs (issue 16): the default is zstd at ZSTD_LEVEL
    ap.add_argument("--compression", choices=("zstd", "lz4", "none"), default="zstd")
    ap.add_argument("--level", type=int, default=None, help="compression level")
    ap.add_argument("--child", help=argparse.SUPPRESS)  # "off", or the log to write
    args = ap.parse_args()
    writer = {"compression": "" if args.compression == "none" else args.compression,
              "compression_level": args.level}
    bg, hg1, hg2 = args.epochs
    if args.child:
        config = load_config(overrides={"curriculum": {"bg_epochs": bg, "hg1_epochs": hg1,
                                                       "hg2_epochs": hg2}})
        log = None if args.child == "off" else Path(args.child)
        child(config, Lexicon.load(), log, writer)
        return
    argv = ["--epochs", *map(str, args.epochs), "--compression", args.compression]
    if args.level is not None:
        argv += ["--level", str(args.level)]
    rounds = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeat):
            log = Path(tmp) / f"round-{k}.mcap"
            rounds.append(sliced_pair(argv, log, args.slice, logged_first=k % 2 == 1))
        last = rounds[-1]["steps"][1]
        steps, size = last["steps"], last["size"]
        costs = compression_costs(log, steps, size)
    rate = {side: _rate(rounds, side) for side in ("off", "steps")}
    each = ", ".join(f"{_rate([r], 'steps') / _rate([r], 'off'):.3f}" for r in rounds)
    chunk_cpu = min(r["steps"][1]["chunk_cpu"] for r in rounds)
    print(f"steps per replication: {steps}; compression {args.compression}, level "
          f"{'default' if args.level is None else args.level}; {args.repeat} rounds, "
          f"turns of {args.slice:g} s")
    print(f"--log off   : {rate['off']:9.0f} steps/s")
    print(f"--log steps : {rate['steps']:9.0f} steps/s   ratio {rate['steps'] / rate['off']:.3f} "
          f"(budget >= 0.95; each round: {each})")
    print(f"on disk     : {size / steps:9.1f} bytes/step")
    print(f"chunk thread: {chunk_cpu / steps * 1e6:9.2f} CPU µs/step in place, beside the "
          f"training thread (a core that is idle here and busy in a sweep)")
    print("the chunk thread's compression, on this log's chunks (best of 3):")
    for line in costs:
        print(line)


if __name__ == "__main__":
    main()
