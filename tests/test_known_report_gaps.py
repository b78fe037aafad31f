"""What the constructed runs of tests/test_known_report.py cannot show: the verdict of a
single replication (no "in every replication") and of a word learned in some replications
only (its badge gives the share), the check sentence of runner rows and scored trials that do
not pair up (an unfinished log's cut), and the per-word excess table's order (by level first,
whatever the lexicon's order)."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import polars as pl
import pytest
from known_support import REPLICATION_SCALE, Plan, known_act, unit, write_known_run
from report_reading import section
from report_support import undrawn_report

from grounding.analysis.sections import _check_sentence

VERDICT = "Did the robot learn its words?"
# CLOSE_LEFT_ARM's one joint 0.08 rad off at test in replication 0 (within the 0.1 rad
# tolerance), x 1.5 = 0.12 in replication 1 (beyond): learned in 1 of 2 replications
HALF = unit(0, 0.08)


def half_learned_act(a, steps: int = 4) -> tuple:
    demonstrator, imitator, hidden, output = known_act(a, steps)
    if a.stage == "TEST" and a.word == "CLOSE_LEFT_ARM" and a.phase != "recall":
        k = (np.arange(steps)[:, None] + 1) / steps
        imitator = HALF * REPLICATION_SCALE[a.replication] * k
    return demonstrator, imitator, hidden, output


def _report(tmp_path, plan: Plan, act) -> Path:
    return undrawn_report(write_known_run(tmp_path / "run", plan, act))


def _verdict(tmp_path, plan: Plan, act) -> str:
    return section((_report(tmp_path, plan, act) / "report.md").read_text(), VERDICT)


def test_one_replication_learns_its_words_without_in_every_replication(tmp_path):
    text = _verdict(tmp_path, Plan(replications=1), known_act)
    assert "**2 of 5 words learned**: BG 1 of 3, HG1 1 of 1 and HG2 0 of 1. A word" in text
    assert "in every replication" not in text
    assert "- ✓ **CLOSE_RIGHT_ARM** BG · 0.050 rad\n" in text + "\n"  # no share: one replication


def test_a_word_learned_in_one_replication_of_two_shows_its_share(tmp_path):
    """Its badge is not learned (learned means in every replication) and says 50 %; a word
    learned in both, or in neither, says no share."""
    text = _verdict(tmp_path, Plan(replications=2), half_learned_act)
    lines = {line.split("**")[1]: line for line in text.splitlines() if line.startswith("- ")}
    assert lines["CLOSE_LEFT_ARM"].startswith("- ✗ ") and lines["CLOSE_LEFT_ARM"].endswith(
        " · 50 %")
    assert lines["CLOSE_RIGHT_ARM"].startswith("- ✓ ") and "%" not in lines["CLOSE_RIGHT_ARM"]
    assert lines["CARRY"].startswith("- ✗ ") and "%" not in lines["CARRY"]
    assert "**2 of 5 words learned** in every replication" in text


def _checked(matched: int, scored: int, trials: int) -> str:
    check = {"matched": matched, "scored": scored, "trials": trials,
             "max_final_diff": 1e-7, "max_average_diff": 2e-7}
    return _check_sentence(SimpleNamespace(partials=[SimpleNamespace(check=check)]))


@pytest.mark.parametrize(("scored", "trials", "unmatched"), [
    (12, 12, None),
    (12, 13, " (1 /trial rows and 0 scored trials unmatched, cut off by the end of an "
             "unfinished log)"),
    (13, 12, " (0 /trial rows and 1 scored trials unmatched, cut off by the end of an "
             "unfinished log)"),
])
def test_the_check_sentence_counts_what_did_not_pair_up(scored, trials, unmatched):
    """12 pairs; one more runner row, or one more scored trial, is said, each alone."""
    text = _checked(12, scored, trials)
    assert f"Of {scored} scored trials, 12 have a /trial row from the runner, and the two " \
           "agree to within 2.0e-07 rad" in text
    if unmatched is None:
        assert text.endswith("rad.") and "unmatched" not in text
    else:
        assert text.endswith(f"2.0e-07 rad{unmatched}.")


def test_the_per_word_excess_table_is_ordered_by_level_then_lexicon():
    """Word names are an Enum in lexicon order, which need not follow the levels (an HG1 word
    defined after an HG2 one): the table is by level, then the lexicon's order."""
    from grounding.analysis.excess import _values, word_excess

    names = pl.Enum(["GRAB", "CARRY", "TAKE"])  # HG1, HG2, HG1
    per_rep = pl.DataFrame({
        "replication": [0, 0, 0], "word_name": ["CARRY", "TAKE", "GRAB"],
        "level": [2, 1, 1], "definition": ["GRAB + B", "A + B", "A + C"],
        **{c: [0.3, 0.2, 0.1] for c in _values()}},
        schema_overrides={"word_name": names, "replication": pl.Int16, "level": pl.Int8})
    words = word_excess(per_rep)
    assert words["word_name"].cast(pl.String).to_list() == ["GRAB", "TAKE", "CARRY"]


def test_a_modules_driver_is_the_one_most_replications_found():
    """Three replications find CLOSE_RIGHT_ARM, CLOSE_RIGHT_ARM, CLOSE_LEFT_ARM driving GRAB's
    module 0: the driver is CLOSE_RIGHT_ARM (2 of 3), though the other sorts first."""
    from grounding.analysis.signature import module_table

    per_rep = pl.DataFrame({
        "replication": [0, 1, 2], "word_name": ["GRAB"] * 3, "level": [1] * 3,
        "module": [0] * 3, "driver": ["CLOSE_RIGHT_ARM", "CLOSE_RIGHT_ARM", "CLOSE_LEFT_ARM"],
        **{c: [0.5, 0.6, 0.7] for c in ("sim_driver", "sim_other", "sim_baseline", "drive",
                                         "driver_rank")},
        "driven": [True, True, False], "mixed": [False, False, False]},
        schema_overrides={"replication": pl.Int16})
    (row,) = module_table(per_rep).iter_rows(named=True)
    assert row["driver"] == "CLOSE_RIGHT_ARM" and row["driver_share"] == 2 / 3
    assert row["driven_share"] == 2 / 3 and row["n_replications"] == 3


def test_a_replication_that_tested_one_word_only_is_left_out_of_the_test(tmp_path):
    """Stopped after its first test word: 1 of 5 tested, a cut test like any other."""
    run = write_known_run(tmp_path / "run", Plan(replications=2), known_act,
                          stopped={1: ("TEST", 0, 0)})
    md = (undrawn_report(run) / "report.md").read_text()
    assert ("Replication 1's test was cut short (1 of 5 words tested): it is left out of the "
            "test-stage tables and studies, as summary.json leaves it out.") in md


def test_the_collected_time_is_the_time_collect_took(tmp_path):
    """Not a bound on speed: the time it reports lies within the time the call took."""
    import time

    from grounding.analysis.collect import collect
    from grounding.analysis.source import open_run

    run = open_run(write_known_run(tmp_path / "run", Plan(replications=1), known_act))
    started = time.perf_counter()
    collected = collect(run, workers=1)
    assert 0 < collected.seconds <= time.perf_counter() - started
