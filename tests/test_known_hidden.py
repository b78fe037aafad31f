"""Hidden activations at test (analysis/hidden.py) on states whose relabelling is known.

A network with a unit's sign flipped (its weights negated) or a module's two units swapped
computes the same function; a replication built from another that way must align back onto
it exactly, so that the mean over replications of the aligned units has no spread.
"""

from __future__ import annotations

import numpy as np
import polars as pl
import pytest
from known_support import H, Plan, known_meta, states

from grounding.analysis import hidden

META = known_meta()
WORDS = list(Plan().words)
RNG = np.random.default_rng(11)
REFERENCE = {w: RNG.uniform(-0.9, 0.9, 8) for w in WORDS}


def _relabelled(flip=(), swap=()) -> dict[str, np.ndarray]:
    """REFERENCE with the units in ``flip`` negated and each module in ``swap`` (its first
    unit) swapped with its partner."""
    out = {}
    for w, h in REFERENCE.items():
        x = h.copy()
        for u in swap:
            x[[u, u + 1]] = x[[u + 1, u]]
        for u in flip:
            x[u] = -x[u]
        out[w] = x
    return out


def _two(other: dict[str, np.ndarray]) -> pl.DataFrame:
    rows = {(0, w): (h, np.full(8, 0.5)) for w, h in REFERENCE.items()}
    rows |= {(1, w): (h, np.full(8, 0.5)) for w, h in other.items()}
    return states(rows)


def _units(frame: pl.DataFrame, rep: int) -> np.ndarray:
    return frame.filter(pl.col("replication") == rep).sort("word").select(H).to_numpy()


@pytest.mark.parametrize("flip, swap", [((0,), ()), ((), (2,)), ((0,), (2,)),
                                        ((4, 5), ()), ((5,), (4,)), ((1, 3, 6), (0, 6))])
def test_a_replication_equal_to_the_reference_up_to_sign_flips_and_swaps_aligns_back(flip,
                                                                                      swap):
    aligned = hidden.align_units(_two(_relabelled(flip, swap)), META)
    np.testing.assert_allclose(_units(aligned, 1), _units(aligned, 0), atol=1e-15)
    np.testing.assert_array_equal(_units(aligned, 0), np.array([REFERENCE[w] for w in WORDS]))
    # the outputs and the keys are left as they were
    assert aligned.select("replication", "word", "word_name", "o0").equals(
        _two(_relabelled(flip, swap)).select("replication", "word", "word_name", "o0"))


def test_aligned_units_have_no_spread_and_the_raw_ones_the_flips():
    """Unit 0 flipped in replication 1: aligned, every sd is 0; raw, unit 0's sd over the two
    replications is |2 x| / sqrt(2) per word and the other units' 0, so the mean sd is the
    mean over words of sqrt(2) |x0| / 8."""
    frame = _two(_relabelled(flip=(0,)))
    table = hidden.hidden_at_test(frame, META)
    assert table.height == len(WORDS) * 8
    assert table["activation_sd"].max() == pytest.approx(0.0, abs=1e-15)
    assert (table["n_replications"] == 2).all()
    for r in table.iter_rows(named=True):
        assert r["activation_mean"] == pytest.approx(REFERENCE[r["word_name"]][r["unit"]])
    raw = hidden.hidden_at_test_raw_sd(frame)
    want = np.mean([np.sqrt(2) * abs(REFERENCE[w][0]) for w in WORDS]) / 8
    assert raw == pytest.approx(want, rel=1e-12)


def test_each_unit_is_named_by_its_module():
    table = hidden.hidden_at_test(_two(REFERENCE), META)
    got = dict(table.select("unit", "module").unique().sort("unit").iter_rows())
    assert got == {0: "left arm", 1: "left arm", 2: "right arm", 3: "right arm", 4: "lifts",
                   5: "lifts", 6: "wheels", 7: "wheels"}
    assert table.schema["unit"] == pl.Int8


def test_the_best_relabelling_is_chosen_over_the_words_both_replications_have():
    """Replication 1 lacks CARRY (never reached its test) and has unit 2 flipped: it aligns
    on the four common words; a word only the reference has changes nothing."""
    other = {w: h for w, h in _relabelled(flip=(2,)).items() if w != "CARRY"}
    aligned = hidden.align_units(_two(other), META)
    rep1 = aligned.filter(pl.col("replication") == 1).sort("word")
    assert rep1["word_name"].cast(pl.String).to_list() == WORDS[:4]
    np.testing.assert_allclose(rep1.select(H).to_numpy(),
                               np.array([REFERENCE[w] for w in WORDS[:4]]), atol=1e-15)


def test_the_reference_is_the_lowest_replication_present():
    """Replications 2 and 3 only (0 and 1 were killed): 3 aligns onto 2."""
    rows = {(2, w): h for w, h in REFERENCE.items()}
    rows |= {(3, w): h for w, h in _relabelled(flip=(7,), swap=(0,)).items()}
    aligned = hidden.align_units(states(rows), META)
    np.testing.assert_allclose(_units(aligned, 3), _units(aligned, 2), atol=1e-15)


def test_a_relabelling_is_only_a_choice_the_network_allows():
    """A replication that differs by more than a relabelling is moved to the nearest one, not
    onto the reference: unit 0 of every word shifted by 0.05 and flipped stays 0.05 off."""
    other = {w: h.copy() for w, h in REFERENCE.items()}
    for h in other.values():
        h[0] = -(h[0] + 0.05)
    aligned = hidden.align_units(_two(other), META)
    np.testing.assert_allclose(_units(aligned, 1)[:, 0] - _units(aligned, 0)[:, 0], 0.05,
                               atol=1e-12)
    np.testing.assert_array_equal(_units(aligned, 1)[:, 1:], _units(aligned, 0)[:, 1:])


def test_a_single_replication_is_its_own_reference_and_has_no_sd():
    frame = states({(0, w): h for w, h in REFERENCE.items()})
    assert hidden.align_units(frame, META).equals(frame)
    table = hidden.hidden_at_test(frame, META)
    assert table["activation_sd"].is_null().all() and (table["n_replications"] == 1).all()


def test_modules_of_other_sizes_are_left_unaligned():
    meta = known_meta(Plan(module_size=4))
    frame = _two(_relabelled(flip=(0,)))
    assert hidden.align_units(frame, meta).equals(frame)
    assert hidden.align_units(frame.clear(), META).height == 0


def test_the_test_state_is_the_mean_over_the_words_test_action():
    """Training steps (any value) are left out; at test, hidden unit i of word w goes from
    i + w to i + w + 2 over its action: mean i + w + 1; outputs -i: mean -i."""
    rows = []
    for w in range(3):
        for stage in (0, 3):
            for k in range(3):
                h = [float(i + w + k) if stage == 3 else 100.0 for i in range(8)]
                rows.append({"replication": 4, "stage": stage, "word": w,
                             "word_name": WORDS[w], "level": 0, "hidden": h,
                             "output": [-float(i) for i in range(8)]})
    steps = pl.DataFrame(rows, schema_overrides={"hidden": pl.Array(pl.Float32, 8),
                                                 "output": pl.Array(pl.Float32, 8),
                                                 "stage": pl.UInt8})
    got = hidden.test_states(steps)
    assert got["word"].to_list() == [0, 1, 2] and set(got["replication"]) == {4}
    for r in got.iter_rows(named=True):
        assert [r[h] for h in H] == [i + r["word"] + 1.0 for i in range(8)]
        assert [r[f"o{i}"] for i in range(8)] == [-float(i) for i in range(8)]
    assert got.schema["h0"] == pl.Float64


def test_the_test_states_are_in_replication_then_input_unit_order():
    rows = [{"replication": r, "stage": 3, "word": w, "word_name": WORDS[w], "level": 0,
             "hidden": [float(r)] * 8, "output": [0.0] * 8}
            for w in (2, 0, 1) for r in (1, 0)]
    steps = pl.DataFrame(rows, schema_overrides={"hidden": pl.Array(pl.Float32, 8),
                                                 "output": pl.Array(pl.Float32, 8),
                                                 "stage": pl.UInt8})
    got = hidden.test_states(steps)
    assert got.select("replication", "word").rows() == [(0, 0), (0, 1), (0, 2), (1, 0),
                                                        (1, 1), (1, 2)]
