"""The analysis against independent implementations of the same quantities on the learning
fixture's real log (conftest ``learned``): scikit-learn's PCA, scipy's distances, and numpy
from the log as the log reader gives it (on constructed data: tests/test_oracle.py).

Agreement is to a tolerance: the analysis sums in another order (polars, float32 fields cast
to float64) than the oracles do.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from known_support import H
from oracle_support import same_up_to_sign, sklearn_pca
from scipy.spatial.distance import cdist, euclidean, pdist

from grounding.analysis import categorical, curves, frames, hidden, projection, signature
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


def test_pca_explained_variance_agrees_with_sklearn_on_the_learning_fixture(real):
    run, f, _ = real
    early_late = projection.early_late(f.steps)
    points, numbers = projection.fit(early_late)
    ratio, coords = sklearn_pca(early_late.select(H).to_numpy())
    assert numbers["explained_pc1"] == pytest.approx(ratio[0], abs=1e-9)
    assert numbers["explained_pc2"] == pytest.approx(ratio[1], abs=1e-9)
    same_up_to_sign(points.select("pc1", "pc2").to_numpy(), coords, atol=1e-9)
    assert early_late.height > 100 and 0.3 < ratio.sum() <= 1.0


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
