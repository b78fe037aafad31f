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


def _frame(states: dict[tuple[int, str], np.ndarray], words=WORDS) -> pl.DataFrame:
    """Rows of (replication, word) -> its states, step by step, in the order given."""
    units = {w.name: w.unit for w in words}
    rows = []
    for (rep, name), h in states.items():
        rows += [{"replication": rep, "word": units[name], "word_name": name, "trial_step": i,
                  "hidden": list(map(float, row))} for i, row in enumerate(h)]
    return pl.DataFrame(rows, schema_overrides={"hidden": pl.Array(pl.Float32, 8)})


def _unit(i: int, scale: float = 1.0) -> np.ndarray:
    v = np.zeros(8)
    v[i] = scale
    return v


def test_each_replication_is_projected_on_its_own_centred_components():
    """Replication 0: states on a line far from the origin, so PC1 is the position along it
    about the line's mean (an uncentred fit would take the offset for PC1) and explains all;
    replication 1: three orthogonal spreads of 8, 2 and 0.04 (sums of squares), so the plane
    is units 0 and 1 and explains 10/10.04; replication 2: one state, nothing to explain."""
    t = np.array([0.0, 1.0, 2.0, 3.0])
    line = np.array([np.full(8, 5.0) + x * _unit(0) for x in t])
    x, y, z = [-2, 2, 0, 0], [0, 0, -1, 1], [0.1, 0.1, -0.1, -0.1]
    spread = np.array([_unit(0, a) + _unit(1, b) + _unit(2, c) for a, b, c in zip(x, y, z,
                                                                                 strict=True)])
    points, explained = trajectories.projected(_frame({(0, "A"): line, (1, "B"): spread,
                                                       (2, "A"): np.full((1, 8), 0.3)}))
    assert "hidden" not in points.columns and points["replication"].to_list() == [0] * 4 + \
        [1] * 4 + [2]
    rep = {r: points.filter(pl.col("replication") == r) for r in (0, 1, 2)}
    np.testing.assert_allclose(np.abs(rep[0]["pc1"]), np.abs(t - 1.5), atol=1e-5)
    np.testing.assert_allclose(rep[0]["pc2"], 0, atol=1e-5)
    np.testing.assert_allclose(np.abs(rep[1]["pc1"]), np.abs(x), atol=1e-5)
    np.testing.assert_allclose(np.abs(rep[1]["pc2"]), np.abs(y), atol=1e-5)
    assert rep[2]["pc1"].to_list() == rep[2]["pc2"].to_list() == [0.0]
    share = dict(zip(explained["replication"], explained["explained"], strict=True))
    assert abs(share[0] - 1.0) < 1e-6 and abs(share[1] - 10 / 10.04) < 1e-6
    assert share[2] == 0.0


WORDS2 = (*WORDS, Word("TIE", 4, 1, ("A", "B")), Word("A_AND_C", 5, 1, ("A", "C")),
          Word("C", 6, 0))


def _meta2(steps: int) -> RunMeta:
    return RunMeta({}, "", "", WORDS2, {"BG": 1, "HG1": 1, "HG2": 0, "TEST": 1}, steps,
                   "merge", "recurrent", 2, 8, 0.1, {}, OutputMap.from_metadata({}))


def test_nearest_parts_are_measured_within_each_replication_by_hand():
    """One step per basic word: A at the origin, B at 4 on unit 0.  AB at 1 is 1 from A and 3
    from B; TIE at 2 is as near both (the first part wins a tie); A_THEN_B's two steps (3 on
    unit 0, then 0.5 on unit 1) are 3 and 1, then 0.5 and sqrt(16.25) away; A_AND_C, whose
    part C was never tested, is left out.  Replication 1 swaps A and B, so AB is nearer B."""
    base = {"A": np.zeros((1, 8)), "B": _unit(0, 4)[None], "AB": _unit(0, 1)[None],
            "TIE": _unit(0, 2)[None], "A_THEN_B": np.array([_unit(0, 3), _unit(1, 0.5)]),
            "A_AND_C": np.zeros((1, 8))}
    states = {(0, k): v for k, v in base.items()}
    states |= {(1, "A"): base["B"], (1, "B"): base["A"], (1, "AB"): base["AB"]}
    nearest = trajectories.nearest_parts(_frame(states, WORDS2), _meta2(1))
    rows = {(r["replication"], r["word_name"], r["step"]): r for r in nearest.iter_rows(named=True)}
    assert set(rows) == {(0, "AB", 0), (0, "TIE", 0), (0, "A_THEN_B", 0), (0, "A_THEN_B", 1),
                         (1, "AB", 0)}
    got = {k: (round(r["distance_1"], 5), round(r["distance_2"], 5), r["nearest"])
           for k, r in rows.items()}
    assert got == {(0, "AB", 0): (1.0, 3.0, 1), (0, "TIE", 0): (2.0, 2.0, 1),
                   (0, "A_THEN_B", 0): (3.0, 1.0, 2),
                   (0, "A_THEN_B", 1): (0.5, round(np.sqrt(16.25), 5), 1),
                   (1, "AB", 0): (3.0, 1.0, 2)}
    r = rows[(0, "A_THEN_B", 1)]
    assert (r["part_1"], r["part_2"], r["sequence"]) == ("A", "B", True)
    assert rows[(0, "AB", 0)]["sequence"] is False


def test_the_order_table_is_the_mean_over_replications_of_each_ones_shares():
    """A_THEN_B lasts 2 x 2 steps (its first part's action is 2 steps): replication 0 has
    its steps nearest 1, 1, 2, 2 (all in order), replication 1 nearest 2, 1, 2, 1 (steps 1
    and 2 in order: half), so in order 0.75, near the first part (0.5 + 0.5) / 2; its mean
    distance to the nearer part is the mean of the two replications' means."""
    rows = []
    for rep, nearest in ((0, [1, 1, 2, 2]), (1, [2, 1, 2, 1])):
        for step, n in enumerate(nearest):
            rows.append({"replication": rep, "word_name": "A_THEN_B", "sequence": True,
                         "step": step, "part_1": "A", "part_2": "B",
                         "distance_1": 1.0 + rep, "distance_2": 3.0 + step, "nearest": n})
    table = trajectories.order_table(pl.DataFrame(rows), _meta2(2))
    (row,) = table.iter_rows(named=True)
    assert row["in_order"] == 0.75 and row["near_1"] == 0.5
    assert row["distance"] == (1.0 + 2.0) / 2 and row["n_replications"] == 2


def _section(monkeypatch, tmp_path, states: pl.DataFrame, architecture: str = "recurrent"):
    """The report's trajectory section over ``states`` (as the scan of a run would give)."""
    from dataclasses import replace
    from types import SimpleNamespace

    from grounding.analysis import studies
    from grounding.analysis.sections import Context

    meta = replace(_meta(), architecture=architecture)
    monkeypatch.setattr(trajectories, "test_states", lambda run: states)
    ctx = Context(SimpleNamespace(run=SimpleNamespace(meta=meta)), tmp_path)
    return studies.hidden_trajectories(ctx), ctx


def test_the_reports_trajectory_section_says_what_the_constructed_states_give(monkeypatch,
                                                                              tmp_path):
    """Two replications of the hand-made states: the section names the share the plane
    explains (all of it, in each) and tabulates, per described word, the shares and the mean
    distance worked out in test_each_step_of_a_described_word_finds_its_nearest_part (AB: no
    step nearest A, no order; A_THEN_B: 11 of 20 steps nearest A, 19 of 20 in order), over
    2 replications; its tables are the studies' own frames."""
    from grounding.analysis.document import Figure, Heading, Para, Table

    one = _states()
    states = pl.concat([one, one.with_columns(replication=pl.lit(1, dtype=one["replication"]
                                                                 .dtype))])
    blocks, ctx = _section(monkeypatch, tmp_path, states)
    assert blocks[0] == Heading("Hidden trajectories at test (recurrent network)", 3)
    assert any(isinstance(b, Figure) and b.path == "trajectories.png" for b in blocks)
    assert (tmp_path / "trajectories.png").stat().st_size > 0
    paras = [b.text for b in blocks if isinstance(b, Para)]
    assert ("The two components explain 100 % of the test states' variance (range 100–100 % "
            "over 2 replications).") in paras
    (table,) = [b for b in blocks if isinstance(b, Table)]
    assert table.header == ["word", "definition", "steps nearest the first part",
                            "steps in order (sequences)", "mean distance to the nearer part"]
    ab, seq = table.rows
    assert ab[:4] == ["AB", "A and B", "0 %", "–"]
    assert seq[:4] == ["A_THEN_B", "A then B", "55 %", "95 %"]
    nearest = trajectories.nearest_parts(states, ctx.meta)
    expected = trajectories.order_table(nearest, ctx.meta)
    assert [float(r[4]) for r in table.rows] == [round(d, 3) for d in expected["distance"]]
    assert table.caption.startswith("Mean over 2 replications; a sequence is in order")
    saved = {name: pl.read_parquet(tmp_path / name) for name in
             ("trajectory_points.parquet", "trajectory_parts.parquet",
              "trajectory_order.parquet")}
    assert saved["trajectory_parts.parquet"].equals(nearest)
    assert saved["trajectory_order.parquet"].equals(expected)
    assert saved["trajectory_points.parquet"].equals(trajectories.projected(states)[0])
    assert set(ctx.files) == {*saved, "trajectories.png"}


def test_the_trajectory_section_is_for_a_recurrent_run_with_test_states(monkeypatch, tmp_path):
    """No section for the paper's network (its test actions carry one pattern each); for a
    recurrent run whose logs reached no test, the section says so; with only basic words,
    no table (nothing is described), one replication."""
    from grounding.analysis.document import Para, Table

    assert _section(monkeypatch, tmp_path, _states(), "modular")[0] == []
    empty, _ = _section(monkeypatch, tmp_path, _states().clear())
    assert [b.text for b in empty if isinstance(b, Para)] == [
        "Not available: no replication with logged steps reached the test stage."]
    basic = _states().filter(pl.col("word_name").is_in(["A", "B"]))
    blocks, ctx = _section(monkeypatch, tmp_path, basic)
    assert not [b for b in blocks if isinstance(b, Table)]
    assert "(one replication)." in [b.text for b in blocks if isinstance(b, Para)][-1]
    assert "trajectory_order.parquet" not in ctx.files
