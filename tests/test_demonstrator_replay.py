"""The demonstrator performs each word alone, once, and the trials replay it
(``sim.demonstrator_replay``): the recording is what the world gives, every trial sees the
same one, and a robot put to sleep for an action wakes up exactly as it was."""

import tomllib

import numpy as np
import pytest

from grounding.config.experiment import load_config
from grounding.learner.lexicon import Lexicon
from grounding.logging.reader import read_log
from grounding.logging.schema import PHASE_CODE
from grounding.sim.demonstrator import combined_program
from grounding.sim.perform import record
from grounding.sim.world import World

LEXICON = Lexicon.load()


def program(word: str, steps: int = 40) -> np.ndarray:
    return combined_program(LEXICON.basic_parts(word), steps)


def act(world: World, demo: np.ndarray | None, imitator: np.ndarray) -> tuple[list, list]:
    """One action; ``demo`` None: the demonstrator sleeps through it."""
    world.reset()
    if demo is None:
        world.pause(0)
    xs, ys = [], []
    for t, cmd in enumerate(imitator.tolist()):
        if demo is not None:
            world.command(0, demo[t].tolist())
        world.command(1, cmd)
        world.step()
        xs.append(world.angles_list(0))
        ys.append(world.angles_list(1))
    return xs, ys


def test_a_recording_is_the_same_whatever_came_before_and_in_a_fresh_world():
    with World() as w:
        first = record(w, 0, program("CARRY"))
        act(w, program("PULL"), program("MOVE_BACKWARD"))  # both rolling, between
        act(w, None, program("PULL"))  # and the demonstrator asleep
        again = record(w, 0, program("CARRY"))
    with World() as fresh:
        other = record(fresh, 0, program("CARRY"))
    assert first == again == other  # bit for bit
    assert first.angles[-1] != first.start  # it did move


def test_a_paused_robot_wakes_up_exactly_as_it_was():
    with World() as w, World() as fresh:
        reference = act(fresh, program("GRAB"), program("CLOSE_LEFT_ARM"))
        act(w, None, program("MOVE_FORWARD"))  # demonstrator asleep for a whole action
        assert act(w, program("GRAB"), program("CLOSE_LEFT_ARM")) == reference


def test_the_imitator_moves_the_same_beside_a_sleeping_demonstrator():
    with World() as w:
        live = act(w, program("CARRY"), program("PULL"))
        asleep = act(w, None, program("PULL"))
    assert asleep[1] == live[1]
    assert asleep[0] == [asleep[0][0]] * len(asleep[0])  # the sleeper did not move


@pytest.fixture(scope="module")
def smoke_logs(cli, logged_run, tmp_path_factory):
    """A smoke run's log with the demonstrator's recordings replayed (the default: conftest's
    ``logged_run``) and one of the same run with the demonstrator performing live."""
    out = tmp_path_factory.mktemp("replay") / "false"
    r = cli("run", "--preset", "smoke", "--no-report", "--no-replay", "--quiet",
            "--out", str(out), "--set", "sim.demonstrator_replay=false")
    assert r.returncode == 0, r.stderr
    logs = {"true": read_log(logged_run / "rep-000.mcap"), "false": read_log(out / "rep-000.mcap")}
    for replay, log in logs.items():
        sim = tomllib.loads(log.metadata["config"]["toml"])["sim"]
        assert str(sim["demonstrator_replay"]).lower() == replay
    return logs


def _demonstrations(log) -> dict[int, list[np.ndarray]]:
    """Per word, the demonstrator's angles in each trial that acted (not the recalls)."""
    steps, out = log.steps, {}
    acting = steps[steps["phase"] != PHASE_CODE["recall"]]
    starts = np.flatnonzero(acting["trial_step"] == 0)
    for a, b in zip(starts, [*starts[1:], len(acting)], strict=True):
        out.setdefault(int(acting["word"][a]), []).append(acting["demonstrator_angles"][a:b])
    return out


def test_every_trial_of_a_word_sees_the_one_recording(smoke_logs):
    config = load_config(preset="smoke")
    with World(config.sim) as w:
        for unit, trials in _demonstrations(smoke_logs["true"]).items():
            word = next(w.name for w in LEXICON.words.values() if w.unit == unit)
            alone = record(w, 0, program(word, config.curriculum.steps_per_action))
            logged = np.asarray(alone.angles, dtype=trials[0].dtype)  # as the log stores them
            for angles in trials:
                assert np.array_equal(angles, logged), word


def test_live_performances_differ_from_the_recording_only_by_the_solver_artifact(smoke_logs):
    live, replayed = (_demonstrations(smoke_logs[k]) for k in ("false", "true"))
    assert live.keys() == replayed.keys()
    worst = max(float(np.abs(t - replayed[u][0]).max()) for u, ts in live.items() for t in ts)
    assert worst < 0.05  # measured: up to 0.03 rad, when the imitator rolls
