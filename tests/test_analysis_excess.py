"""The report's transfer-excess control: a composite word's error against the quadrature sum of
its defining words' errors in the same replication (issue 12, analysis/excess.py).

A synthetic scored frame with known errors, so every predicted value and every verdict is
known beforehand: a wrong prediction (a plain sum, another replication's defining words, the
training stages' errors) or a verdict read the wrong way round would show.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import polars as pl
import pytest

from grounding.analysis import excess
from grounding.core.names import Word
from grounding.logging.schema import STAGE_CODE

WORDS = (Word("A", 0, 0), Word("B", 1, 0), Word("C", 2, 0),
         Word("AB", 3, 1, ("A", "B")), Word("ABC", 4, 2, ("AB", "C")))
META = SimpleNamespace(composite=[w for w in WORDS if w.parts])
# replication -> word -> (final, average) at test
TEST = {0: {"A": (0.03, 0.10), "B": (0.04, 0.20), "C": (0.12, 0.30),
            "AB": (0.06, 0.25), "ABC": (0.20, 0.60)},
        1: {"A": (0.05, 0.10), "B": (0.12, 0.20), "C": (0.09, 0.30),
            "AB": (0.14, 0.30), "ABC": (0.25, 0.70)}}


def scored(test=TEST) -> pl.DataFrame:
    rows = [{"replication": rep, "stage": STAGE_CODE["TEST"], "word_name": w.name,
             "level": w.level, "final": test[rep][w.name][0], "average": test[rep][w.name][1]}
            for rep in test for w in WORDS]
    # a training stage's errors for the same words, which must not enter the prediction
    rows += [dict(r, stage=STAGE_CODE["HG2"], final=9.0, average=9.0) for r in list(rows)]
    return pl.DataFrame(rows)


def test_a_composite_is_predicted_by_its_own_replications_defining_words():
    per_rep = excess.excess_per_replication(scored(), META).sort("replication", "word_name")
    assert per_rep.height == 4
    for r in per_rep.iter_rows(named=True):
        rep, word = r["replication"], next(w for w in WORDS if w.name == r["word_name"])
        for i, m in enumerate(excess.MEASURES):
            want = math.sqrt(sum(TEST[rep][p][i] ** 2 for p in word.parts))
            assert r[f"{m}_predicted"] == pytest.approx(want, abs=1e-12)
            assert r[f"{m}_excess"] == pytest.approx(TEST[rep][word.name][i] - want, abs=1e-12)
        assert r["definition"] == word.definition and r["level"] == word.level
    first = per_rep.filter(word_name="AB", replication=0).row(0, named=True)
    assert first["final_predicted"] == pytest.approx(0.05)  # 3-4-5
    assert first["final_excess"] == pytest.approx(0.01)


def test_the_levels_excess_is_the_mean_over_replications_of_their_words():
    levels = excess.level_excess(excess.excess_per_replication(scored(), META)).sort("level")
    hg1 = levels.row(0, named=True)
    assert hg1["level_name"] == "HG1" and hg1["n_replications"] == 2
    assert hg1["final_excess_mean"] == pytest.approx((0.01 + (0.14 - 0.13)) / 2)


def test_the_verdict_says_supported_only_when_both_excesses_grow_with_the_level():
    levels = excess.level_excess(excess.excess_per_replication(scored(), META))
    text = excess.sentence(levels)
    assert "the final excess grows" in text.lower() and "the average excess grows" in text
    assert "so this run supports" in text
    # ABC's final error no higher than its parts predict: the final excess no longer grows
    flat = {rep: dict(words, ABC=(0.0, words["ABC"][1])) for rep, words in TEST.items()}
    text = excess.sentence(excess.level_excess(excess.excess_per_replication(scored(flat),
                                                                             META)))
    assert "the final excess does not grow" in text.lower()
    assert "so this run does not support" in text


def test_a_composite_whose_parts_went_untested_is_left_out():
    partial = scored().filter(~((pl.col("word_name") == "C") & (pl.col("replication") == 1)))
    per_rep = excess.excess_per_replication(partial, META)
    assert sorted(per_rep.filter(word_name="ABC")["replication"]) == [0]
    assert excess.excess_per_replication(partial.filter(word_name="A"), META).height == 0


def test_one_composite_level_has_no_trend_to_judge():
    one = scored().filter(pl.col("word_name") != "ABC")
    text = excess.sentence(excess.level_excess(excess.excess_per_replication(one, META)))
    assert text == ("Observed minus predicted error, mean over each level's composite words: "
                    "HG1 final +0.010 rad, average +0.051. With one composite level there is no "
                    "trend to judge.")
