"""Module activity by level (analysis/modules.py) on outputs and hidden codes set by hand.

A basic arm word drives one module, GRAB (two arm words) two, CARRY (GRAB and a wheel word)
three: the number of modules a word uses is a count, 1, 2 and 3 here, not a share of the four.
"""

from __future__ import annotations

import polars as pl
import pytest
from known_support import known_meta, states

from grounding.analysis import modules
from grounding.analysis.signature import DRIVEN

META = known_meta()
OUT = {"CLOSE_LEFT_ARM": [.8, .6, 0, 0, 0, 0, 0, 0],
       "CLOSE_RIGHT_ARM": [0, 0, -.8, -.6, 0, 0, 0, 0],
       "MOVE_FORWARD": [0, 0, 0, 0, 0, 0, .4, .4],
       "GRAB": [.8, .6, -.8, -.6, 0, 0, 0, 0],
       "CARRY": [.8, .6, -.8, -.6, 0, 0, .4, .4]}
HID = {w: [0.5 * (i % 2 * 2 - 1) for i in range(8)] for w in OUT}  # |h| = 0.5 everywhere


def _frame(out=OUT, reps=(0,)):
    return states({(r, w): (HID[w], out[w]) for r in reps for w in out})


def test_activity_and_drive_are_the_mean_absolute_values_on_each_modules_units():
    words = modules.per_word(_frame(), META)
    assert words.height == 5 * 4
    row = words.filter(pl.col("word_name") == "CLOSE_RIGHT_ARM").sort("module")
    assert row["module"].cast(pl.String).to_list() == ["left arm", "right arm", "lifts",
                                                       "wheels"]
    assert row["drive"].to_list() == pytest.approx([0.0, 0.7, 0.0, 0.0])
    assert row["activity"].to_list() == pytest.approx([0.5] * 4)
    assert row["used"].to_list() == [False, True, False, False]


def test_the_number_of_modules_a_word_uses_is_a_count():
    used = modules.modules_used(modules.per_word(_frame(), META)).sort("level")
    assert used["level_name"].to_list() == ["BG", "HG1", "HG2"]
    assert used["n_used_mean"].to_list() == pytest.approx([1.0, 2.0, 3.0])
    assert used["n_used_sd"].to_list() == [None, None, None]  # a single replication
    assert used["n_replications"].to_list() == [1, 1, 1]


def test_the_count_is_averaged_over_a_levels_words_then_over_replications():
    """Replication 1: MOVE_FORWARD at rest (0 modules) and CARRY without its wheels (2):
    BG 2/3 there against 1 in replication 0, HG2 2 against 3."""
    quiet = dict(OUT) | {"MOVE_FORWARD": [0.0] * 8, "CARRY": OUT["GRAB"]}
    frame = pl.concat([_frame(), _frame(quiet, reps=(1,))])
    used = modules.modules_used(modules.per_word(frame, META)).sort("level")
    bg, hg1, hg2 = used.iter_rows(named=True)
    assert bg["n_used_mean"] == pytest.approx((1 + 2 / 3) / 2)
    assert bg["n_used_min"] == pytest.approx(2 / 3) and bg["n_used_max"] == 1.0
    assert hg1["n_used_mean"] == 2.0 and hg1["n_used_sd"] == 0.0
    assert hg2["n_used_mean"] == pytest.approx(2.5)
    assert bg["n_replications"] == 2


def test_a_module_is_used_from_the_drive_threshold_on():
    at = [DRIVEN, DRIVEN, 0, 0, 0, 0, 0, 0]
    below = [DRIVEN, DRIVEN * 0.98, 0, 0, 0, 0, 0, 0]
    frame = _frame(out=dict(OUT) | {"CLOSE_LEFT_ARM": at, "CLOSE_RIGHT_ARM": below})
    words = modules.per_word(frame, META).filter(pl.col("module") == "left arm")
    used = dict(zip(words["word_name"].cast(pl.String), words["used"], strict=True))
    assert used["CLOSE_LEFT_ARM"] and not used["CLOSE_RIGHT_ARM"]


def test_the_level_table_gives_the_share_of_a_levels_words_using_each_module():
    """BG: each arm module is used by one of the three basic words (1/3), wheels by one;
    HG2's CARRY uses the wheels; the drive is the mean over the level's words."""
    table = modules.level_table(modules.per_word(_frame(), META))

    def cell(level, module):
        return table.filter(pl.col("level") == level, pl.col("module") == module).row(
            0, named=True)

    assert cell(0, "left arm")["used_mean"] == pytest.approx(1 / 3)
    assert cell(0, "left arm")["drive_mean"] == pytest.approx(0.7 / 3)
    assert cell(0, "wheels")["drive_mean"] == pytest.approx(0.4 / 3)
    assert cell(0, "lifts")["used_mean"] == 0.0
    assert cell(1, "right arm")["used_mean"] == 1.0 and cell(1, "wheels")["used_mean"] == 0.0
    assert cell(2, "wheels")["used_mean"] == 1.0 and cell(2, "wheels")["drive_mean"] == 0.4
    assert cell(2, "left arm")["activity_mean"] == pytest.approx(0.5)
    assert cell(1, "left arm")["level_name"] == "HG1"
    assert table.height == 3 * 4


def test_the_level_table_spreads_over_replications_after_averaging_each():
    quiet = dict(OUT) | {"MOVE_FORWARD": [0.0] * 8}
    table = modules.level_table(modules.per_word(pl.concat([_frame(), _frame(quiet, (1,))]),
                                                 META))
    wheels = table.filter(pl.col("level") == 0, pl.col("module") == "wheels").row(0, named=True)
    assert wheels["used_mean"] == pytest.approx(1 / 6)  # 1/3 and 0
    assert wheels["drive_mean"] == pytest.approx(0.4 / 6)
    assert wheels["n_replications"] == 2
