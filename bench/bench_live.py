"""What the live rerun view costs a training run: a logged replication with and without it.

    python bench/bench_live.py [--repeat R] [--bg-epochs N] [--viewer]

The same curriculum (cut to a few epochs) runs in this process, alternating, best of R:
  * logged   — the run's McapLogWriter alone (what ``grounding run`` does);
  * live save — ``LiveSink(writer, "save=FILE.rrd")``: the rerun SDK's whole cost, the file
    standing in for the viewer;
  * live connect (``--viewer``) — ``LiveSink(writer, "connect=URL")`` to a headless rerun viewer
    this script spawns (needs the ``rerun`` executable and a Vulkan driver, e.g. Debian's
    mesa-vulkan-drivers), so the viewer's own CPU use competes with the run as it would.
Then the sink alone, robust to a busy machine: 200 000 trial-shaped steps
(``tools/fake_logs.py``) through ``LiveSink(NullSink(), "save=…")`` with a clock that
says the run goes at 10 000 or 3 000 steps/s; its CPU time per step (all threads) against the
run's own time per step.
Prints steps/s and the throughput ratio to "logged" (budget: >= 0.80), the process's CPU time
per step (all threads: on a busy machine the steadier figure), the steps that reached rerun and
the stride the sink chose.
"""

from __future__ import annotations

import argparse
import os
import socket
import sys
import tempfile
import time
from pathlib import Path

from grounding.config.experiment import load_config, to_toml
from grounding.learner.lexicon import Lexicon
from grounding.learner.replication import run_replication
from grounding.logging.rerun.live import LiveSink
from grounding.logging.step_records import StepRecorder
from grounding.logging.writer import McapLogWriter
from grounding.sim.urdf import robot_urdf

TOOLS = Path(__file__).resolve().parents[1] / "tools"  # the fakes
sys.path.insert(0, str(TOOLS))


def one(config, lexicon, folder: Path, target: str | None
        ) -> tuple[float, int, int, int, float]:
    """(steps/s of wall time, steps, steps streamed, stride, CPU µs per step of this process:
    all its threads, rerun's encoders and senders included)."""
    metadata = {"config": {"toml": to_toml(config)}}
    urdf, words = robot_urdf(), lexicon.by_unit()
    path = folder / f"bench-{time.perf_counter_ns()}.mcap"
    t = time.perf_counter()
    cpu = time.process_time()
    sink = McapLogWriter(path, urdf=urdf, words=words, metadata=metadata)
    if target is not None:
        sink = LiveSink(sink, target, urdf=urdf, words=words, metadata=metadata)
    with sink:
        result, _ = run_replication(config, lexicon, 0,
                                    StepRecorder(sink, time_step=config.sim.time_step))
    rate = result.steps / (time.perf_counter() - t)
    cpu_us = (time.process_time() - cpu) / result.steps * 1e6
    shown = sink.steps_shown if target is not None else 0
    stride = sink.stride if target is not None else 0
    path.unlink()
    if target is not None and target.startswith("save="):
        Path(target.removeprefix("save=")).unlink()  # the next repeat saves to the same name
    return rate, result.steps, shown, stride, cpu_us


class _Clock:
    """Wall time as a run of a given speed would see it (advanced by the caller)."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def sink_alone(folder: Path, rate: float, trials: int = 2000) -> tuple[float, int, int]:
    """(CPU µs per step of LiveSink over a NullSink, steps streamed, stride) at ``rate``."""
    from fake_logs import FAKE_WORDS, run_blocks

    from grounding.logging.sink import NullSink

    blocks = list(run_blocks(trials))
    clock = _Clock()
    sink = LiveSink(NullSink(), f"save={folder}/alone-{time.perf_counter_ns()}.rrd",
                    urdf=robot_urdf(), words=FAKE_WORDS, clock=clock)
    cpu = time.process_time()
    n = 0
    for block, times, row, t in blocks:
        clock.t += len(block) / rate
        sink.write_steps(block, times)
        sink.write_trial(row, t)
        n += len(block)
    sink.close()
    return (time.process_time() - cpu) / n * 1e6, sink.steps_shown, sink.stride


def _free_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--bg-epochs", type=int, default=6)
    ap.add_argument("--viewer", action="store_true",
                    help="also stream to a headless rerun viewer spawned here")
    args = ap.parse_args()
    config = load_config(overrides={"curriculum": {"bg_epochs": args.bg_epochs,
                                                   "hg1_epochs": 2, "hg2_epochs": 2}})
    lexicon = Lexicon.load()
    viewer = None
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        modes: dict[str, str | None] = {"logged": None, "live save": f"save={folder}/live.rrd"}
        if args.viewer:
            from rerun.experimental import ViewerClient

            os.environ["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"
            os.environ.setdefault("XDG_RUNTIME_DIR", tempfile.mkdtemp(prefix="xdg-"))
            port = _free_port()
            viewer = ViewerClient.spawn(headless=True, port=port, hide_welcome_screen=True)
            time.sleep(2.0)
            modes["live connect"] = f"connect=rerun+http://127.0.0.1:{port}/proxy"
        results: dict[str, list[tuple[float, int, int, int, float]]] = {m: [] for m in modes}
        try:
            for _ in range(args.repeat):
                for name, target in modes.items():
                    results[name].append(one(config, lexicon, folder, target))
        finally:
            if viewer is not None:
                viewer.quit()
        alone = {rate: sink_alone(folder, rate) for rate in (10_000.0, 3_000.0)}
    base = max(r[0] for r in results["logged"])
    base_cpu = min(r[4] for r in results["logged"])
    steps = results["logged"][0][1]
    print(f"steps per replication: {steps}; best of {args.repeat}; load average at the end "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    for name, runs in results.items():
        best = max(runs, key=lambda r: r[0])
        cpu = min(r[4] for r in runs)
        extra = "" if name == "logged" else (
            f"   throughput ratio {best[0] / base:.3f} (budget >= 0.80), CPU {cpu / base_cpu:.3f}x"
            f"; {best[2]} steps streamed, stride {best[3]}")
        print(f"{name:13s}: {best[0]:8.0f} steps/s, {cpu:6.1f} CPU µs/step{extra}")
    for rate, (us, shown, stride) in alone.items():
        print(f"sink alone, a run at {rate:5.0f} steps/s: {us:5.2f} CPU µs/step "
              f"({us * rate / 1e6:.1%} of that run's step time; {shown} steps streamed, "
              f"stride {stride})")


if __name__ == "__main__":
    main()
