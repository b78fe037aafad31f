"""How long ``write_replay`` takes: one episode, one trial, and a whole replication.

    python bench/bench_replay.py [--run DIR] [--repeat R] [--keep] [--quick]

Budgets (issue 6): one episode (the default replay: the TEST stage) < 2 s, a whole replication
(``stage="all"``, ~750k steps) < 60 s, each including reading the MCAP log.  Without ``--run``
the log is made here, shaped like a paper replication (BG 50 x 8 imitations; HG1 100 x
(8 imitations + 5 two-word transfers); HG2 150 x (8 + 5 + 3 transfers); TEST 16 words; 100
steps an action, a transfer 300: 751 600 steps) from ``tools/fake_logs.py``'s
trial-shaped blocks and the real URDF, so the file sizes mean something too.  ``--quick``
makes it 2 epochs a stage (checks that the script runs; its figures mean nothing).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from grounding.core import runfolder
from grounding.logging import schema
from grounding.logging.reader import read_log
from grounding.logging.rerun.export import write_replay

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))  # fakes, sliced
from fake_logs import block_times, trial_block, trial_row  # noqa: E402

from grounding.logging.writer import McapLogWriter  # noqa: E402
from grounding.sim.urdf import robot_urdf  # noqa: E402

WORDS = ["CLOSE_LEFT_ARM", "CLOSE_RIGHT_ARM", "OPEN_LEFT_ARM", "OPEN_RIGHT_ARM", "LIFT_LEFT_ARM",
         "LIFT_RIGHT_ARM", "MOVE_FORWARD", "MOVE_BACKWARD", "GRAB", "PUSH_LEFT", "PUSH_RIGHT",
         "OPEN_ARMS", "ARMS_UP", "CARRY", "PULL", "CHEER"]


def _plan(quick: bool = False):
    """(stage, epochs, [(word, defining words or None), ...]) of a paper replication."""
    basic = [(w, None) for w in range(8)]
    hg1 = [(w, (w - 8, w - 7)) for w in range(8, 13)]
    hg2 = [(w, (8, 6 + w - 13)) for w in range(13, 16)]
    epochs = (2, 2, 2) if quick else (50, 100, 150)
    return [("BG", epochs[0], basic), ("HG1", epochs[1], basic + hg1),
            ("HG2", epochs[2], basic + hg1 + hg2), ("TEST", 1, [(w, None) for w in range(16)])]


def make_run(folder: Path, quick: bool = False) -> Path:
    rng = np.random.default_rng(0)
    step = 0
    with McapLogWriter(folder / "rep-000.mcap", urdf=robot_urdf(), words=WORDS,
                       metadata={"config": {"toml": "[sim]\nobject_size = [0.4, 0.24, 1.1]\n"}}
                       ) as w:
        for stage, epochs, trials in _plan(quick):
            code = schema.STAGE_CODE[stage]
            for epoch in range(epochs):
                for trial, (word, parts) in enumerate(trials):
                    if stage == "TEST":
                        cycles = [("test", 0, word)]
                    elif parts is None:
                        cycles = [("imitate", 0, word)]
                    else:
                        cycles = [("recall", c, p) for c, p in enumerate(parts)]
                        cycles.append(("transfer", 0, word))
                    first, blocks = step, []
                    for phase, cycle, unit in cycles:
                        b = trial_block(rng, step, stage=code, epoch=epoch, trial=trial,
                                        word=unit, phase=schema.PHASE_CODE[phase])
                        b["cycle"] = cycle
                        w.write_steps(b, block_times(b))
                        blocks.append(b)
                        step += len(b)
                    row = trial_row(np.concatenate(blocks))
                    row["word"], row["first_step"], row["n_steps"] = word, first, step - first
                    row["phase"] = schema.PHASE_CODE[cycles[-1][0]]
                    w.write_trial(row, int(block_times(blocks[-1])[-1]))
    runfolder.write_json(folder / runfolder.MANIFEST, runfolder.manifest(
        replications=1, seed=0, log_level="steps", status="complete",
        command="bench/bench_replay.py"))
    return folder


def timed(run: Path, out: Path, repeat: int, **kw) -> tuple[float, float]:
    best = float("inf")
    for _ in range(repeat):
        out.unlink(missing_ok=True)  # a replay is never written over a file: clear our own
        t = time.perf_counter()
        write_replay(run, out, **kw)
        best = min(best, time.perf_counter() - t)
    return best, out.stat().st_size / 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--run", type=Path, help="a real run folder (default: make one here)")
    ap.add_argument("--repeat", type=int, default=3, help="best of R (the whole run: once)")
    ap.add_argument("--keep", action="store_true", help="keep the files written")
    ap.add_argument("--quick", action="store_true", help="a tiny log: checks the script runs")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench_replay_"))
    if args.run is None:
        t = time.perf_counter()
        run = make_run(tmp, args.quick)
        print(f"made a paper-shaped replication log in {time.perf_counter() - t:.1f} s")
    else:
        run = args.run
    t = time.perf_counter()
    log = read_log(sorted(run.glob("*.mcap"))[0] if run.is_dir() else run)
    read_s = time.perf_counter() - t
    n = len(log.steps)
    n_test = int((log.steps["stage"] == schema.STAGE_CODE["TEST"]).sum())
    print(f"log: {n} steps, {n_test} in TEST; read_log {read_s:.2f} s "
          f"(included in every time below)")
    rows = [
        ("one episode (TEST stage)", {}, n_test, 2.0, args.repeat),
        ("one trial (TEST, GRAB)", {"word": "GRAB"}, None, 2.0, args.repeat),
        ("whole replication", {"stage": "all"}, n, 60.0, 1),
    ]
    for name, kw, steps, budget, rep in rows:
        out = tmp / f"{name.split()[0]}-{len(kw)}.rrd"
        secs, mb = timed(run, out, rep, **kw)
        steps_txt = f"{steps} steps, " if steps else ""
        print(f"{name:26s}: {secs:6.2f} s ({steps_txt}{mb:.1f} MB)   budget < {budget:.0f} s: "
              f"{'ok' if secs < budget else 'OVER'}")
        if not args.keep:
            out.unlink()
    if not args.keep:
        for p in tmp.glob("*"):
            p.unlink()
        tmp.rmdir()
    else:
        print(f"files in {tmp}")


if __name__ == "__main__":
    main()
