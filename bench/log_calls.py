"""The step log's work on the training thread, call by call, in one logged replication.

    python bench/log_calls.py [--epochs BG HG1 HG2]

Each of the session's log calls (a block's records, a trial's, a recall's, and the batches
handed to the writer) is timed in thread time, so that the chunk thread and the host's other
work stay out of it; printed per call and as a share of the replication's own thread time.
The wrappers' clock reads (a µs or two a call) are counted in.  Timing two whole replications
against each other cannot resolve effects this small here (bench_logged.py's rounds spread
over 6 %); these figures move by about 20 % from run to run with the host, so compare
before and after in one sitting.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from log_sides import add_epochs, epochs_config

from grounding.config.experiment import to_toml
from grounding.learner import transfer
from grounding.learner.episode import Session
from grounding.learner.lexicon import Lexicon
from grounding.learner.replication import run_replication
from grounding.logging.step_records import StepRecorder
from grounding.logging.writer import McapLogWriter
from grounding.sim.urdf import robot_urdf

CALLS = [(Session, "emit", "a block's step records"),
         (Session, "trial_record", "a trial's record"),
         (transfer, "recall", "a recall (its block included)"),
         (McapLogWriter, "write_batch", "a batch to the writer")]


def timed(owner, name: str, totals: dict) -> None:
    """Wrap ``owner.name`` to add each call's thread time to ``totals[name]``."""
    inner = getattr(owner, name)
    totals[name] = [0, 0]

    def call(*args, **kwargs):
        t = time.thread_time_ns()
        try:
            return inner(*args, **kwargs)
        finally:
            totals[name][0] += time.thread_time_ns() - t
            totals[name][1] += 1

    setattr(owner, name, call)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_epochs(ap)
    args = ap.parse_args()
    config, lexicon = epochs_config(args.epochs), Lexicon.load()
    totals: dict[str, list[int]] = {}
    for owner, name, _ in CALLS:
        timed(owner, name, totals)
    with tempfile.TemporaryDirectory() as tmp:
        start = time.thread_time()
        with McapLogWriter(Path(tmp) / "log.mcap", urdf=robot_urdf(), words=lexicon.by_unit(),
                           metadata={"config": {"toml": to_toml(config)}}) as sink:
            result, _ = run_replication(config, lexicon, 0,
                                        StepRecorder(sink, time_step=config.sim.time_step))
        total = time.thread_time() - start
    epochs = "/".join(map(str, args.epochs))
    print(f"one logged replication at {epochs} epochs: {result.steps} steps, "
          f"{total:.2f} s of training-thread time")
    for _, name, what in CALLS:
        ns, n = totals[name]
        print(f"  {name:14s} {n:6d} calls  {ns / 1e3 / max(n, 1):7.1f} µs a call  "
              f"{ns / 1e9 / total:6.2%} of the thread   ({what})")
    share = sum(totals[n][0] for n in ("emit", "trial_record")) / 1e9 / total
    print(f"  the log's calls in all (blocks, recalls' blocks and trials): {share:.2%}")


if __name__ == "__main__":
    main()
