"""The curriculum as plain functions: what each stage teaches, at which rate, in how many steps.

Written for the mutation run (bench/mutation.py, docs/TESTING.md): tests/test_science.py reads
the same rules off a learning run's log, seconds later; these pin them in milliseconds, so a
mutant of learner/curriculum.py is killed before any run starts, and the rules that a run
never reaches (a stage of 0 epochs, rehearsal off, the TEST checkpoint of `grounding talk`)
are pinned too.
"""

from collections import Counter
from dataclasses import replace

import numpy as np
import pytest

from grounding.config.experiment import CurriculumConfig, load_config
from grounding.core.config import ConfigError
from grounding.learner import curriculum as cur
from grounding.learner.lexicon import Lexicon

TINY = Lexicon.load("tiny")
PAPER = Lexicon.load(None)
BASIC = {"CLOSE_LEFT_ARM", "CLOSE_RIGHT_ARM", "MOVE_FORWARD"}
CFG = CurriculumConfig(steps_per_action=10, bg_epochs=2, hg1_epochs=3, hg2_epochs=4,
                       transfer="merge")


def test_stage_words_in_lexicon_order():
    order = TINY.by_unit()
    assert cur.stage_words("BG", TINY, CFG) == [w for w in order if w in BASIC]
    assert cur.stage_words("HG1", TINY, CFG) == [w for w in order if w != "CARRY"]
    assert cur.stage_words("HG2", TINY, CFG) == order
    assert cur.stage_words("TEST", TINY, CFG) == order
    assert cur.stage_words("HG2", TINY, replace(CFG, rehearse_in_hg2=False)) == ["CARRY"]


def test_the_papers_lexicon_gives_its_13_hg1_trials_and_every_word_in_hg2():
    cfg = CurriculumConfig()
    assert len(cur.stage_words("BG", PAPER, cfg)) == 8
    assert len(cur.stage_words("HG1", PAPER, cfg)) == 13
    assert len(cur.stage_words("HG2", PAPER, cfg)) == len(PAPER.words)


def test_epochs_per_stage_in_order():
    assert list(cur.epochs(CFG).items()) == [("BG", 2), ("HG1", 3), ("HG2", 4), ("TEST", 1)]


def test_every_trial_of_a_replication_in_order():
    rng = np.random.default_rng(0)
    trials = list(cur.trials(TINY, CFG, rng))
    stages = Counter(t.stage for t in trials)
    assert stages == {"BG": 2 * 3, "HG1": 3 * 4, "HG2": 4 * 5, "TEST": 5}
    assert [t.stage for t in trials] == sorted((t.stage for t in trials),
                                               key=["BG", "HG1", "HG2", "TEST"].index)
    for t in trials:
        basic = t.word in BASIC
        expect = "test" if t.stage == "TEST" else "imitate" if basic else "transfer"
        assert t.kind == expect, t
    for stage, n in cur.epochs(CFG).items():
        rows = [t for t in trials if t.stage == stage]
        assert sorted({t.epoch for t in rows}) == list(range(n))
        for e in range(n):
            assert [t.index for t in rows if t.epoch == e] == list(
                range(len(cur.stage_words(stage, TINY, CFG))))
    test = [t.word for t in trials if t.stage == "TEST"]
    assert test == TINY.by_unit()  # the test runs in lexicon order, unshuffled


def test_shuffling_draws_one_permutation_per_epoch_from_the_generator():
    words = cur.stage_words("HG2", TINY, CFG)
    rng, twin = np.random.default_rng(5), np.random.default_rng(5)
    for epoch in range(4):
        got = [t.word for t in cur.epoch_trials("HG2", epoch, words, TINY, CFG, rng)]
        assert got == [words[i] for i in twin.permutation(len(words))]
    fixed = replace(CFG, shuffle_trials=False)
    rng = np.random.default_rng(5)
    assert [t.word for t in cur.epoch_trials("HG2", 0, words, TINY, fixed, rng)] == words
    assert rng.random() == np.random.default_rng(5).random()  # nothing drawn


def test_learning_rate_per_stage_and_kind():
    cfg = CurriculumConfig(bg_learning_rate=0.5, hg_learning_rate=0.25,
                           hg_rehearsal_learning_rate=0.125)
    rate = {(t.stage, t.kind): cur.learning_rate(t, cfg)
            for t in cur.trials(TINY, replace(cfg, bg_epochs=1, hg1_epochs=1, hg2_epochs=1),
                                np.random.default_rng(0))}
    assert rate == {("BG", "imitate"): 0.5, ("HG1", "imitate"): 0.125,
                    ("HG1", "transfer"): 0.25, ("HG2", "imitate"): 0.125,
                    ("HG2", "transfer"): 0.25, ("TEST", "test"): 0.0}


def test_steps_of_each_kind_of_trial():
    merge, seq = CFG, replace(CFG, transfer="sequential")
    grab = cur.Trial("HG1", 0, 0, "GRAB", "transfer")
    assert cur.steps_of(grab, TINY, merge) == 10 * 3  # two recalls + one cycle
    assert cur.steps_of(grab, TINY, seq) == 10 * 4  # two recalls + two cycles
    assert cur.steps_of(cur.Trial("BG", 0, 0, "MOVE_FORWARD", "imitate"), TINY, seq) == 10
    assert cur.steps_of(cur.Trial("TEST", 0, 0, "GRAB", "test"), TINY, seq) == 10


def test_steps_through_each_stage_counts_every_trial_of_the_stages_up_to_it():
    bg = 2 * 3 * 10
    hg1 = 3 * (3 * 10 + 30)
    hg2 = 4 * (3 * 10 + 30 + 30)
    test = 5 * 10
    assert cur.steps_through("BG", TINY, CFG) == bg
    assert cur.steps_through("HG1", TINY, CFG) == bg + hg1
    assert cur.steps_through("HG2", TINY, CFG) == bg + hg1 + hg2
    assert cur.total_steps(TINY, CFG) == bg + hg1 + hg2 + test
    rng = np.random.default_rng(1)
    assert sum(cur.steps_of(t, TINY, CFG) for t in cur.trials(TINY, CFG, rng)) == \
        cur.total_steps(TINY, CFG)


def test_taught_through_a_stage_is_the_words_of_the_stages_that_ran():
    assert cur.taught_through("BG", TINY, CFG) == BASIC
    assert cur.taught_through("HG1", TINY, CFG) == BASIC | {"GRAB"}
    assert cur.taught_through("HG2", TINY, CFG) == set(TINY.words)
    assert cur.taught_through("TEST", TINY, CFG) == set(TINY.words)
    one = replace(CFG, bg_epochs=1, hg1_epochs=1)
    assert cur.taught_through("HG1", TINY, one) == BASIC | {"GRAB"}
    no_hg1 = replace(CFG, hg1_epochs=0)
    assert cur.taught_through("HG1", TINY, no_hg1) == BASIC
    assert cur.taught_through("HG2", TINY, no_hg1) == set(TINY.words)
    assert cur.taught_through("HG2", TINY, replace(CFG, rehearse_in_hg2=False)) == \
        set(TINY.words)


def test_a_lexicon_the_curriculum_cannot_teach_is_refused():
    deep = Lexicon.load("tiny")
    deep.define(deep.parse("HAUL [is] CARRY [and] GRAB"))
    with pytest.raises(ConfigError, match="HAUL"):
        cur.check_lexicon(deep)
    with pytest.raises(ConfigError):
        list(cur.trials(deep, CFG, np.random.default_rng(0)))
    cur.check_lexicon(TINY)


def test_load_lexicon_checks_the_networks_input_units():
    config = load_config(preset="learning")
    assert set(cur.load_lexicon(config).words) == set(TINY.words)
    with pytest.raises(ConfigError, match="input units"):
        cur.load_lexicon(load_config(preset="learning", overrides={"network": {
            "input_units": 30}}))


def test_a_lexicon_of_basic_words_alone_can_be_taught():
    basic = Lexicon.from_toml('input_units = 26\nbasic = ["CLOSE_LEFT_ARM"]\n', "basic")
    cur.check_lexicon(basic)
    assert [t.kind for t in cur.trials(basic, CFG, np.random.default_rng(0))] == \
        ["imitate"] * (2 + 3 + 4) + ["test"]  # HG1 and HG2 rehearse it


def test_a_lexicon_without_basic_words_is_refused():
    empty = Lexicon.from_toml("input_units = 26\n", "empty")
    with pytest.raises(ConfigError, match="no basic words"):
        cur.check_lexicon(empty)


def test_a_curriculum_fits_the_logs_step_counter_to_its_last_step(monkeypatch):
    """load_lexicon refuses a curriculum of more control steps than /step's uint32 counter
    holds, and takes one of exactly that many."""
    assert cur.MAX_STEPS == np.iinfo(np.uint32).max
    config = load_config(preset="smoke")
    steps = cur.total_steps(cur.load_lexicon(config), config.curriculum)
    monkeypatch.setattr(cur, "MAX_STEPS", steps)
    assert cur.load_lexicon(config).input_units == config.network.input_units
    monkeypatch.setattr(cur, "MAX_STEPS", steps - 1)
    with pytest.raises(ConfigError, match=rf"^the curriculum makes {steps:,} control steps a "
                                          rf"replication, more than the log's step counter "
                                          rf"holds \({steps - 1:,}, a uint32\)"):
        cur.load_lexicon(config)
