"""The analysis against independent implementations of the same quantities, on the learning
fixture's real log (conftest ``learned``) and on random constructed data.

- PCA and its explained variance: scikit-learn's ``PCA`` (a test dependency, the ``dev`` extra);
- distances (within a word's states, between word centroids, similarity of module codes):
  scipy's ``cdist``, ``pdist`` and ``euclidean``;
- the spread over replications and the posture errors: numpy and the standard library,
  written the obvious way, from the log as the log reader gives it.

Agreement is to a tolerance: the analysis sums in another order (polars, float32 fields cast
to float64) than the oracles do.
"""

from __future__ import annotations

import math
import statistics

import numpy as np
import polars as pl
import pytest
from known_support import H, Plan, known_meta, states
from scipy.spatial.distance import cdist, euclidean, pdist
from sklearn.decomposition import PCA

from grounding.analysis import categorical, curves, frames, hidden, projection, signature, stats
from grounding.analysis.collect import STEP_COLUMNS
from grounding.analysis.source import open_run
from grounding.logging.reader import read_log
from grounding.logging.schema import PHASE_CODE, STAGE_CODE


@pytest.fixture(scope="module")
def real(learned):
    """The learning fixture's replication 0: its frames as the report reads them, and its
    log as the reader gives it."""
    run = open_run(learned)
    (f,) = frames.replication_frames(run, STEP_COLUMNS)
    return run, f, read_log(learned / "rep-000.mcap")


def _sklearn(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """sklearn's explained variance ratios of the first two components and the projection."""
    pca = PCA(n_components=2, svd_solver="full").fit(x)
    return pca.explained_variance_ratio_, pca.transform(x)


def _same_up_to_sign(a: np.ndarray, b: np.ndarray, atol: float) -> None:
    for j in range(a.shape[1]):
        sign = np.sign(a[:, j] @ b[:, j]) or 1.0
        np.testing.assert_allclose(a[:, j], sign * b[:, j], atol=atol)


# ------------------------------------------------------------------ PCA
def test_pca_explained_variance_agrees_with_sklearn_on_the_learning_fixture(real):
    run, f, _ = real
    early_late = projection.early_late(f.steps)
    points, numbers = projection.fit(early_late)
    ratio, coords = _sklearn(early_late.select(H).to_numpy())
    assert numbers["explained_pc1"] == pytest.approx(ratio[0], abs=1e-9)
    assert numbers["explained_pc2"] == pytest.approx(ratio[1], abs=1e-9)
    _same_up_to_sign(points.select("pc1", "pc2").to_numpy(), coords, atol=1e-9)
    assert early_late.height > 100 and 0.3 < ratio.sum() <= 1.0


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pca_explained_variance_agrees_with_sklearn_on_random_offset_states(seed):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(60, 8)) @ rng.normal(size=(8, 8)) + rng.uniform(-5, 5, 8)
    frame = pl.DataFrame({"replication": [seed] * 60, "word": rng.integers(0, 4, 60),
                          "when": ["early", "late"] * 30, **dict(zip(H, x.T, strict=True))})
    points, numbers = projection.fit(frame)
    ratio, coords = _sklearn(x)
    assert (numbers["explained_pc1"], numbers["explained_pc2"]) == pytest.approx(
        tuple(ratio), abs=1e-12)
    _same_up_to_sign(points.select("pc1", "pc2").to_numpy(), coords, atol=1e-9)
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
def _categorical_by_scipy(log) -> dict[int, tuple[float, float]]:
    """Per global epoch of training: (within, between) from the raw log with scipy."""
    steps = log.steps[log.steps["stage"] < STAGE_CODE["TEST"]]
    offsets = np.cumsum([0, *(int(v) for v in (15, 20, 20))])  # the learning preset's stages
    ge = offsets[steps["stage"]] + steps["epoch"]
    out = {}
    for g in np.unique(ge):
        at = steps[ge == g]
        cents, withins = [], []
        for w in np.unique(at["word"]):
            hs = at["hidden"][at["word"] == w].astype(np.float64)
            c = hs.mean(0)
            cents.append(c)
            withins.append(cdist(hs, c[None]).mean())
        out[int(g)] = (float(np.mean(withins)), float(pdist(np.array(cents)).mean()))
    return out


def test_categorical_distances_agree_with_scipy_on_the_learning_fixture(real):
    run, f, log = real
    assert run.meta.epochs == {"BG": 15, "HG1": 20, "HG2": 20, "TEST": 1}
    epochs = categorical.per_epoch(categorical.word_epochs(f.steps))
    want = _categorical_by_scipy(log)
    assert sorted(epochs["global_epoch"].to_list()) == sorted(want) == list(range(55))
    for r in epochs.iter_rows(named=True):
        within, between = want[r["global_epoch"]]
        assert r["within"] == pytest.approx(within, rel=1e-9, abs=1e-12)
        assert r["between"] == pytest.approx(between, rel=1e-9)
        assert r["ratio"] == pytest.approx(between / within, rel=1e-9)


# ------------------------------------------------------------------ test states and codes
def _test_states_by_numpy(log) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    test = log.steps[log.steps["stage"] == STAGE_CODE["TEST"]]
    return {log.words[w]: (test["hidden"][test["word"] == w].astype(np.float64).mean(0),
                           test["output"][test["word"] == w].astype(np.float64).mean(0))
            for w in np.unique(test["word"])}


def test_test_states_and_signature_similarities_agree_with_scipy_on_the_learning_fixture(real):
    run, f, log = real
    states_ = hidden.test_states(f.steps)
    want = _test_states_by_numpy(log)
    for r in states_.iter_rows(named=True):
        h, o = want[r["word_name"]]
        np.testing.assert_allclose([r[k] for k in H], h, atol=1e-12)
        np.testing.assert_allclose([r[f"o{i}"] for i in range(8)], o, atol=1e-12)
    per_rep = signature.per_replication(states_, run.meta)
    assert per_rep.height == 2 * 4  # GRAB and CARRY, 4 modules each
    for r in per_rep.iter_rows(named=True):
        units = dict(run.meta.modules)[r["module"]]
        mine = want[r["word_name"]][0][units]
        for key, other in (("sim_driver", r["driver"]), ("sim_other", r["other"])):
            d = euclidean(mine, want[other][0][units])
            assert r[key] == pytest.approx(1 - d / (2 * math.sqrt(len(units))), abs=1e-12)
        word = run.meta.word(r["word_name"])
        drive = {p: np.abs(want[p][1][units]).mean() for p in word.parts}
        assert r["driver"] == max(drive, key=drive.get)
        assert r["drive"] == pytest.approx(max(drive.values()), abs=1e-12)


def test_the_posture_errors_agree_with_numpy_on_the_learning_fixture(real):
    """Final and average RMS of every scored trial, from the log's angles in float64 (the
    analysis takes the float32 angles' difference in float32, which is ~1e-7 rad off)."""
    run, f, log = real
    scored = curves.scored_actions(f.steps, run.meta)
    steps, n = log.steps, run.meta.steps_per_action
    got = {(r["stage"], r["epoch"], r["trial"]): r for r in scored.iter_rows(named=True)}
    assert len(got) == len(log.trials)
    for t in log.trials:
        rows = steps[t["first_step"]:t["first_step"] + t["n_steps"]]
        rows = rows[rows["phase"] != PHASE_CODE["recall"]][-n:]
        d = rows["demonstrator_angles"].astype(np.float64) - rows["imitator_angles"]
        rms = np.sqrt((d ** 2).mean(axis=1))
        r = got[int(t["stage"]), int(t["epoch"]), int(t["trial"])]
        assert r["final"] == pytest.approx(rms[-1], abs=1e-6)
        assert r["average"] == pytest.approx(rms.mean(), abs=1e-6)
        assert r["final_max_joint_error"] == pytest.approx(np.abs(d[-1]).max(), abs=1e-7)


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
