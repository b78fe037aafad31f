"""What a run folder holds, against answers known without the runner: a stage's checkpoint is
the imitator of the same seed run with the later stages at 0 epochs, replication seeds are
``SeedSequence([seed, index])`` (pinned values), and the summary averages only the replications
that finished their test and says how many did."""

from __future__ import annotations

import statistics
from pathlib import Path

import numpy as np
import pytest

from grounding.config.experiment import load_config
from grounding.core import runfolder
from grounding.experiment.runner import Job, log_metadata, replicate
from grounding.learner.checkpoint import Checkpoint
from grounding.learner.curriculum import load_lexicon
from grounding.learner.network import Network
from grounding.learner.replication import replication_seed

FIELDS = ("w_in", "b_hidden", "w_out", "b_out")


def _config(bg: int, hg1: int, hg2: int, seed: int = 5):
    return load_config(preset="learning", overrides={"seed": seed, "curriculum": {
        "steps_per_action": 10, "bg_epochs": bg, "hg1_epochs": hg1, "hg2_epochs": hg2}})


def _checkpoints(folder: Path, bg: int, hg1: int, hg2: int) -> dict[str, Checkpoint]:
    folder.mkdir()
    config = _config(bg, hg1, hg2)
    result = replicate(Job(config, load_lexicon(config).to_toml(), 1, str(folder), "off"))
    assert result["completed"] and not result["error"]
    run = runfolder.RunFolder(folder)
    return {s: Checkpoint.load(run.checkpoint(1, s)) for s in run.saved_stages(1)}


@pytest.fixture(scope="module")
def stages(tmp_path_factory):
    base = tmp_path_factory.mktemp("stages")
    return {"full": _checkpoints(base / "full", 2, 2, 1),
            "bg only": _checkpoints(base / "bg", 2, 0, 0),
            "no hg2": _checkpoints(base / "hg1", 2, 2, 0)}


def _same(a: Checkpoint, b: Checkpoint) -> None:
    wa, wb = a.network.weights(), b.network.weights()
    for f in FIELDS:
        assert getattr(wa, f).tobytes() == getattr(wb, f).tobytes(), f
    assert a.rng_state == b.rng_state
    assert a.rng().random(4).tolist() == b.rng().random(4).tolist()


def test_a_stage_checkpoint_is_the_imitator_of_the_same_seed_with_the_later_stages_at_0(
        stages):
    """BG's checkpoint of a 2/2/1 run is the final imitator (weights and generator) of the
    2/0/0 run, HG1's that of the 2/2/0 run: nothing of the next stage, not its first trial's
    learning nor its first epoch's shuffle, is in it."""
    full = stages["full"]
    assert list(full) == ["BG", "HG1", "HG2", "TEST"]
    assert list(stages["bg only"]) == ["BG", "TEST"]
    _same(full["BG"], stages["bg only"]["TEST"])
    _same(full["BG"], stages["bg only"]["BG"])
    _same(full["HG1"], stages["no hg2"]["TEST"])
    assert (full["BG"].stage, full["HG1"].stage, full["TEST"].stage) == ("BG", "HG1", "TEST")


def test_the_test_does_not_change_the_imitator_it_checkpoints(stages):
    _same(stages["full"]["HG2"], stages["full"]["TEST"])


def test_each_stage_checkpoint_differs_from_the_last(stages):
    full = stages["full"]
    for a, b in (("BG", "HG1"), ("HG1", "HG2")):
        assert full[a].network.weights().w_in.tobytes() != full[b].network.weights(
        ).w_in.tobytes()
        assert full[a].rng_state != full[b].rng_state


# ------------------------------------------------------------------ seeds
# SeedSequence([seed, i]).generate_state(1)[0], computed once with numpy and pinned: a seed
# drawn any other way (SeedSequence(seed + i) collides: (0, 1) and (1, 0) would be one seed)
PINNED = {(0, 0): 2968811710, (0, 1): 3964924996, (1, 0): 1835504127, (3, 2): 960329833,
          (2, 3): 2108521801, (12345, 9): 3737008276, (5, 1): 3796490668}


@pytest.mark.parametrize("seed, index", sorted(PINNED))
def test_a_replications_seed_is_seedsequence_of_the_run_seed_and_its_index(seed, index):
    assert replication_seed(seed, index) == PINNED[seed, index]
    want = int(np.random.SeedSequence([seed, index]).generate_state(1)[0])
    assert replication_seed(seed, index) == want


def test_no_two_replications_of_nearby_runs_share_a_seed():
    seeds = {replication_seed(s, i) for s in range(20) for i in range(20)}
    assert len(seeds) == 400


def test_the_log_and_the_result_carry_the_replications_seed(stages):
    config = _config(2, 2, 1)
    meta = log_metadata(config, load_lexicon(config), 1)
    assert meta["run"]["replication_seed"] == str(PINNED[5, 1])
    assert meta["run"]["seed"] == "5" and meta["run"]["replication"] == "1"
    assert stages["full"]["BG"].replication_seed == replication_seed(5, 1)
    # the initial weights are the first draws of a generator seeded with it
    first = Network.initial(np.random.default_rng(replication_seed(5, 1)), 26, 8, 8,
                            "modular", 1.0, 2)
    bg = stages["bg only"]
    assert first.weights().w_in.shape == bg["BG"].network.weights().w_in.shape


# ------------------------------------------------------------------ the summary
def _result(index, words, completed=True, error=""):
    """A rep-NNN.json: ``words`` maps a word to (level, final, average, success)."""
    ws = {w: {"level": lv, "final_rms": f, "average_rms": a, "success": s,
              "final_joint_errors": [0.0] * 8} for w, (lv, f, a, s) in words.items()}
    levels = {lv: {k: statistics.fmean(w[k] for w in ws.values() if w["level"] == lv)
                   for k in ("final_rms", "average_rms")}
              for lv in {w["level"] for w in ws.values()}}
    return {"index": index, "seed": index, "completed": completed, "steps": 10,
            "words": ws, "levels": levels, "stopped_at": "" if completed else "TEST epoch 0",
            "error": error, "physics_steps": 0}


WORDS = ["A", "B", "AB"]


def test_the_summary_averages_only_the_replications_that_finished_their_test():
    """Replication 1 stopped in its test after A (its A and its BG mean would pull every
    number); replication 3 failed: the summary is replications 0 and 2's, and says 2."""
    results = [
        _result(0, {"A": ("BG", 0.1, 0.2, True), "B": ("BG", 0.3, 0.4, False),
                    "AB": ("HG1", 0.5, 0.6, False)}),
        _result(1, {"A": ("BG", 9.0, 9.0, False)}, completed=False),
        _result(2, {"A": ("BG", 0.2, 0.3, True), "B": ("BG", 0.5, 0.6, True),
                    "AB": ("HG1", 0.7, 0.8, True)}),
        _result(3, {"A": ("BG", 7.0, 7.0, False), "B": ("BG", 7.0, 7.0, False),
                    "AB": ("HG1", 7.0, 7.0, False)}, error="a NaN weight"),
    ]
    s = runfolder.summary(results, WORDS, asked=4, status="interrupted")
    assert s["replications_completed"] == 2 and s["replications_asked"] == 4
    bg = s["levels"]["BG"]["final_rms"]
    assert bg["mean"] == pytest.approx((0.2 + 0.35) / 2)  # per replication: (0.1+0.3)/2, ...
    assert bg["sd"] == pytest.approx(np.std([0.2, 0.35], ddof=1))
    assert s["levels"]["HG1"]["average_rms"]["mean"] == pytest.approx(0.7)
    assert s["words"]["A"] == {"level": "BG", "final_rms": pytest.approx(0.15),
                               "average_rms": pytest.approx(0.25), "success_rate": 1.0}
    assert s["words"]["B"]["success_rate"] == 0.5
    assert [r["index"] for r in s["replications"]] == [0, 1, 2, 3]
    assert [r["completed"] for r in s["replications"]] == [True, False, True, True]


def test_a_single_replication_has_sd_0_and_none_has_no_levels():
    one = runfolder.summary([_result(0, {"A": ("BG", 0.1, 0.2, True)})], ["A"], asked=1,
                            status="complete")
    assert one["levels"]["BG"]["final_rms"] == {"mean": 0.1, "sd": 0.0}
    assert one["replications_completed"] == 1
    none = runfolder.summary([_result(0, {"A": ("BG", 0.1, 0.2, True)}, completed=False)],
                             ["A"], asked=1, status="interrupted")
    assert none["levels"] == {} and none["words"] == {}
    assert none["replications_completed"] == 0
