"""Which outputs each of Fig. 3's cycles teaches (``curriculum.cycle_teaches``).

Under "driven" a cycle teaches the outputs its own defining word drives, judged from the
learner's own recall: an output goes to the defining word whose recalled output stands
farthest from the median of the other known words' (learner/transfer.py ``drives``).  An
output a cycle does not teach has a NaN target in the log and that cycle leaves its weights
and bias alone.  "all" (every cycle teaches every output) is today's model, byte for byte.
"""

import hashlib

import numpy as np
import pytest
from episode_support import STEPS, TINY, Keep, ctx
from mcap.reader import make_reader

from grounding.config.experiment import load_config
from grounding.core.names import PHASES
from grounding.learner.episode import Session
from grounding.learner.lexicon import Lexicon
from grounding.learner.network import Network
from grounding.learner.replication import open_world
from grounding.learner.transfer import drives, joint_map_masks
from grounding.logging.step_records import StepRecorder

PAPER = Lexicon.load(None)


def _cycles(mask: np.ndarray) -> list[set[int]]:
    return [set(np.flatnonzero(row).tolist()) for row in mask]


# ------------------------------------------------------------------ the criterion itself
def test_an_opened_arms_smaller_hold_is_its_own_word_s_to_teach():
    """OPEN_ARMS = OPEN_LEFT_ARM + OPEN_RIGHT_ARM under torque: every word holds the lifts
    against gravity (~0.16), but an opened arm's hold is small (~0.06).  The left lift is
    OPEN_LEFT_ARM's to teach although OPEN_RIGHT_ARM holds it harder; the largest |output|
    (merge's criterion) would give it to OPEN_RIGHT_ARM and lift the opened arm."""
    hold, small = 0.16, 0.06
    open_left = [0.5, -0.4, 0.0, 0.0, small, hold, 0.0, 0.0]
    open_right = [0.0, 0.0, 0.5, -0.4, hold, small, 0.0, 0.0]
    others = [[-0.5, 0.4, 0.0, 0.0, 0.2, hold, 0.0, 0.0],  # CLOSE_LEFT_ARM
              [0.0, 0.0, -0.5, 0.4, hold, 0.2, 0.0, 0.0],  # CLOSE_RIGHT_ARM
              [0.0, 0.0, 0.0, 0.0, 0.6, hold, 0.0, 0.0],  # LIFT_LEFT_ARM
              [0.0, 0.0, 0.0, 0.0, hold, 0.6, 0.0, 0.0],  # LIFT_RIGHT_ARM
              [0.0, 0.0, 0.0, 0.0, hold, hold, 0.3, 0.3],  # MOVE_FORWARD
              [0.0, 0.0, 0.0, 0.0, hold, hold, -0.3, -0.3]]  # MOVE_BACKWARD
    recalls = np.array([open_left, open_right])
    driven = _cycles(drives(recalls, np.array(others)))
    assert driven[0] >= {0, 1, 4} and driven[1] >= {2, 3, 5}
    assert driven[0] | driven[1] == set(range(8)) and not driven[0] & driven[1]
    strongest = _cycles(drives(recalls, np.array([])))
    assert 4 in strongest[1] and 5 in strongest[0]  # the larger hold wins: the wrong word


def test_the_oracle_takes_each_cycle_s_outputs_from_the_joint_map():
    """joint_map (a control): a cycle teaches every output but those another defining word
    moves, so a hold neither word moves is taught by both cycles."""
    grab = _cycles(joint_map_masks(PAPER, PAPER.words["GRAB"]))
    assert grab == [{0, 1, 4, 5, 6, 7}, {2, 3, 4, 5, 6, 7}]
    carry = _cycles(joint_map_masks(PAPER, PAPER.words["CARRY"]))
    assert carry == [{0, 1, 2, 3, 4, 5}, {4, 5, 6, 7}]
    cheer = _cycles(joint_map_masks(PAPER, PAPER.words["CHEER"]))
    assert cheer == [{0, 1, 2, 3, 4, 5}, {0, 1, 2, 3, 6, 7}]


# ------------------------------------------------------------------ a transfer trial
@pytest.fixture(scope="module")
def world():
    with open_world(_config("all")) as w:
        yield w


def _config(rule: str):
    return load_config(preset="learning", overrides={"curriculum": {
        "steps_per_action": STEPS, "transfer": "sequential", "cycle_teaches": rule}})


# Each word's recalled output, as the input weight that sets it (output i hangs on hidden
# unit i alone, through a weight of 4, biases 0): the left lift (4) held harder by
# CLOSE_LEFT_ARM than by the other words, the right lift (5) held *less* by CLOSE_RIGHT_ARM.
RECALL = {"MOVE_FORWARD": [0, 0, 0, 0, 1.5, 1.5, 3, 3],
          "CLOSE_LEFT_ARM": [-3, 3, 0, 0, 2.5, 1.5, 0, 0],
          "CLOSE_RIGHT_ARM": [0, 0, -3, 3, 1.5, 0.5, 0, 0]}


def _designed_network(cfg) -> Network:
    net = Network.initial(np.random.default_rng(0), architecture=cfg.network.architecture)
    net.w_out[:] = 0.0
    net.w_out[np.arange(8), np.arange(8)] = 4.0
    net.b_o[:] = 0.0
    net.b_h[:] = 0.0
    for word, column in RECALL.items():
        net.w_in_t[TINY.words[word].unit] = column
    return net


def _teach_grab(world, rule: str):
    """One GRAB transfer trial; per cycle, the weights before and after it and its rows."""
    cfg = _config(rule)
    net = _designed_network(cfg)
    sink = Keep()
    s = Session(world, net, TINY, cfg, StepRecorder(sink, time_step=cfg.sim.time_step))
    cycles = []
    act = s.act

    def watched(*args, **kwargs):
        before = net.weights()
        score = act(*args, **kwargs)
        cycles.append((before, net.weights()))
        return score

    s.act = watched
    s.transfer(ctx(stage="HG1", word="GRAB"), 0.05)
    steps = sink.steps()
    transfer = PHASES.index("transfer")
    rows = [steps[(steps["phase"] == transfer) & (steps["cycle"] == c)] for c in range(2)]
    return cycles, rows


@pytest.mark.parametrize("rule, taught", [
    ("driven", [{0, 1, 4, 6, 7}, {2, 3, 5}]),
    ("strongest", [{0, 1, 4, 5, 6, 7}, {2, 3}]),  # the right lift to the harder hold
    ("joint_map", [{0, 1, 4, 5, 6, 7}, {2, 3, 4, 5, 6, 7}]),
])
def test_a_cycle_teaches_the_outputs_its_word_drives_and_leaves_the_rest(world, rule, taught):
    cycles, rows = _teach_grab(world, rule)
    assert len(cycles) == 2
    for c, ((before, after), logged) in enumerate(zip(cycles, rows, strict=True)):
        assert len(logged) == STEPS
        target = logged["target"]
        for i in range(8):
            moved = (not np.array_equal(before.w_out[i], after.w_out[i]),
                     before.b_out[i] != after.b_out[i])
            if i in taught[c]:
                assert np.all(np.isfinite(target[:, i])), (c, i)
                assert all(moved), (c, i)
            else:
                assert np.all(np.isnan(target[:, i])), (c, i)
                assert not any(moved), (c, i)
                assert np.all(np.isnan(logged["error"][:, i]))


def test_under_all_every_cycle_teaches_every_output(world):
    cycles, rows = _teach_grab(world, "all")
    for (before, after), logged in zip(cycles, rows, strict=True):
        assert np.all(np.isfinite(logged["target"]))
        assert all(before.b_out != after.b_out)


# ------------------------------------------------------------------ "all" is today's model
# The /step payload hash of this run at the code before cycle_teaches existed: the reading
# "all" keeps torque x sequential's step data byte for byte.
ALL_HASH = "d471e0eab2d1046337d456abf391ba6b7cdc1f2a4ff1af0e4f75bff7642654fc"


def test_all_leaves_torque_sequential_step_data_byte_identical(cli, tmp_path):
    out = tmp_path / "run"
    r = cli("run", "--preset", "smoke", "--set", "lexicon=tiny", "--set", "sim.motor=torque",
            "--set", "curriculum.transfer=sequential", "--set", "curriculum.cycle_teaches=all",
            "--no-report", "--no-replay", "--jobs", "1", "--out", str(out))
    assert r.returncode == 0, r.stderr
    digest = hashlib.sha256()
    with open(out / "rep-000.mcap", "rb") as f:
        for _, _, message in make_reader(f).iter_messages(topics=["/step"],
                                                          log_time_order=True):
            digest.update(message.data)
    assert digest.hexdigest() == ALL_HASH


def test_a_bad_cycle_teaches_is_one_line_and_exit_2(cli):
    r = cli("run", "--set", "curriculum.cycle_teaches=some", "--out", "/nonexistent/x")
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0
    assert "curriculum.cycle_teaches" in r.stderr
