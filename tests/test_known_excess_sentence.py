"""The excess sentence, the per-replication excess and the departure sentences at their edges,
on values set by hand: levels whose excess stays level (it does not grow), a third composite
level (the sentence speaks of the top one), the share printed to the percent, a composite
whose defining word went untested beside one that can be predicted, and the paper's final
errors exactly twice, two and a half times and between once and four times ours."""

from __future__ import annotations

import polars as pl
from known_support import known_meta
from test_known_model import PAPER, _config

from grounding.analysis import excess, model
from grounding.logging.schema import STAGE_CODE


def _levels(rows: list[tuple[int, str, float, float, float]]) -> pl.DataFrame:
    return pl.DataFrame(rows, orient="row", schema=[
        "level", "level_name", "final_excess_mean", "average_excess_mean", "average_mean"])


def test_an_excess_that_stays_level_does_not_grow():
    text = excess.sentence(_levels([(1, "HG1", 0.1, 0.05, 0.2), (2, "HG2", 0.1, 0.05, 0.2)]))
    assert ("The final excess does not grow with the level and the average excess does not "
            "grow with the level, so this run does not support the claim") in text


def test_the_share_is_of_the_top_level_to_the_percent():
    """Three composite levels: the top one (HG3) is quoted, 0.073 / 0.1 = 73 %."""
    text = excess.sentence(_levels([(1, "HG1", 0.01, 0.01, 0.1), (2, "HG2", 0.02, 0.05, 0.2),
                                    (3, "HG3", 0.03, 0.073, 0.1)]))
    assert " At HG3 the average excess is 73 % of the observed average error;" in text
    assert "The final excess grows with the level and the average excess grows" in text


def test_a_composite_that_cannot_be_predicted_leaves_the_next_one_predicted():
    """GRAB (CLOSE_LEFT_ARM + CLOSE_RIGHT_ARM) has no prediction without CLOSE_RIGHT_ARM's
    test; CARRY (GRAB + MOVE_FORWARD), after it in the lexicon, still has its own:
    sqrt(0.3^2 + 0.4^2) = 0.5 predicted, 0.6 observed, 0.1 excess."""
    errors = {"CLOSE_LEFT_ARM": 0.2, "MOVE_FORWARD": 0.4, "GRAB": 0.3, "CARRY": 0.6}
    levels = {"CLOSE_LEFT_ARM": 0, "MOVE_FORWARD": 0, "GRAB": 1, "CARRY": 2}
    scored = pl.DataFrame({
        "replication": [0] * 4, "stage": [STAGE_CODE["TEST"]] * 4, "word_name": list(errors),
        "level": [levels[w] for w in errors], "final": list(errors.values()),
        "average": [e / 2 for e in errors.values()]},
        schema_overrides={"replication": pl.Int16, "stage": pl.UInt8, "level": pl.Int8})
    per_rep = excess.excess_per_replication(scored, known_meta())
    (row,) = per_rep.iter_rows(named=True)
    assert row["word_name"] == "CARRY" and row["level"] == 2
    assert abs(row["final_predicted"] - 0.5) < 1e-12 and abs(row["final_excess"] - 0.1) < 1e-12


def _final(ratios: dict[str, float]) -> model.Outcome:
    """Our final errors, each the paper's divided by ``ratios[level]``; every composite learned."""
    return model.Outcome({n: PAPER[n] / r for n, r in ratios.items()}, PAPER, 2, 2)


def test_final_errors_exactly_half_the_papers_need_no_explanation():
    assert model.departures(_config("servo", "sequential"),
                            _final({"BG": 2.0, "HG1": 2.0, "HG2": 2.0})) == []


def test_final_errors_two_and_a_half_times_smaller_are_explained():
    said = model.departures(_config("servo", "sequential"), _final({"BG": 2.5}))
    assert said == ["The final errors are 2× smaller than the paper's: the servo drives an arm "
                    "to the end of its range and holds it there, where the demonstrator's arm "
                    "ends too, so the final error measures little more than how far the "
                    "wheels rolled."]


def test_final_errors_smaller_at_one_level_only_are_no_departure():
    """1.5 and 4 times smaller: the smallest ratio decides, and 1.5 is within twice."""
    assert model.departures(_config("servo", "sequential"),
                            _final({"BG": 1.5, "HG1": 4.0})) == []


def test_sequential_transfer_teaching_all_outputs_is_named_as_the_reason():
    """cycle_teaches = "all" said, not only left out (a log from before the choice)."""
    said = model.departures(_config("torque", "sequential", curriculum__cycle_teaches="all"),
                            model.Outcome({}, PAPER, 1, 2))
    assert said == [
        "Only 1 of 2 words learned by description succeed: with sequential transfer (Fig. 3 as "
        "printed) each defining word's cycle trains every output toward its own recall, so "
        "each output ends near the even compromise of both words' values, not at the one that "
        "drives it (`curriculum.cycle_teaches = \"all\"`)."]
