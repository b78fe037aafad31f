"""A logged replication against the same replication with ``--log off``, in one run.

    python bench/bench_logged.py [--repeat R] [--epochs BG HG1 HG2]
                                 [--compression zstd|lz4|none] [--level L]

Both run the same replication (by default a paper-sized one: 50, 100 and 150 epochs) in this
process, alternating, best of R.  "Logged" is everything ``--log steps`` does: the pose readout,
the step blocks (recall rows included), CDR packing and the MCAP file; "off" skips all of it.
Prints steps/s, the ratio (budget: >= 0.95) and the bytes per step on disk.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from grounding.learner.config import load_config, to_toml
from grounding.learner.lexicon import Lexicon
from grounding.learner.replication import run_replication
from grounding.logging.sink import NullSink
from grounding.logging.writer import McapLogWriter
from grounding.sim.urdf import robot_urdf


def one(config, lexicon, folder: Path | None, **writer) -> tuple[float, int, int]:
    t = time.perf_counter()
    if folder is None:
        result, _ = run_replication(config, lexicon, 0, NullSink(), log_steps=False)
        size = 0
    else:
        path = folder / f"bench-{time.perf_counter_ns()}.mcap"
        with McapLogWriter(path, urdf=robot_urdf(), words=lexicon.by_unit(),
                           metadata={"config": {"toml": to_toml(config)}}, **writer) as sink:
            result, _ = run_replication(config, lexicon, 0, sink, log_steps=True)
        size = path.stat().st_size
        path.unlink()
    return result.steps / (time.perf_counter() - t), result.steps, size


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--epochs", type=int, nargs=3, default=[50, 100, 150],
                    metavar=("BG", "HG1", "HG2"))
    # what the chunk thread's compression costs (issue 16): the default is zstd at level 3
    ap.add_argument("--compression", choices=("zstd", "lz4", "none"), default="zstd")
    ap.add_argument("--level", type=int, default=None, help="compression level")
    args = ap.parse_args()
    writer = {"compression": "" if args.compression == "none" else args.compression,
              "compression_level": args.level}
    bg, hg1, hg2 = args.epochs
    config = load_config(overrides={"curriculum": {"bg_epochs": bg, "hg1_epochs": hg1,
                                                   "hg2_epochs": hg2}})
    lexicon = Lexicon.load()
    off, logged, size, steps = [], [], 0, 0
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeat):
            off.append(one(config, lexicon, None)[0])
            rate, steps, size = one(config, lexicon, Path(tmp), **writer)
            logged.append(rate)
    best_off, best_logged = max(off), max(logged)
    print(f"steps per replication: {steps}; compression {args.compression}, level "
          f"{'default' if args.level is None else args.level}")
    print(f"--log off   : {best_off:9.0f} steps/s")
    print(f"--log steps : {best_logged:9.0f} steps/s   ratio {best_logged / best_off:.3f} "
          f"(budget >= 0.95)")
    print(f"on disk     : {size / steps:9.1f} bytes/step")


if __name__ == "__main__":
    main()
