"""The recurrent network's trajectory studies (analysis/trajectories.py) on hidden states
set by hand: the projection's variance, and each described word's nearest part per step."""

import numpy as np
import polars as pl

from grounding.analysis import trajectories
from grounding.analysis.meta import RunMeta
from grounding.core.body import OutputMap
from grounding.core.names import Word

WORDS = (Word("A", 0, 0), Word("B", 1, 0), Word("AB", 2, 1, ("A", "B")),
         Word("A_THEN_B", 3, 1, ("A", "B"), True))
N = 10


def _meta() -> RunMeta:
    return RunMeta({}, "", "", WORDS, {"BG": 1, "HG1": 1, "HG2": 0, "TEST": 1}, N,
                   "merge", "recurrent", 2, 8, 0.1, {}, OutputMap.from_metadata({}))


def _states() -> pl.DataFrame:
    """A's trajectory runs along unit 0, B's along unit 1; AB sits near B at every step;
    A_THEN_B follows A's trajectory for N steps, then B's (but for its last step, near A)."""
    t = np.linspace(0, 1, N)
    a = np.zeros((N, 8))
    a[:, 0] = t
    b = np.zeros((N, 8))
    b[:, 1] = 1 + t
    ab = b + 0.01
    seq = np.concatenate([a + 0.01, b - 0.01])
    seq[-1] = a[-1]
    rows = []
    for word, h in zip(WORDS, (a, b, ab, seq), strict=True):
        rows += [{"replication": 0, "word": word.unit, "word_name": word.name,
                  "trial_step": i, "hidden": list(map(float, row))} for i, row in enumerate(h)]
    return pl.DataFrame(rows, schema_overrides={"hidden": pl.Array(pl.Float32, 8)})


def test_each_step_of_a_described_word_finds_its_nearest_part():
    nearest = trajectories.nearest_parts(_states(), _meta())
    ab = nearest.filter(pl.col("word_name") == "AB")
    assert ab["nearest"].to_list() == [2] * N
    seq = nearest.filter(pl.col("word_name") == "A_THEN_B")
    assert seq["nearest"].to_list() == [1] * N + [2] * (N - 1) + [1]
    np.testing.assert_allclose(seq["distance_1"][:N], 0.01 * np.sqrt(8), rtol=1e-5)
    table = trajectories.order_table(nearest, _meta())
    rows = {r["word_name"]: r for r in table.iter_rows(named=True)}
    assert rows["A_THEN_B"]["in_order"] == (2 * N - 1) / (2 * N)
    assert rows["A_THEN_B"]["near_1"] == (N + 1) / (2 * N)
    assert rows["AB"]["in_order"] is None and rows["AB"]["near_1"] == 0


def test_the_projection_keeps_the_plane_of_most_variance():
    points, explained = trajectories.projected(_states())
    assert points.height == 5 * N and {"pc1", "pc2"} <= set(points.columns)
    assert explained["explained"][0] > 0.99  # the states lie in units 0 and 1
