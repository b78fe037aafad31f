"""The grounding-transfer signature (analysis/signature.py) on hidden codes placed by hand.

GRAB is given exactly its defining words' codes on the modules they drive and nothing like any
other word's: its similarity to each driver is 1, each driver is its nearest lower-level word,
and its margin over the baseline (the words outside its definition) is the largest of all.
Every similarity is 1 - distance / (2 sqrt(k)) for k units in [-1, 1], worked out below.
"""

from __future__ import annotations

import math

import numpy as np
import polars as pl
import pytest
from known_support import TEST_HIDDEN, TEST_OUTPUT, Plan, known_meta, states

from grounding.analysis import signature
from grounding.analysis.signature import DRIVEN

META = known_meta()
HID, OUT = TEST_HIDDEN, TEST_OUTPUT
ROOT8 = 2 * math.sqrt(2)  # the largest distance between two points of [-1, 1]^2


def sim(a, b) -> float:
    return 1 - math.dist(a, b) / ROOT8


def _states(hid=HID, out=OUT, reps=(0,)):
    return states({(r, w): (hid[w], out[w]) for r in reps for w in hid})


def _row(frame, word, module, rep=0) -> dict:
    return frame.filter(pl.col("word_name") == word, pl.col("module") == module,
                        pl.col("replication") == rep).row(0, named=True)


def test_a_word_identical_to_its_parts_on_their_modules_has_similarity_one_to_each_driver():
    per_rep = signature.per_replication(_states(), META)
    left = _row(per_rep, "GRAB", "left arm")
    assert (left["driver"], left["other"]) == ("CLOSE_LEFT_ARM", "CLOSE_RIGHT_ARM")
    assert left["sim_driver"] == pytest.approx(1.0, abs=1e-12)
    assert left["sim_other"] == pytest.approx(sim([.6, -.4], [0, 0]), abs=1e-12)
    assert left["sim_other"] == pytest.approx(0.745049, abs=1e-6)  # 1 - 0.7211 / 2.8284
    assert left["driver_rank"] == 1 and left["driven"] and not left["mixed"]
    assert left["drive"] == pytest.approx(0.8, abs=1e-6)
    right = _row(per_rep, "GRAB", "right arm")
    assert right["driver"] == "CLOSE_RIGHT_ARM" and right["sim_driver"] == pytest.approx(1.0)
    assert right["driver_rank"] == 1


def test_the_baseline_is_the_mean_similarity_to_the_words_outside_the_definition():
    """GRAB's left arm against MOVE_FORWARD (the negated code, distance 1.4422) and CARRY:
    their mean; its own defining words (similarity 1 and 0.745) are not in it."""
    left = _row(signature.per_replication(_states(), META), "GRAB", "left arm")
    want = (sim([.6, -.4], [-.6, .4]) + sim([.6, -.4], [-.2, .1])) / 2
    assert left["sim_baseline"] == pytest.approx(want, abs=1e-12)
    assert left["sim_baseline"] == pytest.approx(0.578279, abs=1e-6)


def test_the_driver_is_ranked_by_similarity_among_the_lower_level_words():
    """GRAB's left arm moved to (0.6, -0.3); CARRY's left arm code (-0.2, 0.1) is then
    nearest CLOSE_RIGHT_ARM (0.22 away), MOVE_FORWARD (0.50), GRAB (0.89) and CLOSE_LEFT_ARM
    (0.94): its driver GRAB is 3rd of the four lower-level words."""
    hid = dict(HID) | {"GRAB": [.6, -.3, .3, .7, 0, 0, 0, 0]}
    per_rep = signature.per_replication(_states(hid=hid), META)
    left = _row(per_rep, "CARRY", "left arm")
    assert left["driver"] == "GRAB" and left["other"] == "MOVE_FORWARD"
    sims = {w: sim([-.2, .1], hid[w][:2]) for w in hid if w != "CARRY"}
    ranked = sorted(sims, key=lambda w: -sims[w])
    assert ranked == ["CLOSE_RIGHT_ARM", "MOVE_FORWARD", "GRAB", "CLOSE_LEFT_ARM"]
    assert left["driver_rank"] == 3
    assert left["sim_driver"] == pytest.approx(sims["GRAB"], abs=1e-12)
    wheels = _row(per_rep, "CARRY", "wheels")
    assert wheels["driver"] == "MOVE_FORWARD" and wheels["driver_rank"] == 1
    assert wheels["sim_driver"] == pytest.approx(1.0)
    # CARRY's baseline: the words outside GRAB and MOVE_FORWARD, the basic arm words
    assert wheels["sim_baseline"] == pytest.approx(sim([.5, .5], [0, 0]), abs=1e-12)


def test_a_word_identical_to_its_parts_and_unlike_every_other_word_has_the_largest_margin():
    per_rep = signature.per_replication(_states(), META)
    scores = signature.word_scores(per_rep).sort("word_name")
    grab = scores.filter(pl.col("word_name") == "GRAB").row(0, named=True)
    carry = scores.filter(pl.col("word_name") == "CARRY").row(0, named=True)
    base = (sim([.6, -.4], [-.6, .4]) + sim([.6, -.4], [-.2, .1])) / 2  # left arm
    base_r = (sim([.3, .7], [-.3, -.7]) + sim([.3, .7], [.1, -.3])) / 2  # right arm
    assert grab["score"] == pytest.approx(1.0)
    assert grab["margin"] == pytest.approx(1 - (base + base_r) / 2, abs=1e-12)
    assert grab["nearest"] == 1.0 and grab["modules"] == 2  # the two driven modules
    assert grab["margin"] > carry["margin"] and grab["score"] > carry["score"]
    assert carry["modules"] == 3 and carry["nearest"] == pytest.approx(1 / 3)


def test_an_undriven_module_is_marked_and_left_out_of_the_score():
    per_rep = signature.per_replication(_states(), META)
    lifts = _row(per_rep, "GRAB", "lifts")
    assert not lifts["driven"] and lifts["drive"] == 0.0 and not lifts["mixed"]
    assert per_rep.filter(pl.col("word_name") == "GRAB").height == 4  # one row a module
    assert per_rep.filter(pl.col("driven"))["module"].cast(pl.String).to_list() == [
        "left arm", "right arm", "left arm", "right arm", "wheels"]


def test_a_word_that_drives_no_module_is_scored_over_all_of_them():
    out = dict(OUT) | {"GRAB": [0.0] * 8, "CLOSE_LEFT_ARM": [0.0] * 8,
                       "CLOSE_RIGHT_ARM": [0.0] * 8}
    scores = signature.word_scores(signature.per_replication(_states(out=out), META))
    grab = scores.filter(pl.col("word_name") == "GRAB").row(0, named=True)
    assert grab["modules"] == 4


def test_the_driver_is_judged_from_the_agents_outputs_per_module():
    """Outputs swapped between the two arm words: each module's driver is the word that
    moves it, whatever the hidden codes say."""
    out = dict(OUT) | {"CLOSE_LEFT_ARM": OUT["CLOSE_RIGHT_ARM"],
                       "CLOSE_RIGHT_ARM": OUT["CLOSE_LEFT_ARM"]}
    per_rep = signature.per_replication(_states(out=out), META)
    assert _row(per_rep, "GRAB", "left arm")["driver"] == "CLOSE_RIGHT_ARM"
    assert _row(per_rep, "GRAB", "left arm")["sim_driver"] == pytest.approx(
        sim([.6, -.4], [0, 0]))


def test_a_module_whose_two_outputs_two_parts_drive_is_mixed():
    """ARMS_UP = LIFT_LEFT_ARM (output 4) and LIFT_RIGHT_ARM (output 5): both drive the lifts
    module, each on its own output."""
    plan = Plan(words={"LIFT_LEFT_ARM": (), "LIFT_RIGHT_ARM": (),
                       "ARMS_UP": ("LIFT_LEFT_ARM", "LIFT_RIGHT_ARM")})
    hid = {"LIFT_LEFT_ARM": [0, 0, 0, 0, .5, 0, 0, 0], "LIFT_RIGHT_ARM": [0, 0, 0, 0, 0, .5, 0, 0],
           "ARMS_UP": [0, 0, 0, 0, .5, .5, 0, 0]}
    out = {"LIFT_LEFT_ARM": [0, 0, 0, 0, .9, 0, 0, 0], "LIFT_RIGHT_ARM": [0, 0, 0, 0, 0, .7, 0, 0],
           "ARMS_UP": [0, 0, 0, 0, .9, .7, 0, 0]}
    frame = states({(0, w): (hid[w], out[w]) for w in hid}, plan)
    per_rep = signature.per_replication(frame, known_meta(plan))
    lifts = _row(per_rep, "ARMS_UP", "lifts")
    assert lifts["mixed"] and lifts["driven"]
    assert lifts["driver"] == "LIFT_LEFT_ARM" and lifts["drive"] == pytest.approx(0.45)
    assert lifts["sim_driver"] == pytest.approx(1 - 0.5 / ROOT8)
    assert lifts["sim_baseline"] is None  # no word outside the definition
    assert not _row(per_rep, "ARMS_UP", "left arm")["mixed"]


def test_a_word_or_its_parts_missing_from_a_replication_is_left_out():
    hid = {w: h for w, h in HID.items() if w != "MOVE_FORWARD"}
    per_rep = signature.per_replication(_states(hid=hid), META)
    assert set(per_rep["word_name"].cast(pl.String)) == {"GRAB"}  # CARRY lacks a part
    assert signature.per_replication(_states(hid={"GRAB": HID["GRAB"]}), META).height == 0


def test_the_module_table_takes_the_driver_found_most_often():
    """Three replications; in the third, the arm words' outputs are swapped: the left arm's
    driver is CLOSE_LEFT_ARM in 2 of 3 (share 2/3), its similarity the mean of 1, 1, 0.745."""
    frames = [_states(reps=(0, 1)), _states(out=dict(OUT) | {
        "CLOSE_LEFT_ARM": OUT["CLOSE_RIGHT_ARM"], "CLOSE_RIGHT_ARM": OUT["CLOSE_LEFT_ARM"]},
        reps=(2,))]
    per_rep = signature.per_replication(pl.concat(frames), META)
    table = signature.module_table(per_rep)
    left = table.filter(pl.col("word_name") == "GRAB", pl.col("module") == "left arm").row(
        0, named=True)
    assert left["driver"] == "CLOSE_LEFT_ARM" and left["driver_share"] == pytest.approx(2 / 3)
    assert left["sim_driver_mean"] == pytest.approx((2 + sim([.6, -.4], [0, 0])) / 3)
    assert left["driven_share"] == 1.0 and left["mixed_share"] == 0.0
    assert left["n_replications"] == 3
    lifts = table.filter(pl.col("word_name") == "GRAB", pl.col("module") == "lifts").row(
        0, named=True)
    assert lifts["driven_share"] == 0.0
    assert table.height == 8  # 2 words x 4 modules
    scores = signature.score_table(per_rep)
    assert scores["word_name"].cast(pl.String).to_list() == ["GRAB", "CARRY"]
    grab = scores.row(0, named=True)
    swapped = (sim([.6, -.4], [0, 0]) + sim([.3, .7], [0, 0])) / 2  # the third's two drivers
    assert grab["score_mean"] == pytest.approx((1 + 1 + swapped) / 3)
    # in the third, each driver is the other arm word, second to the word whose code it is
    assert grab["score_sd"] > 0 and grab["nearest_mean"] == pytest.approx(2 / 3)
    assert grab["n_replications"] == 3


def test_the_similarity_is_one_minus_distance_over_the_largest_distance():
    a, b = np.array([1.0, -1.0]), np.array([-1.0, 1.0])
    assert signature._similarity(a, a) == 1.0
    assert signature._similarity(a, b) == pytest.approx(0.0, abs=1e-15)
    four = np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(4)
    assert signature._similarity(*four) == pytest.approx(1 - 1 / 4)  # 2 sqrt(4) = 4


def test_a_composite_missing_from_a_replication_leaves_the_others_scored():
    """Two independent composites; the first never reached the test in replication 0."""
    plan = Plan(words={"A": (), "B": (), "C": (), "D": (), "AB": ("A", "B"), "CD": ("C", "D")})
    hid = {"A": [.5, 0, 0, 0, 0, 0, 0, 0], "B": [0, 0, .5, 0, 0, 0, 0, 0],
           "C": [0, 0, 0, 0, .5, 0, 0, 0], "D": [0, 0, 0, 0, 0, 0, .5, 0],
           "CD": [0, 0, 0, 0, .5, 0, .5, 0]}
    out = {w: [abs(x) for x in h] for w, h in hid.items()}
    frame = states({(0, w): (hid[w], out[w]) for w in hid}, plan)
    per_rep = signature.per_replication(frame, known_meta(plan))
    assert set(per_rep["word_name"].cast(pl.String)) == {"CD"}


def test_a_module_driven_exactly_at_the_threshold_is_driven():
    at = dict(OUT) | {"CLOSE_LEFT_ARM": [DRIVEN, DRIVEN, 0, 0, 0, 0, 0, 0]}
    left = _row(signature.per_replication(_states(out=at), META), "GRAB", "left arm")
    assert left["driven"] and left["drive"] == DRIVEN
    both = dict(OUT) | {"CLOSE_LEFT_ARM": [DRIVEN, 0, 0, 0, 0, 0, 0, 0],
                        "CLOSE_RIGHT_ARM": [0, DRIVEN, .7, .7, 0, 0, 0, 0]}
    assert _row(signature.per_replication(_states(out=both), META), "GRAB", "left arm")["mixed"]


def test_the_per_replication_table_is_typed_for_the_studies_that_read_it():
    per_rep = signature.per_replication(_states(reps=(0, 1)), META)
    assert per_rep.schema["replication"] == pl.Int16 and per_rep.schema["level"] == pl.Int8
    assert per_rep.schema["module"] == pl.Enum(["left arm", "right arm", "lifts", "wheels"])
    assert per_rep.schema["word_name"] == pl.Enum(list(Plan().words))
    assert sorted(per_rep["replication"].to_list()) == [0] * 8 + [1] * 8


def test_a_tie_between_drivers_goes_to_the_first_in_the_alphabet_every_time():
    """Two replications, each arm word the left arm's driver in one: 1 against 1."""
    swapped = dict(OUT) | {"CLOSE_LEFT_ARM": OUT["CLOSE_RIGHT_ARM"],
                           "CLOSE_RIGHT_ARM": OUT["CLOSE_LEFT_ARM"]}
    per_rep = signature.per_replication(pl.concat([_states(reps=(0,)),
                                                   _states(out=swapped, reps=(1,))]), META)
    for _ in range(20):  # polars' group order varies from call to call
        table = signature.module_table(per_rep)
        left = table.filter(pl.col("word_name") == "GRAB", pl.col("module") == "left arm")
        assert left["driver"].to_list() == ["CLOSE_LEFT_ARM"]
        assert left["driver_share"].to_list() == [0.5]
    assert table.select("word_name", "module").rows() == [
        (w, m) for w in ("GRAB", "CARRY") for m in ("left arm", "right arm", "lifts", "wheels")]
