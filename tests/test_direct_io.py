"""The compiled loop (sim/direct.py: pybullet's C API from compiled code) against the loop
through pybullet's Python functions: the same step data to the bit, the same failures, and the
Python loop wherever the C API is not to be had.

The speed is why it exists (bench/bench_sim.py); what is held here is that it changes nothing
else.  Every case runs one action each way in the same world from the same weights and
compares the logged blocks byte for byte, the trial scores and the weights after."""

import math

import pybullet
import pytest
from episode_support import config, ctx, session

from grounding.learner.episode import TrainingError
from grounding.learner.replication import open_world
from grounding.sim import direct
from grounding.sim import world as world_module


@pytest.fixture(scope="module", params=["servo", "torque"])
def world(request):
    with open_world(config(motor=request.param)) as w:
        yield w


def python_loop(monkeypatch) -> None:
    monkeypatch.setattr(world_module.World, "direct_io", lambda self, role: None)


def act(world, kind: str, log: bool = True, lr: float = 0.05, **kwargs):
    """One action of ``kind`` from seed 0's weights: (blocks, trial records, weights)."""
    cfg = config(motor=world.config.motor)
    s, sink = session(world, cfg, log_steps=log, **kwargs)
    if kind == "imitate":
        s.imitate(ctx(), lr)
    elif kind == "transfer":
        s.transfer(ctx("HG1", "GRAB"), lr)
    else:
        s.test(ctx("TEST"))
    return sink, weights(s.net)


def weights(net) -> list[bytes]:
    return [a.tobytes() for a in (net.w_in_t, net.b_h, net.w_out, net.b_o)]


def same(a, b) -> None:
    (sink_a, w_a), (sink_b, w_b) = a, b
    assert len(sink_a.blocks) == len(sink_b.blocks) > 0
    for x, y in zip(sink_a.blocks, sink_b.blocks, strict=True):
        assert x.tobytes() == y.tobytes()
    assert [t.tobytes() for t in sink_a.trials] == [t.tobytes() for t in sink_b.trials]
    assert w_a == w_b


def test_this_install_takes_the_compiled_loop(world):
    """The default path on pybullet's wheels: were it silently off, every test below would
    compare the Python loop with itself."""
    io = world.direct_io(1)
    assert io is not None and io.robot == world.robots[1] and io.torque == world.torque
    assert world.direct_io(1) is io  # found once per world and robot


@pytest.mark.parametrize("kind", ["imitate", "transfer", "test"])
def test_the_compiled_loop_logs_what_the_python_loop_logs(world, monkeypatch, kind):
    compiled = act(world, kind)
    python_loop(monkeypatch)
    same(compiled, act(world, kind))


def test_unlogged_the_compiled_loop_learns_what_the_python_loop_learns(world, monkeypatch):
    compiled = act(world, "imitate", log=False)
    python_loop(monkeypatch)
    python = act(world, "imitate", log=False)
    assert compiled[0].blocks == python[0].blocks == []
    assert compiled[1] == python[1]
    assert compiled[0].trials[0].tobytes() == python[0].trials[0].tobytes()


def test_kept_actions_are_the_same_either_way(world, monkeypatch):
    """The operator's Recordings of the imitator (poses from the compiled loop's rows)."""
    cfg = config(motor=world.config.motor)
    kept = []
    for patch in (False, True):
        if patch:
            python_loop(monkeypatch)
        s, _ = session(world, cfg, keep_actions=True)
        s.imitate(ctx(), 0.05)
        kept.append(s.last_imitation)
    assert kept[0] == kept[1]


def test_a_diverging_learner_stops_where_the_python_loop_stops(world, monkeypatch):
    """An infinite learning rate: the weights overflow at the first step, the second step's
    output is NaN and is refused, the error names the weight, and the step before it is
    logged alike."""
    runs = []
    for patch in (False, True):
        if patch:
            python_loop(monkeypatch)
        s, sink = session(world, config(motor=world.config.motor))
        with pytest.raises(TrainingError, match="weight became NaN"):
            s.imitate(ctx(), math.inf)
        runs.append((sink, s.step))
    (a, steps_a), (b, steps_b) = runs
    assert steps_a == steps_b == 1 and len(a.blocks) == len(b.blocks) == 1
    assert a.blocks[0].tobytes() == b.blocks[0].tobytes()


def test_a_failed_call_is_pybullets_error_either_way(monkeypatch):
    """The imitator's object taken for a body the world does not have: the first pose read
    fails, and the compiled loop raises what pybullet's own function raises, with nothing
    logged."""
    for patch in (False, True):
        if patch:
            python_loop(monkeypatch)
        with open_world(config()) as w:
            w.objects[1] = 10_000
            s, sink = session(w)
            with pytest.raises(pybullet.error, match="GetBasePositionAndOrientation failed"):
                s.imitate(ctx(), 0.05)
            assert sink.blocks == [] and s.step == 0


def test_without_the_c_api_the_python_loop_runs(monkeypatch):
    """No client table to be found (a stripped or other build of pybullet): no compiled I/O,
    and an action still runs."""
    monkeypatch.setattr(direct, "_library", lambda: None)
    with open_world(config()) as w:
        assert w.direct_io(1) is None
        s, sink = session(w)
        s.imitate(ctx(), 0.05)
        assert len(sink.blocks) == 1 and not math.isnan(sink.trials[0]["final_posture_error"])


def test_the_control_modes_are_pybullets():
    assert (direct.POSITION_VELOCITY_PD, direct.TORQUE) == (pybullet.POSITION_CONTROL,
                                                           pybullet.TORQUE_CONTROL)


def test_a_library_without_a_symbol_table_is_refused(tmp_path):
    fake = tmp_path / "lib.so"
    fake.write_bytes(b"not an ELF library" * 10)
    with pytest.raises(ValueError):
        direct._symbols(str(fake), ("sPhysicsClients1",))
    with pytest.raises(KeyError):
        direct._symbols(pybullet.__file__, ("no_such_symbol_here",))
