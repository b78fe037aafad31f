"""The step backends (sim/stepio/): the C API's compiled loop against the loop through
pybullet's Python functions, the same step data to the bit and the same failures; the C API
checked before it is used, the Python backend wherever it does not check, and said so.

The speed is why the C-API backend exists (bench/bench_sim.py); what is held here is that it
changes nothing else.  Every case runs one action each way in the same world from the same
weights and compares the logged blocks byte for byte, the trial scores and the weights after."""

import json
import math

import numpy as np
import pybullet
import pytest
from episode_support import config, ctx, python_loop, session

from grounding.learner.episode import TrainingError
from grounding.learner.replication import open_world
from grounding.sim.stepio import capi, capi_platform, choice


@pytest.fixture(scope="module", params=["servo", "torque"])
def world(request):
    with open_world(config(motor=request.param)) as w:
        yield w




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
    io = world.step_io
    assert io.name == "c_api" and io.note == ""
    assert io.api.robot == world.robots[1] and io.api.handle[0] != 0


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
        with open_world(config()) as w:
            if patch:
                python_loop(monkeypatch)
            w.objects[1] = 10_000
            if not patch:  # the C API's robot was made with the world
                w.step_io.api = w.step_io.api._replace(object=10_000)
            s, sink = session(w)
            with pytest.raises(pybullet.error, match="GetBasePositionAndOrientation failed"):
                s.imitate(ctx(), 0.05)
            assert sink.blocks == [] and s.step == 0


def fallback_world(monkeypatch, capsys, **patches):
    """A world built with a platform fact patched (capi_platform's), its backend and what it
    said on stderr."""
    for name, value in patches.items():
        monkeypatch.setattr(capi_platform, name, value)
    capi_platform.library.cache_clear()
    monkeypatch.setattr(choice, "_announced", set())
    try:
        with open_world(config()) as w:
            s, sink = session(w)
            s.imitate(ctx(), 0.05)
            io = w.step_io
    finally:
        capi_platform.library.cache_clear()
    assert len(sink.blocks) == 1 and not math.isnan(sink.trials[0]["final_posture_error"])
    return io, capsys.readouterr().err


@pytest.mark.parametrize("patches, why", [
    ({"API_VERSION": 1}, "C API is version"),
    ({"CLIENT_TABLE": "no_such_table"}, "KeyError"),
    ({"MAX_PHYSICS_CLIENTS": 512}, "not a table of 512 pointers"),
    ({"TORQUE": 3}, "control modes"),
    ({"ACTUAL_STATE_DONE": 22}, "did not answer with status 22"),
    ({"STEP_DONE": 27}, "a step through the C API failed"),
])
def test_where_the_c_api_differs_the_python_backend_runs_and_says_so(monkeypatch, capsys,
                                                                      patches, why):
    """A pybullet of another API version, a library without the table, a status code that
    is not the one assumed: the world steps through Python, says why once on stderr, and
    its backend's name and note say so."""
    io, err = fallback_world(monkeypatch, capsys, **patches)
    assert io.name == "python" and why in io.note
    assert err.count("\n") == 1 and why in err and "Python functions" in err


def test_a_step_that_differs_from_pythons_is_caught(monkeypatch, capsys):
    """A C API whose commands do not do what pybullet's wrappers do: the probe's step through
    it ends in another state than the same step through Python (here the Python step's state
    read one ulp off), and the world steps through Python."""
    real, reads = capi._python_state, []

    def off(world, role):
        q, pose = real(world, role)
        reads.append(1)
        if len(reads) == 3:  # the state check, the C API's step, the Python one's
            q[0] = np.nextafter(q[0], np.inf)
        return q, pose

    monkeypatch.setattr(capi, "_python_state", off)
    io, err = fallback_world(monkeypatch, capsys)
    assert io.name == "python" and "does not give the state" in io.note and err


def test_a_fallback_is_announced_once_a_process(monkeypatch, capsys):
    monkeypatch.setattr(choice, "_announced", set())
    for _ in range(2):
        choice.announce(choice.fallback_note("a reason"))
    assert capsys.readouterr().err.count("\n") == 1


def test_a_closed_worlds_step_io_is_refused():
    """After World.close() the client's handle is freed: nothing may step through it, and
    the compiled step itself makes no call through a zeroed handle."""
    w = open_world(config())
    s, _ = session(w)
    s.imitate(ctx(), 0.05)
    io, api = w.step_io, w.step_io.api
    w.close()
    assert api.handle[0] == 0
    with pytest.raises(RuntimeError, match="closed world"):
        s.imitate(ctx(), 0.05)
    state = np.zeros((capi.kernels.STATE_ROWS, len(w.driven)))
    assert capi.step(api, w.motor, state, np.empty(0), np.empty(0)) == capi.CLOSED
    assert io.closed


def test_the_backend_that_ran_is_named_in_the_run_folder(logged_run):
    """summary.json and the log's metadata say which step backend stepped the world."""
    from grounding.logging.integrity import log_head

    summary = json.loads((logged_run / "summary.json").read_text())
    assert summary["step_io"] == {"c_api": 1}
    assert log_head(logged_run / "rep-000.mcap").metadata["run"]["step_io"] == "c_api"


def test_the_control_modes_are_pybullets():
    assert (capi_platform.POSITION_VELOCITY_PD, capi_platform.TORQUE) == (
        pybullet.POSITION_CONTROL, pybullet.TORQUE_CONTROL)


def test_a_library_without_a_symbol_table_is_refused(tmp_path):
    fake = tmp_path / "lib.so"
    fake.write_bytes(b"not an ELF library" * 10)
    with pytest.raises(ValueError):
        capi_platform.symbols_of(str(fake), ("sPhysicsClients1",))
    with pytest.raises(KeyError):
        capi_platform.symbols_of(pybullet.__file__, ("no_such_symbol_here",))
