"""The PCA study (analysis/projection.py) on states whose principal components are known.

Points on a line far from the origin have all their variance on one axis: PC1 explains all of
it only if the PCA is centred (an uncentred one spends its first axis on the offset).  Word
clusters placed on that line have their within- and between-word distances in the plane
known from the positions alone.
"""

from __future__ import annotations

import math

import numpy as np
import polars as pl
import pytest

from grounding.analysis import projection

H = [f"h{i}" for i in range(8)]
OFFSET = np.full(8, 3.0)  # far from the origin, against a spread of 2 along the line
DIRECTION = np.array([1.0, 2.0, 0.0, -2.0, 0.0, 0.0, 0.0, 0.0]) / 3.0  # a unit vector


def _on_line(positions: dict[tuple[str, int], list[float]], replication: int = 0):
    """States at ``OFFSET + t * DIRECTION`` for each (when, word) -> list of t."""
    rows = []
    for (when, word), ts in positions.items():
        for t in ts:
            rows.append({"replication": replication, "when": when, "word": word,
                         **dict(zip(H, OFFSET + t * DIRECTION, strict=True))})
    return pl.DataFrame(rows, schema_overrides={"replication": pl.Int16, "word": pl.UInt8})


LINE = {("early", 0): [-1.0, -0.8], ("early", 1): [0.8, 1.0],
        ("late", 0): [-0.5, -0.3], ("late", 1): [0.3, 0.5]}


def test_pca_of_points_on_an_offset_line_has_pc1_one():
    states = _on_line(LINE)
    points, numbers = projection.fit(states)
    assert numbers["explained_pc1"] == pytest.approx(1.0, abs=1e-12)
    assert numbers["explained_pc2"] == pytest.approx(0.0, abs=1e-12)
    # the coordinates are the positions along the line about their mean (0 here), up to sign
    t = np.concatenate([v for v in LINE.values()])
    pc1 = points["pc1"].to_numpy()
    assert np.allclose(np.abs(pc1), np.abs(t - t.mean()), atol=1e-12)
    assert np.allclose(pc1 * np.sign(pc1[0]) * np.sign(t[0]), t, atol=1e-12)
    assert np.allclose(points["pc2"].to_numpy(), 0.0, atol=1e-12)
    assert numbers["replication"] == 0


def test_separation_in_the_plane_of_clusters_on_a_line_is_their_spacing_over_their_spread():
    """early: clusters at -0.9 and 0.9, each point 0.1 from its centroid -> within 0.1,
    between 1.8, ratio 18; late: centroids at -0.4 and 0.4 -> between 0.8, ratio 8."""
    _, n = projection.fit(_on_line(LINE))
    assert n["within_early"] == pytest.approx(0.1, abs=1e-12)
    assert n["between_early"] == pytest.approx(1.8, abs=1e-12)
    assert n["ratio_early"] == pytest.approx(18.0, rel=1e-9)
    assert n["within_late"] == pytest.approx(0.1, abs=1e-12)
    assert n["between_late"] == pytest.approx(0.8, abs=1e-12)
    assert n["ratio_late"] == pytest.approx(8.0, rel=1e-9)


def test_three_clusters_give_the_mean_of_their_three_pairwise_distances():
    """Centroids at -1, 0 and 2 along the line: pairwise 1, 3 and 2, mean 2 (the diagonal's
    zeros left out); each point 0.5 from its centroid."""
    positions = {("early", 0): [-1.5, -0.5], ("early", 1): [-0.5, 0.5],
                 ("early", 2): [1.5, 2.5], ("late", 0): [0.0, 1.0], ("late", 1): [2.0, 3.0]}
    _, n = projection.fit(_on_line(positions))
    assert n["within_early"] == pytest.approx(0.5, abs=1e-12)
    assert n["between_early"] == pytest.approx(2.0, abs=1e-12)
    assert n["between_late"] == pytest.approx(2.0, abs=1e-12)


def test_a_word_cluster_without_spread_has_no_ratio():
    positions = dict(LINE) | {("late", 0): [-0.4, -0.4], ("late", 1): [0.4, 0.4]}
    _, n = projection.fit(_on_line(positions))
    assert n["within_late"] == 0.0 and n["between_late"] == pytest.approx(0.8)
    assert np.isnan(n["ratio_late"])


def test_one_word_alone_has_no_between_distance():
    positions = {("early", 0): [0.0, 1.0], ("late", 0): [2.0, 4.0]}
    _, n = projection.fit(_on_line(positions))
    assert n["within_early"] == pytest.approx(0.5) and n["within_late"] == pytest.approx(1.0)
    assert np.isnan(n["between_early"]) and np.isnan(n["between_late"])


def test_the_second_component_carries_what_the_first_leaves():
    """Points at (±2, 0) and (0, ±1) in a plane far from the origin: variances 2 and 0.5 of
    a total 2.5 (a sum of squares 8 and 2 of 10): PC1 0.8, PC2 0.2."""
    e1, e2 = np.eye(8)[0], np.eye(8)[3]
    xs = [2 * e1, -2 * e1, e2, -e2]
    rows = [{"replication": 1, "when": when, "word": w,
             **dict(zip(H, OFFSET + x, strict=True))}
            for when in ("early", "late") for w, x in enumerate(xs)]
    points, n = projection.fit(pl.DataFrame(rows))
    assert n["explained_pc1"] == pytest.approx(0.8, abs=1e-12)
    assert n["explained_pc2"] == pytest.approx(0.2, abs=1e-12)
    assert n["replication"] == 1
    assert sorted(np.round(np.abs(points["pc1"].to_numpy()), 12)) == [0, 0, 0, 0, 2, 2, 2, 2]


def test_the_table_is_the_mean_and_sd_over_replications():
    numbers = [{"replication": 0, "explained_pc1": 0.6, "ratio_early": 2.0},
               {"replication": 1, "explained_pc1": 0.8, "ratio_early": float("nan")}]
    table = projection.table(numbers)
    assert table.height == 1 and "all" not in table.columns
    r = table.row(0, named=True)
    assert r["explained_pc1_mean"] == pytest.approx(0.7)
    assert r["explained_pc1_sd"] == pytest.approx(np.std([0.6, 0.8], ddof=1))
    # a NaN (no spread in one replication) is left out, not averaged in
    assert r["ratio_early_mean"] == 2.0 and r["ratio_early_sd"] is None
    assert r["n_replications"] == 2


def _training_steps(words: dict[int, list[int]], n: int = 100) -> pl.DataFrame:
    """Training steps: for each word code, ``n`` steps in each of its global epochs (its hidden
    unit 0 is the epoch, unit 1 the step within it), one test action that must be ignored."""
    rows = []
    for word, epochs in words.items():
        for ge in epochs:
            for k in range(n):
                rows.append({"replication": 0, "stage": min(ge // 2, 2), "global_epoch": ge,
                             "word": word, "word_name": f"W{word}", "level": word,
                             "hidden": [float(ge), float(k)] + [0.0] * 6})
        rows.append({"replication": 0, "stage": 3, "global_epoch": 99, "word": word,
                     "word_name": f"W{word}", "level": word, "hidden": [99.0] * 8})
    return pl.DataFrame(rows, schema_overrides={"hidden": pl.Array(pl.Float32, 8),
                                                "stage": pl.UInt8})


def test_early_and_late_are_each_words_first_and_last_training_epoch_thinned():
    """A basic word trained in epochs 0-5, a word first heard in epoch 2, a word never
    rehearsed after epoch 3: early = the first epoch, late = the last, never the test; 100
    states an epoch thinned to every third (ceil(100 / 40)), 34 of them from step 0."""
    states = projection.early_late(_training_steps({0: [0, 1, 2, 3, 4, 5], 1: [2, 3, 4, 5],
                                                    2: [0, 1, 2, 3]}))
    assert (states["h0"] != 99).all()
    got = {(r["word"], r["when"]): r["h0"] for r in
           states.unique(["word", "when"]).iter_rows(named=True)}
    assert got == {(0, "early"): 0, (0, "late"): 5, (1, "early"): 2, (1, "late"): 5,
                   (2, "early"): 0, (2, "late"): 3}
    one = states.filter(pl.col("word") == 0, pl.col("when") == "early")
    assert one["h1"].to_list() == list(range(0, 100, 3))
    assert set(states.columns) >= {"replication", "word_name", "level", *H}


def test_a_word_with_fewer_states_than_the_cap_keeps_them_all():
    states = projection.early_late(_training_steps({0: [0, 1]}, n=40))
    assert states.filter(pl.col("when") == "late")["h1"].to_list() == list(range(40))
    states = projection.early_late(_training_steps({0: [0, 1]}, n=41))
    assert states.filter(pl.col("when") == "late")["h1"].to_list() == list(range(0, 41, 2))


def test_one_word_alone_gives_no_warning():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's "Mean of empty slice" would be an error here
        _, n = projection.fit(_on_line({("early", 0): [0.0, 1.0], ("late", 0): [2.0, 4.0]}))
    assert np.isnan(n["between_early"])


def test_the_separation_is_measured_in_the_plane_not_along_a_third_axis():
    """Spreads 4, 2 and 1 along three axes (variances 16 : 4 : 1 of four points each): the
    plane is the first two; word 0's points differ only along the third, so in the plane
    they coincide (within 0), and the centroids are 2 apart along the second."""
    e = np.eye(8)
    xs = {("early", 0): [e[0] * 4 + e[2], e[0] * 4 - e[2]],
          ("early", 1): [-e[0] * 4 + 2 * e[1], -e[0] * 4 + 2 * e[1]],
          ("late", 0): [e[0] * 4 + e[2], e[0] * 4 - e[2]],
          ("late", 1): [-e[0] * 4 - 2 * e[1], -e[0] * 4 - 2 * e[1]]}
    rows = [{"replication": 0, "when": when, "word": w, **dict(zip(H, OFFSET + x, strict=True))}
            for (when, w), points in xs.items() for x in points]
    _, n = projection.fit(pl.DataFrame(rows))
    assert n["explained_pc1"] == pytest.approx(128 / 148) and n["explained_pc2"] == (
        pytest.approx(16 / 148))
    assert n["within_early"] == pytest.approx(0.0, abs=1e-12)
    assert n["between_early"] == pytest.approx(math.hypot(8, 2))


def test_a_small_spread_is_explained_in_proportion():
    """(±0.2, 0), (0, ±0.1): sums of squares 0.08 and 0.02 of 0.1, whatever their scale."""
    e1, e2 = np.eye(8)[0], np.eye(8)[3]
    rows = [{"replication": 0, "when": when, "word": w, **dict(zip(H, OFFSET + x, strict=True))}
            for when in ("early", "late")
            for w, x in enumerate([0.2 * e1, -0.2 * e1, 0.1 * e2, -0.1 * e2])]
    _, n = projection.fit(pl.DataFrame(rows))
    assert n["explained_pc1"] == pytest.approx(0.8, abs=1e-12)
    assert n["explained_pc2"] == pytest.approx(0.2, abs=1e-12)


def test_the_table_has_a_column_set_per_measure_and_none_for_the_replication():
    table = projection.table([{"replication": 4, "explained_pc1": 0.5}])
    assert table.columns == ["explained_pc1_mean", "explained_pc1_sd", "explained_pc1_min",
                             "explained_pc1_max", "n_replications"]
