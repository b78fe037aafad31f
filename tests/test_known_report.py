"""Every number report.md prints, recomputed by another route: from the hand-set values of a
constructed run (tests/known_support.py ``known_act``), its rep-NNN.json and summary.json, and
its raw logs read with the log reader alone.

The run: two replications of the tiny lexicon, 2 epochs a stage, 4 steps an action.  At test
each word's error is a fixed vector (x 1.5 in replication 1), in training that x (7 - epoch);
the test hidden codes are set per module and replication 1's are replication 0's relabelled;
in training each word's states lie 0.3 i along unit 0, spread +-s on unit 7 with s halving
every epoch.  The report is written with its figures built but not drawn.
"""

from __future__ import annotations

import json
import math
import re
import statistics
from pathlib import Path

import numpy as np
import polars as pl
import pytest
from known_support import (
    PAPER_WORDS,
    REPLICATION_SCALE,
    TEST_ERRORS,
    TEST_HIDDEN,
    TEST_OUTPUT,
    Plan,
    known_act,
    relabelled_hidden,
    rms,
    spread,
    write_known_run,
)
from report_reading import paragraph, section, shows, shows_mean_sd, table
from report_support import undrawn_report
from report_text import EXPLANATIONS, FILES

from grounding.analysis.errors import AnalysisError
from grounding.analysis.report import write_report
from grounding.logging.reader import read_log

PLAN = Plan(replications=2)
WORDS = list(PAPER_WORDS)
LEVELS = {"BG": WORDS[:3], "HG1": ["GRAB"], "HG2": ["CARRY"]}
PAPER = {"BG": 0.08, "HG1": 0.05, "HG2": 0.09}
AVERAGE = (PLAN.steps + 1) / (2 * PLAN.steps)


@pytest.fixture(scope="module")
def known(tmp_path_factory):
    run = write_known_run(tmp_path_factory.mktemp("known-report") / "run", PLAN, known_act)
    out = undrawn_report(run)
    results = [json.loads((run / f"rep-00{i}.json").read_text()) for i in range(2)]
    return {"run": run, "md": (out / "report.md").read_text(), "results": results,
            "summary": json.loads((run / "summary.json").read_text()), "out": out}


def _final(word: str, rep: int) -> float:
    return rms(TEST_ERRORS[word] * REPLICATION_SCALE[rep])


def _sd(values) -> float:
    return statistics.stdev(values)


def _level(level: str, rep: int) -> float:
    return statistics.fmean(_final(w, rep) for w in LEVELS[level])


# ------------------------------------------------------------------ the paper's table
def test_the_fig4_table_prints_each_levels_mean_and_sd_over_the_replications(known):
    rows = table(section(known["md"], "Against the paper: errors after training (Fig. 4)"),
                 "level")
    assert list(rows) == ["BG", "HG1", "HG2"]
    for level, row in rows.items():
        per_rep = [_level(level, r) for r in (0, 1)]
        s = known["summary"]["levels"][level]
        assert shows_mean_sd(row["final RMS (rad), ours"], statistics.fmean(per_rep),
                             _sd(per_rep))
        assert shows_mean_sd(row["final RMS (rad), ours"], s["final_rms"]["mean"],
                             s["final_rms"]["sd"])
        assert shows_mean_sd(row["average RMS (rad), ours"], s["average_rms"]["mean"],
                             s["average_rms"]["sd"])
        assert shows(row["average RMS (rad), ours"].split("±")[0],
                     statistics.fmean(per_rep) * AVERAGE)
        assert row["final, paper"] == f"{PAPER[level]:.2f}"
        assert row["average, paper"] == "not reported"
        assert row["replications"] == str(known["summary"]["replications_completed"]) == "2"


def test_the_verdict_counts_the_words_learned_per_level_under_the_joint_rule(known):
    """CLOSE_RIGHT_ARM and GRAB have every joint within 0.1 rad in both replications; the
    others have a joint beyond it in both (CLOSE_LEFT_ARM within on the RMS)."""
    text = section(known["md"], "Did the robot learn its words?")
    assert paragraph(text, "**2 of 5") == (
        "**2 of 5 words learned** in every replication: BG 1 of 3, HG1 1 of 1 and HG2 0 of 1. "
        "A word is learned when every one of its 8 driven joints ends within 0.1 rad of the "
        "demonstrator's at the action's last step (the paper does not define success).")
    badges = [line for line in text.splitlines() if line.startswith("- ")]
    learned = {w: all(r["words"][w]["success"] for r in known["results"]) for w in WORDS}
    assert [line.split("**")[1] for line in badges] == WORDS
    for line in badges:
        word = line.split("**")[1]
        assert line.startswith("- ✓" if learned[word] else "- ✗"), line
        level, final = line.split("** ")[1].split(" · ")
        assert level == known["summary"]["words"][word]["level"]
        assert shows(final.removesuffix(" rad"), known["summary"]["words"][word]["final_rms"])


def test_the_departure_from_the_paper_counts_the_composite_words_that_succeed(known):
    text = section(known["md"], "Against the paper: errors after training (Fig. 4)")
    assert ("**Where this run departs from the paper, and why:**\n- Only 1 of 2 words learned by "
            "description succeed (`curriculum.transfer = \"merge\"`, `sim.motor = \"servo\"`)."
            ) in text


def test_the_paper_sentence_quotes_the_means_their_differences_and_their_order(known):
    text = paragraph(section(known["md"], "Against the paper: errors after training (Fig. 4)"),
                     "Final error after training:")
    means = {lv: statistics.fmean(_level(lv, r) for r in (0, 1)) for lv in LEVELS}
    m = re.match(r"Final error after training: BG (\S+), HG1 (\S+) and HG2 (\S+) rad; ours "
                 r"minus the paper's: BG (\S+), HG1 (\S+) and HG2 (\S+)\. The levels are "
                 r"ordered (.+), as in the paper \(HG1 < BG < HG2\)\. The average error is "
                 r"above the final at (\d) of 3 levels \(average − final: BG (\S+), HG1 (\S+) "
                 r"and HG2 (\S+)\); the paper reports it above at every level and more so at "
                 r"higher levels, and here the gap does not grow with the level\.$", text)
    assert m, text
    got = m.groups()
    for i, lv in enumerate(LEVELS):
        assert shows(got[i], means[lv])
        assert shows(got[3 + i], means[lv] - PAPER[lv]) and got[3 + i][0] in "+-"
        assert shows(got[8 + i], means[lv] * AVERAGE - means[lv])
    assert got[6] == " < ".join(sorted(LEVELS, key=means.get)) == "HG1 < BG < HG2"
    assert got[7] == "0"  # each action's error grows, so the average is below the final


def test_the_report_says_its_values_agree_with_the_summary(known):
    text = paragraph(section(known["md"], "Each word at test"), "The level values")
    m = re.search(r"agree with the runner's `summary.json` \(largest difference (\S+) rad\)",
                  text)
    assert m and float(m.group(1)) < 1e-6


def test_each_words_success_is_the_share_of_replications_within_the_tolerance_on_every_joint(
        known):
    rows = table(section(known["md"], "Each word at test"), "word")
    assert list(rows) == WORDS
    want = {"CLOSE_LEFT_ARM": "0 %", "CLOSE_RIGHT_ARM": "100 %", "MOVE_FORWARD": "0 %",
            "GRAB": "100 %", "CARRY": "0 %"}
    for word, row in rows.items():
        assert row["success"] == want[word], word
        runner = [r["words"][word]["success"] for r in known["results"]]
        assert row["success"] == f"{100 * statistics.fmean(runner):.0f} %"
        finals = [_final(word, r) for r in (0, 1)]
        assert shows_mean_sd(row["final RMS (rad)"], statistics.fmean(finals), _sd(finals))
        averages = [r["words"][word]["average_rms"] for r in known["results"]]
        assert shows_mean_sd(row["average RMS (rad)"], statistics.fmean(averages),
                             _sd(averages))
        assert row["level"] == known["summary"]["words"][word]["level"]


def test_the_word_sentence_counts_the_words_always_executed_and_names_the_worst(known):
    text = paragraph(section(known["md"], "Each word at test"), "2 of 5 words")
    finals = [_final("CARRY", r) for r in (0, 1)]
    m = re.fullmatch(r"2 of 5 words were executed successfully in every replication; the word "
                     r"with the largest final error is CARRY \((.+) rad\)\.", text)
    assert m and shows_mean_sd(m.group(1), statistics.fmean(finals), _sd(finals))


# ------------------------------------------------------------------ the excess
def _excess(word: str, rep: int, m: str) -> tuple[float, float]:
    key = {"final": 1.0, "average": AVERAGE}[m]
    observed = _final(word, rep) * key
    predicted = math.sqrt(sum((_final(p, rep) * key) ** 2 for p in PAPER_WORDS[word]))
    return observed, predicted


def test_the_excess_table_is_observed_minus_the_quadrature_sum_of_the_defining_words(known):
    text = section(known["md"], "Transfer excess: composite words against their defining words")
    rows = table(text, "word")
    assert list(rows) == ["GRAB", "CARRY"]
    for word, row in rows.items():
        assert row["definition"] == " and ".join(PAPER_WORDS[word])
        for m in ("final", "average"):
            obs, pred = zip(*(_excess(word, r, m) for r in (0, 1)), strict=True)
            exc = [o - p for o, p in zip(obs, pred, strict=True)]
            assert shows_mean_sd(row[m], statistics.fmean(obs), _sd(obs)), (word, m)
            assert shows_mean_sd(row[f"{m} predicted"], statistics.fmean(pred), _sd(pred))
            assert shows_mean_sd(row[f"{m} excess"], statistics.fmean(exc), _sd(exc))
    levels = table(text, "level")
    assert list(levels) == ["HG1", "HG2"]
    for level, word in (("HG1", "GRAB"), ("HG2", "CARRY")):
        for m in ("final", "average"):
            exc = [o - p for o, p in (_excess(word, r, m) for r in (0, 1))]
            assert shows_mean_sd(levels[level][f"{m} excess (rad)"], statistics.fmean(exc),
                                 _sd(exc))


def test_the_excess_sentence_quotes_the_levels_and_judges_the_trend(known):
    text = paragraph(section(known["md"], "Transfer excess: composite words against their "
                                          "defining words"), "Observed minus predicted")
    exc = {(w, m): statistics.fmean(o - p for o, p in (_excess(w, r, m) for r in (0, 1)))
           for w in ("GRAB", "CARRY") for m in ("final", "average")}
    m = re.fullmatch(r"Observed minus predicted error, mean over each level's composite words: "
                     r"HG1 final (\S+) rad, average (\S+); HG2 final (\S+) rad, average (\S+)\. "
                     r"At HG2 the average excess is (\S+) % of the observed average error; the "
                     r"rest is what the defining words predict\. The final excess grows with "
                     r"the level and the average excess grows with the level, so this run "
                     r"supports the claim that a less directly grounded word is executed less "
                     r"well beyond what its joint count alone predicts\.", text)
    assert m, text
    g = m.groups()
    assert shows(g[0], exc["GRAB", "final"]) and shows(g[1], exc["GRAB", "average"])
    assert shows(g[2], exc["CARRY", "final"]) and shows(g[3], exc["CARRY", "average"])
    observed = statistics.fmean(_final("CARRY", r) * AVERAGE for r in (0, 1))
    assert shows(g[4], 100 * exc["CARRY", "average"] / observed)


# ------------------------------------------------------------------ the curves
def test_the_curve_sentence_follows_each_level_from_its_first_epoch_to_the_test(known):
    """Every training error is the test error x (7 - epoch): a level's curve is its test mean
    (summary.json) x 7 - epoch."""
    text = paragraph(section(known["md"], "Posture error over training"), "BG words go from")
    s = known["summary"]["levels"]
    parts = []
    for level, first in (("BG", 0), ("HG1", 2), ("HG2", 4)):
        mean = s[level]["final_rms"]["mean"]
        m = re.search(rf"{level} words go from (\S+) rad final error at their first epoch "
                      rf"\({first}\) to (\S+) at epoch 5 and (\S+) at test", text)
        assert m, (level, text)
        assert shows(m.group(1), mean * (7 - first)) and shows(m.group(2), mean * 2)
        assert shows(m.group(3), mean)
        parts.append(m.group(0))
    assert text == "; ".join(parts) + (". At the last training epoch the average error is above "
                                       "the final for 0 of 3 levels.")


def test_the_word_curve_sentence_names_the_best_and_worst_word_of_the_last_epoch(known):
    text = paragraph(section(known["md"], "Posture error over training"),
                     "At the last training epoch (5)")
    words = known["summary"]["words"]
    best, worst = (min(words, key=lambda w: words[w]["final_rms"]),
                   max(words, key=lambda w: words[w]["final_rms"]))
    m = re.fullmatch(r"At the last training epoch \(5\) the best-imitated word is (\w+) \((\S+) "
                     r"rad final\) and the worst (\w+) \((\S+)\); the per-word spread at that "
                     r"epoch spans a factor (\S+)\.", text)
    assert m and (m.group(1), m.group(3)) == (best, worst) == ("GRAB", "CARRY")
    assert shows(m.group(2), 2 * words[best]["final_rms"])
    assert shows(m.group(4), 2 * words[worst]["final_rms"])
    assert shows(m.group(5), words[worst]["final_rms"] / words[best]["final_rms"])


def test_the_check_sentence_counts_the_runners_trial_rows(known):
    text = paragraph(section(known["md"], "Posture error over training"), "All values")
    trials = sum(len(read_log(known["run"] / f"rep-00{i}.mcap").trials) for i in range(2))
    m = re.search(r"Of (\d+) scored trials, (\d+) have a /trial row from the runner, and the "
                  r"two agree to within (\S+) rad\.$", text)
    assert m and int(m.group(1)) == int(m.group(2)) == trials == 58
    assert float(m.group(3)) < 1e-6


def test_the_header_counts_the_logs_the_replications_that_reached_the_test_and_the_steps(
        known):
    steps = sum(len(read_log(known["run"] / f"rep-00{i}.mcap").steps) for i in range(2))
    head = known["md"].split("\n## ")[0]
    assert (f"`{known['run']}`: a run folder, complete; 2 replications analysed, 2 reached the "
            f"test; {steps:,} logged steps; epochs BG 2, HG1 2, HG2 2.") in head


def test_the_config_table_is_the_logs_config(known):
    rows = table(section(known["md"], "Configuration, lexicon and provenance"), "setting")
    assert {k: v["value"] for k, v in rows.items()} == {
        "seed": "0", "replications (config)": "2", "epochs per stage": "BG 2, HG1 2, HG2 2",
        "steps per action": "4", "learning rate BG / HG": "0.05 / 0.01",
        "imitation α, β": "?, ?", "grounding transfer": "merge",
        "HG2 rehearses BG and HG1": "true",
        "architecture": "modular (8 hidden units, modules of 2)",
        "success tolerance": "0.1 rad", "`sim.motor`": "servo"}
    words = table(section(known["md"], "Configuration, lexicon and provenance"), "word")
    assert {w: (r["level"], r["definition"]) for w, r in words.items()} == {
        "CLOSE_LEFT_ARM": ("BG", "basic (imitation)"),
        "CLOSE_RIGHT_ARM": ("BG", "basic (imitation)"),
        "MOVE_FORWARD": ("BG", "basic (imitation)"),
        "GRAB": ("HG1", "CLOSE_LEFT_ARM and CLOSE_RIGHT_ARM"),
        "CARRY": ("HG2", "GRAB and MOVE_FORWARD")}


# ------------------------------------------------------------------ the hidden-unit studies
def test_the_hidden_sentence_quotes_the_mean_activation_and_the_sd_before_and_after_aligning(
        known):
    text = paragraph(section(known["md"], "Hidden activation of each word at test"),
                     "The mean |activation|")
    mean_abs = np.mean(np.abs([TEST_HIDDEN[w] for w in WORDS]))
    raw = np.mean([abs(a - b) / math.sqrt(2) for w in WORDS
                   for a, b in zip(relabelled_hidden(w, 0), relabelled_hidden(w, 1), strict=True)])
    m = re.fullmatch(r"The mean \|activation\| over words and units is (\S+); aligning the units "
                     r"brings a unit's sd across replications from (\S+) to (\S+) on average: "
                     r"what remains is how much the networks' codes for the same word really "
                     r"differ\.", text)
    assert m and shows(m.group(1), mean_abs) and shows(m.group(2), raw)
    assert m.group(3) == "0.00"


def _sim(a, b) -> float:
    return 1 - math.dist(a, b) / (2 * math.sqrt(len(a)))


def _module(word: str, m: int) -> list[float]:
    return TEST_HIDDEN[word][2 * m: 2 * m + 2]


# per composite word: (module, driver, other, baseline words) of each driven module
DRIVEN = {"GRAB": [(0, "CLOSE_LEFT_ARM", "CLOSE_RIGHT_ARM", ["MOVE_FORWARD", "CARRY"]),
                   (1, "CLOSE_RIGHT_ARM", "CLOSE_LEFT_ARM", ["MOVE_FORWARD", "CARRY"])],
          "CARRY": [(0, "GRAB", "MOVE_FORWARD", WORDS[:2]), (1, "GRAB", "MOVE_FORWARD", WORDS[:2]),
                    (3, "MOVE_FORWARD", "GRAB", WORDS[:2])]}


def _signature(word: str) -> tuple[list[float], list[float], list[float], list[bool]]:
    """Per driven module: similarity to the driver, to the other part, the baseline, and
    whether the driver is the nearest lower-level word."""
    drv, oth, base, near = [], [], [], []
    for m, driver, other, outside in DRIVEN[word]:
        mine = _module(word, m)
        drv.append(_sim(mine, _module(driver, m)))
        oth.append(_sim(mine, _module(other, m)))
        base.append(statistics.fmean(_sim(mine, _module(o, m)) for o in outside))
        lower = [w for w in WORDS[:WORDS.index(word)] if w != word]
        near.append(max(lower, key=lambda w, m=m: _sim(mine, _module(w, m))) == driver)
    return drv, oth, base, near


def test_the_signature_table_scores_each_composite_word_over_its_driven_modules(known):
    text = section(known["md"], "Grounding-transfer signature")
    rows = table(text, "word")
    assert list(rows) == ["GRAB", "CARRY"]
    for word, row in rows.items():
        drv, _, base, near = _signature(word)
        assert shows_mean_sd(row["score"], statistics.fmean(drv), 0.0)
        assert shows_mean_sd(row["margin over baseline"],
                             statistics.fmean(d - b for d, b in zip(drv, base, strict=True)),
                             0.0)
        assert row["driver nearest"] == f"{100 * statistics.fmean(near):.0f} %"
    assert rows["GRAB"]["driver nearest"] == "100 %" and rows["CARRY"]["driver nearest"] == "33 %"
    assert ("Drivers (module ← defining word, most replications): GRAB: left arm ← "
            "CLOSE_LEFT_ARM, right arm ← CLOSE_RIGHT_ARM; CARRY: left arm ← GRAB, right arm ← "
            "GRAB, wheels ← MOVE_FORWARD.") in text


def test_the_signature_sentence_averages_over_the_driven_modules(known):
    text = paragraph(section(known["md"], "Grounding-transfer signature"), "On the modules")
    rows = [x for w in DRIVEN for x in zip(*_signature(w), strict=True)]
    margins = [statistics.fmean(d - b for d, _, b, _ in zip(*_signature(w), strict=True))
               for w in DRIVEN]
    scores = {w: statistics.fmean(_signature(w)[0]) for w in DRIVEN}
    m = re.fullmatch(r"On the modules a definition drives, a composite word's hidden pattern has "
                     r"similarity (\S+) to its driver's, against (\S+) to the other defining "
                     r"word's and (\S+) to unrelated words' \(margin (\S+)\); the driver is the "
                     r"nearest lower-level word on (\d+) % of them\. Strongest signature: GRAB "
                     r"\((\S+)\); weakest: CARRY \((\S+)\)\.", text)
    assert m, text
    g = m.groups()
    assert shows(g[0], statistics.fmean(r[0] for r in rows))
    assert shows(g[1], statistics.fmean(r[1] for r in rows))
    assert shows(g[2], statistics.fmean(r[2] for r in rows))
    assert shows(g[3], statistics.fmean(margins)) and g[3][0] == "+"
    assert g[4] == f"{100 * statistics.fmean(r[3] for r in rows):.0f}" == "60"
    assert shows(g[5], scores["GRAB"]) and shows(g[6], scores["CARRY"])


def test_the_categorical_table_halves_the_dispersion_every_epoch_at_constant_separation(known):
    """Within: s of each stage's first and last epoch; between: the mean of 0.3 |i - j| over
    the stage's words (3 in BG: 0.4; 4 in HG1: 0.5; 5 in HG2: 0.6)."""
    text = section(known["md"], "Categorical perception over training")
    rows = table(text, "stage")
    between = {"BG": 0.4, "HG1": 0.5, "HG2": 0.6}
    for i, (stage, row) in enumerate(rows.items()):
        assert stage == ("BG", "HG1", "HG2")[i]
        assert shows_mean_sd(row["within, start"], spread(2 * i), 0.0)
        assert shows_mean_sd(row["within, end"], spread(2 * i + 1), 0.0)
        assert shows_mean_sd(row["between, start"], between[stage], 0.0)
        assert shows_mean_sd(row["between, end"], between[stage], 0.0)
        assert shows_mean_sd(row["compression (end/start)"], 0.5, 0.0)
        assert shows_mean_sd(row["separation (end/start)"], 1.0, 0.0)
    text = paragraph(text, "From the first to the last epoch")
    assert text == ("From the first to the last epoch of each stage, " + "; ".join(
        f"in {s} the within-word dispersion changes ×0.5 and the between-word separation "
        "×1.00" for s in ("BG", "HG1", "HG2")) + ". Basic grounding thus shows not the full "
        "categorical-perception effect (compression within and separation between).")


def test_the_pca_sentence_quotes_the_variance_in_the_plane_and_the_separation(known):
    """All the variance lies in the plane of units 0 and 7: 100 %.  Early: 5 word centres,
    mean pairwise distance 0.6, each word spread s of its first epoch (BG words 0.4, GRAB
    0.1, CARRY 0.025): ratio 0.6 / 0.265; late: every word's s of epoch 5."""
    text = section(known["md"], "Hidden space early vs late (PCA)")
    early = 0.6 / statistics.fmean([spread(0)] * 3 + [spread(2), spread(4)])
    late = 0.6 / spread(5)
    m = re.search(r"The first two components explain (\d+) % of the variance \(range (\d+)–(\d+)"
                  r" % over 2 replications\); the separation ratio \(between-centroid / "
                  r"within-word distance\) in the plane goes from (\S+) ± (\S+) early to (\S+) ± "
                  r"(\S+) late, mean ± sd over replications\.", text)
    assert m, text
    assert m.group(1) == m.group(2) == m.group(3) == "100"
    assert shows(m.group(4), early) and shows(m.group(6), late)
    assert float(m.group(5)) == 0 and float(m.group(7)) == 0


def test_the_module_sentence_counts_the_modules_each_level_uses(known):
    text = paragraph(section(known["md"], "Module activity by level (synthetic brain imaging)"),
                     "A word uses")
    drive = {lv: [statistics.fmean(abs(x) for w in ws for x in TEST_OUTPUT[w][2 * m:2 * m + 2])
                  for m in range(4)] for lv, ws in LEVELS.items()}
    names = ["left arm", "right arm", "lifts", "wheels"]
    tops = [f"{lv}: {names[int(np.argmax(d))]}" for lv, d in drive.items()]
    assert text == (f"A word uses on average BG 1.0 ± 0.0, HG1 2.0 ± 0.0 and HG2 3.0 ± 0.0 "
                    f"modules (mean ± sd over replications); the most driven module is "
                    f"{tops[0]}, {tops[1]} and {tops[2]}.")


def test_the_parquet_tables_hold_what_the_report_prints(known):
    words = pl.read_parquet(known["out"] / "test_words.parquet")
    assert words["success_mean"].to_list() == [0.0, 1.0, 0.0, 1.0, 0.0]
    levels = pl.read_parquet(known["out"] / "fig4_levels.parquet")
    for r in levels.iter_rows(named=True):
        assert r["final_mean"] == pytest.approx(r["summary_final_mean"], abs=1e-7)


# ------------------------------------------------------------------ the edge cases of real runs
def _report(tmp_path, plan: Plan, **kw):
    run = write_known_run(tmp_path / "run", plan, known_act, **kw)
    out = undrawn_report(run)
    return run, (out / "report.md").read_text()


@pytest.fixture(scope="module")
def stopped(tmp_path_factory):
    """Three replications: 1 stopped (Ctrl-C) after 2 of its 5 test words, 2 in HG1's first
    epoch after its 4th trial."""
    return _report(tmp_path_factory.mktemp("stopped"), Plan(replications=3),
                   stopped={1: ("TEST", 0, 1), 2: ("HG1", 0, 3)})


def test_a_replication_stopped_in_its_test_is_left_out_as_the_summary_leaves_it_out(stopped):
    """Replication 1's BG mean would be over 2 of the 3 basic words: the report's test
    numbers are replication 0's, as summary.json's are."""
    run, md = stopped
    summary = json.loads((run / "summary.json").read_text())
    assert summary["replications_completed"] == 1
    assert ("Replication 1's test was cut short (2 of 5 words tested): it is left out of the "
            "test-stage tables and studies, as summary.json leaves it out.") in md
    assert "Replication 2's test" not in md  # it never reached the test
    assert "3 replications analysed, 1 reached the test" in md
    text = section(md, "Against the paper: errors after training (Fig. 4)")
    for level, row in table(text, "level").items():
        assert row["replications"] == "1"
        assert shows_mean_sd(row["final RMS (rad), ours"], _level(level, 0), None)
        assert shows(row["final RMS (rad), ours"],
                     summary["levels"][level]["final_rms"]["mean"])
    words_section = section(md, "Each word at test")
    assert "agree with the runner's `summary.json`" in paragraph(words_section,
                                                                 "The level values")
    words = table(words_section, "word")
    assert all(shows_mean_sd(words[w]["final RMS (rad)"], _final(w, 0), None) for w in WORDS)
    hidden = section(md, "Hidden activation of each word at test")
    assert "aligning the units" not in hidden  # one replication: no spread to align away


def test_the_curves_count_the_replications_that_reached_each_epoch(stopped):
    run, _ = stopped
    curves = pl.read_parquet(run / "report" / "curves_levels.parquet")
    bg = curves.filter(pl.col("level") == 0).sort("global_epoch")
    assert bg["n_replications"].to_list() == [3, 3, 3, 2, 2, 2, 1]


def test_a_sessions_partial_test_is_its_test(tmp_path):
    """A `grounding talk` log's tests are the words the operator asked for: two of five is not
    a test cut short."""
    from dataclasses import replace

    from grounding.analysis import collect, frames
    from grounding.analysis.source import open_run

    run = write_known_run(tmp_path / "run", Plan(), known_act, stopped={0: ("TEST", 0, 1)})
    opened = open_run(run)
    (f,) = frames.replication_frames(opened, collect.STEP_COLUMNS)
    assert collect.reduce_replication(f, opened).test_states.height == 0
    opened.meta = replace(opened.meta, session=True)
    partial = collect.reduce_replication(f, opened)
    assert partial.test_states.height == 2 and partial.notes == []
    assert partial.scored.filter(pl.col("stage") == 3).height == 2


@pytest.fixture(scope="module")
def single(tmp_path_factory):
    """One replication, HG2 without rehearsal."""
    return _report(tmp_path_factory.mktemp("single"), Plan(replications=1,
                                                           rehearse_in_hg2=False))


def test_a_single_replication_prints_no_spread(single):
    _, md = single
    text = section(md, "Against the paper: errors after training (Fig. 4)")
    for level, row in table(text, "level").items():
        assert "±" not in row["final RMS (rad), ours"] and row["replications"] == "1"
        assert shows(row["final RMS (rad), ours"], _level(level, 0))
    pca = section(md, "Hidden space early vs late (PCA)")
    assert "(one replication)" in pca and "mean ± sd over replications" not in pca


def test_a_word_never_rehearsed_in_hg2_ends_its_curve_in_hg1(single):
    """rehearse_in_hg2 = false: the basic and HG1 words' last scored epoch is 3; in HG2 only
    CARRY is taught, but its recalls make GRAB and MOVE_FORWARD the input too, so HG2's
    between distance is over those three centres (0.6, 0.9, 1.2: mean 0.4)."""
    run, md = single
    words = pl.read_parquet(run / "report" / "curves_words.parquet").filter(pl.col("stage") < 3)
    last = dict(words.group_by("word_name").agg(pl.col("global_epoch").max()).iter_rows())
    assert last == {"CLOSE_LEFT_ARM": 3, "CLOSE_RIGHT_ARM": 3, "MOVE_FORWARD": 3, "GRAB": 3,
                    "CARRY": 5}
    stages = table(section(md, "Categorical perception over training"), "stage")
    assert shows(stages["HG2"]["between, start"], 0.4)
    assert shows(stages["HG2"]["within, start"], spread(4))
    text = paragraph(section(md, "Posture error over training"), "BG words go from")
    bg = _level("BG", 0)
    m = re.search(r"BG words go from (\S+) rad final error at their first epoch \(0\) to (\S+) "
                  r"at epoch 3 and (\S+) at test", text)
    assert m and shows(m.group(1), 7 * bg) and shows(m.group(2), 4 * bg)
    assert shows(m.group(3), bg)
    assert text.endswith("At the last training epoch the average error is above the final for "
                         "0 of 1 levels.")



# ------------------------------------------------------------------ the report's own files
def test_the_files_table_lists_every_file_of_the_report_and_what_it_holds(known):
    rows = table(section(known["md"], "Configuration, lexicon and provenance"), "file")
    assert {name.strip("`"): r["contents"] for name, r in rows.items()} == FILES
    assert set(FILES) == {p.name for p in known["out"].iterdir()}
    html = (known["out"] / "report.html").read_text()
    assert html.startswith("<!DOCTYPE html>") and "<title>Report: run</title>" in html


def test_the_report_explains_its_tables_and_figures_in_its_own_words(known):
    """Every explanation, caption and note of the report (tests/report_text.py) is one of its
    paragraphs, and so is the per-word table's caption with the run's tolerance."""
    paras = {p.strip() for p in known["md"].split("\n\n")}
    missing = [text for text in EXPLANATIONS if text not in paras]
    assert missing == []
    assert ("*Each word at test. Success: every joint within 0.1 rad of the demonstrator's at "
            "the last step (not a paper measure), share of replications.*") in paras
    assert "This run is incomplete or unusual" not in known["md"]  # a complete run: no notes


def test_a_report_is_never_written_over_and_needs_something_to_analyse(known, tmp_path):
    from mcap.opcode import Opcode

    from grounding.core.errors import GroundingError
    from grounding.logging.records import Records

    with pytest.raises(GroundingError, match="exists"):
        write_report(known["run"], known["out"], workers=1)
    empty = write_known_run(tmp_path / "empty", PLAN, known_act,
                            stopped={0: ("BG", 0, 0), 1: ("BG", 0, 0)})
    for i in range(2):  # logs cut before their first chunk: no steps, no trials
        log = empty / f"rep-00{i}.mcap"
        data = log.read_bytes()
        body = next(at for op, at, _ in Records(data) if op == Opcode.CHUNK)
        chunk = body - 9  # the record starts with its opcode and length
        log.write_bytes(data[:chunk])
    with pytest.raises(AnalysisError, match="nothing to analyse"):
        write_report(empty, tmp_path / "out", workers=1)
    assert not (tmp_path / "out").exists()


def test_two_worker_processes_reduce_the_replications_as_one_does(known):
    """The pool (spawned processes, the default for two logs or more) against one process."""
    from grounding.analysis.collect import collect
    from grounding.analysis.source import open_run

    run = open_run(known["run"])
    one, two = collect(run, workers=1), collect(open_run(known["run"]))
    assert [p.replication for p in two.partials] == [0, 1]
    for name in ("scored", "test_states", "word_epochs", "early_late"):
        assert two.cat(name).equals(one.cat(name)), name
    assert two.n_steps == one.n_steps == 328 and two.seconds > 0


def test_a_single_logs_report_goes_beside_it():
    from grounding.analysis.report import default_out
    from grounding.analysis.source import Run

    log = Run(path=Path("/runs/a/talk-003.mcap"), is_folder=False, logs=[], meta=None)
    assert default_out(log) == Path("/runs/a/talk-003-report")
    folder = Run(path=Path("/runs/a"), is_folder=True, logs=[], meta=None)
    assert default_out(folder) == Path("/runs/a/report")


def test_a_feed_forward_report_has_no_trajectory_study(known):
    """The trajectories apply to the recurrent network alone (analysis/studies.py)."""
    assert "Hidden trajectories at test" not in known["md"]
    assert not (known["out"] / "trajectories.png").exists()
