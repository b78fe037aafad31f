"""The world's physics clock (sim/physics_clock.py): every physics step counted once, on the
compiled loop and the Python one alike, its time taken, and the count a replication reports
the same as pybullet's own count of ``stepSimulation`` calls."""

import json
import time

import pybullet
import pytest
from episode_support import STEPS, config, ctx, python_loop, session

from grounding.config.experiment import load_config
from grounding.learner.lexicon import Lexicon
from grounding.learner.replication import open_world, run_replication
from grounding.sim import physics_clock


@pytest.fixture(scope="module")
def world():
    with open_world(config()) as w:
        yield w


def counting_steps(monkeypatch) -> list[int]:
    """pybullet's stepSimulation, counted (the compiled loop steps past it, in C)."""
    calls = [0]
    real = pybullet.stepSimulation

    def counting(*args, **kwargs):
        calls[0] += 1
        return real(*args, **kwargs)

    monkeypatch.setattr(pybullet, "stepSimulation", counting)
    return calls


def imitation_steps(world) -> tuple[int, int]:
    """(steps, ns) the clock gained over one imitation action."""
    s, _ = session(world, config(), log_steps=False)
    before = world.clock.copy()
    s.imitate(ctx(), 0.05)
    gained = world.clock - before
    return int(gained[physics_clock.STEPS]), int(gained[physics_clock.TOTAL_NS])


def test_both_loops_count_and_time_every_step(world, monkeypatch):
    imitation_steps(world)  # from here on every action starts as the one before left it
    compiled = imitation_steps(world)
    python_loop(monkeypatch)
    calls = counting_steps(monkeypatch)
    python = imitation_steps(world)
    assert compiled[0] == python[0] == calls[0] > STEPS
    assert compiled[1] > 0 and python[1] > 0


def test_the_compiled_loop_reads_a_clock(world):
    """Were clock_gettime not found, the loop would count its steps and time none."""
    assert world.clock[physics_clock.ADDRESS] != 0


def test_a_replication_reports_what_pybullet_stepped(monkeypatch):
    python_loop(monkeypatch)
    calls = counting_steps(monkeypatch)
    cfg = load_config(preset="smoke")
    result, _ = run_replication(cfg, Lexicon.load(), 0)
    # and the one step the world's C API was checked with took (sim/stepio/capi.py's probe)
    assert result.physics_steps == calls[0] + 1 > result.steps // 2
    assert 0 < result.physics_s


def test_time_off_the_core_is_not_counted_as_physics():
    """A clock that timed the whole span as physics, half of it asleep (as a stopped process
    or one waiting for a core would be): the physics is given as the CPU time the thread had,
    about half the span, not all of it."""
    clock = physics_clock.new_clock()
    span = physics_clock.Span()
    start, cpu = time.perf_counter(), time.thread_time()
    while time.thread_time() - cpu < 0.05:  # busy
        pass
    time.sleep(time.perf_counter() - start)  # as long asleep
    clock[physics_clock.TOTAL_NS] = int((time.perf_counter() - start) * 1e9)
    assert 0 < span.physics_cpu_s(clock) < 0.75 * physics_clock.seconds(clock)


def test_the_run_adds_up_its_physics_and_its_results_stay_deterministic(logged_smoke):
    """summary.json has the replications' physics (steps and seconds); rep-XXX.json only
    the step count, the same for the same seed and config (tests/test_sweep.py compares the
    files), not the seconds, which a measurement of this run is."""
    summary = json.loads((logged_smoke / "summary.json").read_text())
    reps = [json.loads((logged_smoke / f"rep-00{i}.json").read_text()) for i in range(2)]
    assert all("physics_s" not in r and r["physics_steps"] > r["steps"] // 2 for r in reps)
    assert summary["physics_steps"] == sum(r["physics_steps"] for r in reps)
    assert 0 < summary["physics_s"] < summary["elapsed_s"] * len(reps)
