"""Categorical perception (analysis/categorical.py) on hidden states placed by hand.

Two words whose states are constant and a distance d apart have no within-word dispersion and
a between-word separation of exactly d.  A word's states spread about its own centroid, not
about the centroid of every word; the between distance is over pairs of different words (the
diagonal's zeros left out); and a dispersion that halves over a stage is a compression of 0.5.
"""

from __future__ import annotations

import math

import numpy as np
import polars as pl
import pytest

from grounding.analysis import categorical

H = [f"h{i}" for i in range(8)]


def _steps(states: dict[tuple, list[list[float]]], replication: int = 0) -> pl.DataFrame:
    """Step rows from (stage, global_epoch, word) -> the hidden vectors of its steps; a test
    action per word is added, which the study must leave out."""
    rows = []
    for (stage, ge, word), hs in states.items():
        for h in hs:
            hidden = [float(x) for x in h] + [0.0] * (8 - len(h))
            rows.append({"replication": replication, "stage": stage, "global_epoch": ge,
                         "word": word, "level": 0, "hidden": hidden})
    for word in {w for _, _, w in states}:
        rows.append({"replication": replication, "stage": 3, "global_epoch": 99, "word": word,
                     "level": 0, "hidden": [50.0] * 8})
    return pl.DataFrame(rows, schema_overrides={"stage": pl.UInt8, "replication": pl.Int16,
                                                "global_epoch": pl.Int32, "word": pl.UInt8,
                                                "level": pl.Int8,
                                                "hidden": pl.Array(pl.Float32, 8)})


def test_two_constant_clusters_a_distance_d_apart_give_within_0_and_between_d():
    d = 3.0  # (0, 0) and (3 cos, 3 sin)
    a, b = [0.0, 0.0], [d * 0.6, d * 0.8]
    words = categorical.word_epochs(_steps({(0, 0, 0): [a] * 5, (0, 0, 1): [b] * 7}))
    assert words.height == 2 and words["within"].to_list() == [0.0, 0.0]
    assert words["n"].to_list() == [5, 7]
    (row,) = categorical.per_epoch(words).iter_rows(named=True)
    assert row["within"] == 0.0
    assert row["between"] == pytest.approx(d, abs=1e-6)
    assert math.isnan(row["ratio"]) and row["n_words"] == 2


def test_a_words_dispersion_is_about_its_own_centroid():
    """Word 0 at (±1, 0) about (0, 0); word 1 at (10, ±2) about (10, 0): within 1 and 2, mean
    1.5 (about the centroid of all four points, (5, 0), it would be about 5.3)."""
    words = categorical.word_epochs(_steps({(0, 0, 0): [[1, 0], [-1, 0]],
                                            (0, 0, 1): [[10, 2], [10, -2]]}))
    assert words["within"].to_list() == pytest.approx([1.0, 2.0])
    assert words.select(H[:2]).rows() == [(0.0, 0.0), (10.0, 0.0)]
    (row,) = categorical.per_epoch(words).iter_rows(named=True)
    assert row["within"] == pytest.approx(1.5)
    assert row["between"] == pytest.approx(10.0)
    assert row["ratio"] == pytest.approx(10.0 / 1.5)


def test_between_is_the_mean_over_pairs_of_different_words():
    """Centroids at 0, 3 and 7 on a line: pairwise 3, 7 and 4, mean 14/3 (with the diagonal
    counted it would be 28/9 or 14/6)."""
    words = categorical.word_epochs(_steps({(0, 0, w): [[x, 0]] for w, x in
                                            enumerate([0.0, 3.0, 7.0])}))
    (row,) = categorical.per_epoch(words).iter_rows(named=True)
    assert row["between"] == pytest.approx(14 / 3)
    assert row["n_words"] == 3


def test_each_epoch_and_replication_is_its_own_set_of_words():
    words = categorical.word_epochs(pl.concat([
        _steps({(0, 0, 0): [[0, 0]], (0, 0, 1): [[1, 0]], (0, 1, 0): [[0, 0]],
                (0, 1, 1): [[0, 2]]}),
        _steps({(0, 0, 0): [[0, 0]], (0, 0, 1): [[0, 5]]}, replication=1)]))
    epochs = categorical.per_epoch(words).sort("replication", "global_epoch")
    assert epochs.select("replication", "global_epoch", "between").rows() == [
        (0, 0, pytest.approx(1.0)), (0, 1, pytest.approx(2.0)), (1, 0, pytest.approx(5.0))]
    assert epochs.schema["replication"] == pl.Int16
    assert epochs.schema["stage"] == pl.UInt8 and epochs.schema["global_epoch"] == pl.Int32


def test_one_word_in_an_epoch_has_no_between_distance():
    words = categorical.word_epochs(_steps({(0, 0, 0): [[1, 0], [-1, 0]]}))
    (row,) = categorical.per_epoch(words).iter_rows(named=True)
    assert row["within"] == 1.0 and math.isnan(row["between"]) and row["n_words"] == 1


def _epochs(values: dict[tuple[int, int, int], tuple[float, float]]) -> pl.DataFrame:
    """per_epoch's frame from (replication, stage, global epoch) -> (within, between)."""
    rows = [{"replication": r, "stage": s, "global_epoch": g, "within": w, "between": b,
             "ratio": b / w if w else float("nan"), "n_words": 2}
            for (r, s, g), (w, b) in values.items()]
    return pl.DataFrame(rows, schema_overrides={"replication": pl.Int16, "stage": pl.UInt8,
                                                "global_epoch": pl.Int32})


def test_a_dispersion_that_halves_gives_compression_one_half():
    """BG epochs 0-2: within 0.4 -> 0.3 -> 0.2 and between 1 -> 3; HG1 epochs 3-4: within
    0.2 -> 0.05 and between 2 -> 1.  Compression = end / start, separation = end / start."""
    epochs = _epochs({(0, 0, 0): (0.4, 1.0), (0, 0, 1): (0.3, 2.0), (0, 0, 2): (0.2, 3.0),
                      (0, 1, 3): (0.2, 2.0), (0, 1, 4): (0.05, 1.0)})
    stages = categorical.stage_table(epochs).sort("stage")
    bg, hg1 = stages.iter_rows(named=True)
    assert bg["stage_name"] == "BG" and hg1["stage_name"] == "HG1"
    assert bg["compression_mean"] == pytest.approx(0.5)
    assert bg["separation_mean"] == pytest.approx(3.0)
    assert (bg["within_mean"], bg["within_end_mean"]) == (pytest.approx(0.4), pytest.approx(0.2))
    assert (bg["between_mean"], bg["between_end_mean"]) == (1.0, 3.0)
    assert (bg["ratio_mean"], bg["ratio_end_mean"]) == (pytest.approx(2.5), pytest.approx(15))
    assert hg1["compression_mean"] == pytest.approx(0.25)
    assert hg1["separation_mean"] == pytest.approx(0.5)
    assert bg["n_replications"] == 1 and bg["compression_sd"] is None


def test_the_stage_change_is_taken_per_replication_then_averaged():
    """Replication 0 halves (0.5), replication 1 quarters (0.25): mean 0.375, sd of the two;
    the ratio of the means (0.3 / 0.6 = 0.5) would be another number."""
    epochs = _epochs({(0, 0, 0): (0.4, 1.0), (0, 0, 1): (0.2, 1.0),
                      (1, 0, 0): (0.8, 1.0), (1, 0, 1): (0.2, 1.0)})
    (bg,) = categorical.stage_table(epochs).iter_rows(named=True)
    assert bg["compression_mean"] == pytest.approx(0.375)
    assert bg["compression_sd"] == pytest.approx(np.std([0.5, 0.25], ddof=1))
    assert bg["n_replications"] == 2


def test_a_stage_cut_short_in_one_replication_ends_at_its_own_last_epoch():
    """A killed replication's HG1 stops at epoch 3: its end is epoch 3, not missing."""
    epochs = _epochs({(0, 1, 2): (0.4, 1.0), (0, 1, 3): (0.2, 1.0), (0, 1, 4): (0.1, 1.0),
                      (1, 1, 2): (0.4, 1.0), (1, 1, 3): (0.2, 1.0)})
    (hg1,) = categorical.stage_table(epochs).iter_rows(named=True)
    assert hg1["compression_mean"] == pytest.approx((0.25 + 0.5) / 2)


def test_epoch_table_spreads_each_epoch_over_replications_leaving_nan_out():
    epochs = _epochs({(0, 0, 0): (0.2, 1.0), (1, 0, 0): (0.4, 2.0), (0, 0, 1): (0.0, 1.0),
                      (1, 0, 1): (0.5, 3.0)})
    table = categorical.epoch_table(epochs).sort("global_epoch")
    first, second = table.iter_rows(named=True)
    assert first["within_mean"] == pytest.approx(0.3) and first["between_mean"] == 1.5
    assert first["ratio_mean"] == pytest.approx(5.0)
    assert second["ratio_mean"] == pytest.approx(6.0)  # replication 0's NaN left out
    assert second["n_replications"] == 2


def test_one_word_in_an_epoch_gives_no_warning():
    import warnings

    words = categorical.word_epochs(_steps({(0, 0, 0): [[1, 0], [-1, 0]]}))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's "Mean of empty slice" would be an error here
        (row,) = categorical.per_epoch(words).iter_rows(named=True)
    assert math.isnan(row["between"])


def test_a_ratio_is_taken_for_any_dispersion_above_zero():
    """Spreads 0.5 about centroids 2 apart: ratio 4."""
    words = categorical.word_epochs(_steps({(0, 0, 0): [[0.5, 0], [-0.5, 0]],
                                            (0, 0, 1): [[2.5, 0], [1.5, 0]]}))
    (row,) = categorical.per_epoch(words).iter_rows(named=True)
    assert (row["within"], row["between"], row["ratio"]) == (0.5, 2.0, 4.0)


def test_each_replication_starts_a_stage_at_its_own_first_epoch():
    """Replication 1's HG1 has no epoch 2 (say its log holds none of it): its start is 3."""
    epochs = _epochs({(0, 1, 2): (0.4, 1.0), (0, 1, 3): (0.2, 1.0),
                      (1, 1, 3): (0.8, 1.0), (1, 1, 4): (0.2, 1.0)})
    (hg1,) = categorical.stage_table(epochs).iter_rows(named=True)
    assert hg1["compression_mean"] == pytest.approx((0.5 + 0.25) / 2)
    assert hg1["within_mean"] == pytest.approx((0.4 + 0.8) / 2)
