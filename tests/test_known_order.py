"""The trajectory order table (analysis/trajectories.order_table) where a sequence's first
part is itself a sequence: its first part lasts longer than its second, and "in order" must
count the first part's own length.  Beside it a word that is no sequence, which has no order,
and distances where the second part is the nearer one; and the projection of a replication
of two states."""

import numpy as np
import polars as pl
import pytest

from grounding.analysis import trajectories
from grounding.analysis.meta import RunMeta
from grounding.core.body import OutputMap
from grounding.core.names import Word

STEPS = 2  # a basic word's action; a sequence of two lasts 4, AB_THEN_A 6
WORDS = (Word("A", 0, 0), Word("B", 1, 0), Word("A_THEN_B", 2, 1, ("A", "B"), True),
         Word("AB", 3, 1, ("A", "B")), Word("AB_THEN_A", 4, 2, ("A_THEN_B", "A"), True))


def _meta() -> RunMeta:
    return RunMeta({}, "", "", WORDS, {"BG": 1, "HG1": 1, "HG2": 1, "TEST": 1}, STEPS,
                   "merge", "recurrent", 2, 8, 0.1, {}, OutputMap.from_metadata({}))


def _rows(word: str, parts: tuple[str, str], sequence: bool, nearest: list[int],
          d1: list[float], d2: list[float]) -> list[dict]:
    return [{"replication": 0, "word_name": word, "sequence": sequence, "step": t,
             "part_1": parts[0], "part_2": parts[1], "distance_1": d1[t], "distance_2": d2[t],
             "nearest": n} for t, n in enumerate(nearest)]


@pytest.fixture
def table() -> dict[str, dict]:
    """AB_THEN_A's 6 steps: its first part (A_THEN_B) lasts 4, so steps 0-3 nearest part 1
    and 4-5 nearest part 2 are all in order.  AB's 2 steps are nearest B, then A."""
    rows = _rows("AB_THEN_A", ("A_THEN_B", "A"), True, [1, 1, 1, 1, 2, 2],
                 [0.5, 0.5, 0.5, 0.5, 3.0, 3.0], [2.0, 2.0, 2.0, 2.0, 1.0, 1.0])
    rows += _rows("AB", ("A", "B"), False, [2, 1], [4.0, 1.0], [2.0, 3.0])
    assert _meta().action_steps[4] == 6 and _meta().action_steps[2] == 4
    out = trajectories.order_table(pl.DataFrame(rows), _meta())
    return {r["word_name"]: r for r in out.iter_rows(named=True)}


def test_a_sequences_order_counts_its_first_parts_own_length(table):
    row = table["AB_THEN_A"]
    assert row["in_order"] == 1.0  # a first part of 2 steps would make it 4 of 6
    assert row["near_1"] == 4 / 6


def test_a_word_that_is_no_sequence_has_no_order(table):
    row = table["AB"]
    assert row["in_order"] is None and row["near_1"] == 0.5 and row["sequence"] is False


def test_the_distance_is_to_the_nearer_part_at_every_step(table):
    """The mean over steps of min(distance_1, distance_2), whichever part is nearer."""
    assert table["AB_THEN_A"]["distance"] == pytest.approx((4 * 0.5 + 2 * 1.0) / 6)
    assert table["AB"]["distance"] == pytest.approx((2.0 + 1.0) / 2)


def test_a_replication_of_two_states_is_projected_on_its_one_axis():
    """Two states 2 apart along unit 3: centred at -1 and +1 along it; their plane's first
    axis is that line (pc1 = -1, +1 up to sign), the second carries nothing."""
    hidden = [[0.0] * 8, [0.0] * 8]
    hidden[1][3] = 2.0
    states = pl.DataFrame({"replication": [0, 0], "word": [0, 1], "word_name": ["A", "B"],
                           "trial_step": [0, 0], "hidden": hidden},
                          schema_overrides={"hidden": pl.Array(pl.Float32, 8)})
    points, explained = trajectories.projected(states)
    assert sorted(np.abs(points["pc1"]).to_list()) == [1.0, 1.0]
    assert points["pc1"][0] == -points["pc1"][1]
    assert np.abs(points["pc2"]).max() < 1e-12 and explained["explained"][0] == 1.0
