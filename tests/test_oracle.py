"""The analysis against independent implementations of the same quantities, on random
constructed data (on the learning fixture's real log: tests/test_oracle_learned.py).

- PCA and its explained variance: scikit-learn's ``PCA`` (a test dependency, the ``dev`` extra);
- distances (within a word's states, between word centroids): scipy's ``cdist`` and ``pdist``;
- the spread over replications and the alignment of relabelled units: numpy and the standard
  library, written the obvious way.

Agreement is to a tolerance: the analysis sums in another order than the oracles do.
"""

from __future__ import annotations

import statistics

import numpy as np
import polars as pl
import pytest
from known_support import H, Plan, known_meta, states
from oracle_support import same_up_to_sign, sklearn_pca
from scipy.spatial.distance import cdist, pdist

from grounding.analysis import hidden, projection, stats


# ------------------------------------------------------------------ PCA
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pca_explained_variance_agrees_with_sklearn_on_random_offset_states(seed):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(60, 8)) @ rng.normal(size=(8, 8)) + rng.uniform(-5, 5, 8)
    frame = pl.DataFrame({"replication": [seed] * 60, "word": rng.integers(0, 4, 60),
                          "when": ["early", "late"] * 30, **dict(zip(H, x.T, strict=True))})
    points, numbers = projection.fit(frame)
    ratio, coords = sklearn_pca(x)
    assert (numbers["explained_pc1"], numbers["explained_pc2"]) == pytest.approx(
        tuple(ratio), abs=1e-12)
    same_up_to_sign(points.select("pc1", "pc2").to_numpy(), coords, atol=1e-9)
    # and the separation in the plane, by scipy's distances on sklearn's coordinates
    for when in ("early", "late"):
        sel = frame["when"].to_numpy() == when
        xy, words = coords[sel], frame["word"].to_numpy()[sel]
        cents = np.array([xy[words == w].mean(0) for w in np.unique(words)])
        within = np.mean([cdist(xy[words == w], c[None]).mean()
                          for w, c in zip(np.unique(words), cents, strict=True)])
        assert numbers[f"within_{when}"] == pytest.approx(within, rel=1e-9)
        assert numbers[f"between_{when}"] == pytest.approx(pdist(cents).mean(), rel=1e-9)


# ------------------------------------------------------------------ categorical distances
def test_categorical_distances_agree_with_scipy_on_random_states():
    from grounding.analysis import categorical

    rng = np.random.default_rng(6)
    rows = [{"replication": 0, "stage": 0, "global_epoch": ge, "word": w, "level": 0,
             "hidden": list(rng.normal(w, 0.3, 8))}
            for ge in range(3) for w in range(4) for _ in range(5)]
    steps = pl.DataFrame(rows, schema_overrides={"stage": pl.UInt8, "replication": pl.Int16,
                                                 "global_epoch": pl.Int32, "word": pl.UInt8,
                                                 "level": pl.Int8,
                                                 "hidden": pl.Array(pl.Float32, 8)})
    epochs = categorical.per_epoch(categorical.word_epochs(steps)).sort("global_epoch")
    for r in epochs.iter_rows(named=True):
        at = steps.filter(pl.col("global_epoch") == r["global_epoch"])
        cents, withins = [], []
        for w in range(4):
            hs = np.array(at.filter(pl.col("word") == w)["hidden"].to_list(), np.float64)
            cents.append(hs.mean(0))
            withins.append(cdist(hs, hs.mean(0)[None]).mean())
        assert r["within"] == pytest.approx(np.mean(withins), rel=1e-9)
        assert r["between"] == pytest.approx(pdist(np.array(cents)).mean(), rel=1e-9)


# ------------------------------------------------------------------ statistics
def test_the_spread_over_replications_agrees_with_the_standard_library():
    rng = np.random.default_rng(4)
    frame = pl.DataFrame({"replication": np.repeat(np.arange(7), 3),
                          "key": np.tile(["a", "b", "c"], 7), "v": rng.normal(size=21)})
    out = stats.spread(frame, ["key"], ["v"])
    for r in out.iter_rows(named=True):
        values = frame.filter(pl.col("key") == r["key"])["v"].to_list()
        assert r["v_mean"] == pytest.approx(statistics.fmean(values), abs=1e-15)
        assert r["v_sd"] == pytest.approx(statistics.stdev(values), rel=1e-12)
        assert (r["v_min"], r["v_max"]) == (min(values), max(values))
        assert r["n_replications"] == 7


def test_hidden_alignment_and_raw_sd_agree_with_numpy_on_random_relabelled_replications():
    """Five replications of random codes, each relabelled by a random swap and sign flips per
    module plus a little noise: aligned, each cell's sd over replications is the noise's
    (numpy's std of the noise, since the relabelling is undone exactly)."""
    rng = np.random.default_rng(9)
    words = list(Plan().words)
    base = {w: rng.uniform(-0.9, 0.9, 8) for w in words}
    noise = {(r, w): rng.normal(0, 0.01, 8) for r in range(5) for w in words}
    rows = {}
    for r in range(5):
        perm = np.arange(8)
        signs = np.ones(8)
        if r:
            for m in range(4):
                if rng.random() < 0.5:
                    perm[[2 * m, 2 * m + 1]] = perm[[2 * m + 1, 2 * m]]
                signs[2 * m: 2 * m + 2] = rng.choice([-1.0, 1.0], 2)
        for w in words:
            rows[r, w] = ((base[w] + noise[r, w])[perm] * signs, np.zeros(8))
    frame = states(rows)
    table = hidden.hidden_at_test(frame, known_meta())
    for t in table.iter_rows(named=True):
        values = [base[t["word_name"]][t["unit"]] + noise[r, t["word_name"]][t["unit"]]
                  for r in range(5)]
        assert t["activation_mean"] == pytest.approx(np.mean(values), abs=1e-12)
        assert t["activation_sd"] == pytest.approx(np.std(values, ddof=1), rel=1e-9)
    raw = np.mean([np.std([rows[r, w][0][u] for r in range(5)], ddof=1)
                   for w in words for u in range(8)])
    assert hidden.hidden_at_test_raw_sd(frame) == pytest.approx(raw, rel=1e-12)
