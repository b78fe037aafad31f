"""The lazy scans (analysis/scan.py: scan_run, scan_trials) on a constructed run of known
answers (tests/known_support.py), its logs cut into chunks of a few steps each.

Every count is the curriculum's: a replication logs 24 steps of BG (2 epochs x 3 words x 4
steps), 48 of HG1 (2 x (3 imitations + GRAB's 2 recalls and its transfer)), 72 of HG2 and 20
of the test; its trials number 6, 8, 10 and 5.  The test's hidden codes, the actions' errors
and the log times ((step + 1) x 10 ms) are set by hand.
"""

from __future__ import annotations

import warnings

import numpy as np
import polars as pl
import pytest
from known_support import (
    PAPER_WORDS,
    REPLICATION_SCALE,
    TEST_ERRORS,
    Plan,
    known_act,
    relabelled_hidden,
    rms,
    write_known_log,
    write_known_run,
)
from polars.testing import assert_frame_equal

from grounding.analysis import ScanStats, frames, scan_run, scan_trials
from grounding.analysis.source import open_run
from grounding.logging import schema
from grounding.logging.errors import IncompleteLogWarning

PLAN = Plan(replications=2)
WORDS = list(PAPER_WORDS)
STEPS = {"BG": 24, "HG1": 48, "HG2": 72, "TEST": 20}
TRIALS = {"BG": 6, "HG1": 8, "HG2": 10, "TEST": 5}
FIELDS = [f.name for f in schema.STEP_FIELDS]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return write_known_run(tmp_path_factory.mktemp("scan") / "run", PLAN, known_act,
                           chunk_size=2000)


def test_every_step_of_every_replication_with_its_names_and_counters(run):
    steps = scan_run(run).collect()
    assert steps.height == 2 * sum(STEPS.values())
    assert steps["replication"].to_list() == [0] * 164 + [1] * 164
    assert steps["step"].to_list() == list(range(164)) * 2
    assert steps["log_time_ns"].to_list() == [(s + 1) * 10_000_000 for s in range(164)] * 2
    per_stage = dict(steps.filter(pl.col("replication") == 0).group_by("stage_name").len()
                     .iter_rows())
    assert per_stage == STEPS
    first = steps.row(0, named=True)
    assert (first["stage_name"], first["phase_name"], first["word_name"], first["level"],
            first["global_epoch"]) == ("BG", "imitate", "CLOSE_LEFT_ARM", 0, 0)
    last = steps.row(-1, named=True)
    assert (last["stage_name"], last["phase_name"], last["word_name"], last["level"],
            last["global_epoch"]) == ("TEST", "test", "CARRY", 2, 6)
    assert steps.schema["hidden"] == pl.Array(pl.Float32, 8)
    assert steps.schema["replication"] == pl.Int16 and steps.schema["level"] == pl.Int8
    assert isinstance(steps.schema["word_name"], pl.Enum)


def test_every_column_is_the_eager_readers(run):
    lazy = scan_run(run).collect()
    eager = frames.steps(run, FIELDS)
    assert_frame_equal(lazy.select(eager.columns), eager)


def test_the_test_codes_are_the_ones_set(run):
    stats = ScanStats()
    test = (scan_run(run, stats=stats).filter(pl.col("stage_name") == "TEST")
            .select("replication", "word_name", "hidden").collect())
    assert test.height == 2 * 20 and stats.fields == {"stage", "word", "hidden"}
    for r in test.iter_rows(named=True):
        np.testing.assert_allclose(r["hidden"], relabelled_hidden(r["word_name"],
                                                                  r["replication"]), atol=1e-7)
    assert stats.chunks_read < stats.chunks_total  # the training chunks were skipped


def test_a_key_filter_reads_only_the_chunks_that_can_hold_it(run):
    full = ScanStats()
    scan_run(run, stats=full).select("step").collect()
    stats = ScanStats()
    one = scan_run(run, stats=stats).filter(pl.col("global_epoch") == 3).collect()
    assert one.height == 2 * (STEPS["HG1"] // 2)
    assert set(one["epoch"]) == {1} and set(one["stage"]) == {1}
    assert full.chunks_read == full.chunks_total > 20
    assert stats.chunks_read < full.chunks_read // 3
    assert stats.rows < full.rows // 3


@pytest.mark.parametrize("predicate, count", [
    (pl.col("replication") == 1, 164),
    ((pl.col("stage") == 1) & (pl.col("epoch") == 0), 2 * 24),
    (pl.col("stage_name") == "HG2", 2 * 72),
    (pl.col("global_epoch") >= 5, 2 * (36 + 20)),
    ((pl.col("stage") == 3) & (pl.col("word_name") == "GRAB"), 2 * 4),
    (pl.col("phase_name") == "recall", 2 * (2 * 8 + 2 * 16)),
    ((pl.col("replication") == 0) | (pl.col("stage") == 0), 164 + 24),
])
def test_a_filter_keeps_every_matching_row(run, predicate, count):
    got = scan_run(run).filter(predicate).collect()
    names = [pl.col("stage").replace_strict(dict(enumerate(schema.STAGES)),
                                            return_dtype=pl.String).alias("stage_name"),
             pl.col("phase").replace_strict(dict(enumerate(schema.PHASES)),
                                            return_dtype=pl.String).alias("phase_name")]
    want = frames.steps(run, FIELDS).with_columns(names).filter(predicate).drop(
        "stage_name", "phase_name")
    assert got.height == want.height == count
    assert_frame_equal(got.select(want.columns), want)


def test_a_replication_filter_opens_only_that_replications_log(run):
    stats = ScanStats()
    rows = scan_run(run, stats=stats).filter(pl.col("replication") == 1).select(
        "step").collect()
    assert rows.height == 164 and stats.files_skipped == 1 and stats.files == 1
    none = ScanStats()
    assert scan_run(run, stats=none).filter(pl.col("replication") == 7).collect().height == 0
    assert none.files_skipped == 2 and none.bytes_read == 0


def test_head_stops_after_n_rows(run):
    stats = ScanStats()
    head = scan_run(run, stats=stats).select("step", "replication").head(170).collect()
    assert head["step"].to_list() == list(range(164)) + list(range(6))
    assert head["replication"].to_list() == [0] * 164 + [1] * 6
    assert stats.rows < 2 * 164
    assert scan_run(run).head(3).collect()["step"].to_list() == [0, 1, 2]


def test_the_trials_hold_the_runners_scores(run):
    trials = scan_trials(run).collect()
    assert trials.height == 2 * sum(TRIALS.values())
    assert dict(trials.filter(pl.col("replication") == 1).group_by("stage_name").len()
                .iter_rows()) == TRIALS
    test = trials.filter(pl.col("stage_name") == "TEST")
    for r in test.iter_rows(named=True):
        e = TEST_ERRORS[r["word_name"]] * REPLICATION_SCALE[r["replication"]]
        assert r["final_posture_error"] == pytest.approx(rms(e), abs=1e-6)
        assert r["n_steps"] == 4 and r["phase_name"] == "test"
    carry = trials.filter(pl.col("word_name") == "CARRY", pl.col("stage") == 2)
    assert carry["n_steps"].to_list() == [12] * 4  # two recalls and the transfer
    assert carry["phase_name"].to_list() == ["transfer"] * 4
    assert_frame_equal(trials.select(frames.trials(run).columns), frames.trials(run),
                       check_dtypes=False)
    assert trials["log_time_ns"][0] == 4 * 10_000_000  # written after its 4 steps


def test_an_unfinished_log_is_read_to_its_last_whole_chunk_with_a_warning(tmp_path):
    path = tmp_path / "rep-000.mcap"
    write_known_log(path, PLAN, known_act, chunk_size=2000)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        steps = scan_run(path).select("step").collect()
    assert any(issubclass(w.category, IncompleteLogWarning) and "never finished" in
               str(w.message) for w in caught)
    assert 0 < steps.height < 164
    assert steps["step"].to_list() == list(range(steps.height))


def test_a_talk_sessions_log_is_read_whole_and_filtered(tmp_path):
    """A session's log goes back and forth between the test and teaching: never bisected."""
    path = tmp_path / "talk-000.mcap"
    write_known_log(path, PLAN, known_act, chunk_size=2000, extra={"talk": {"session": "x"}})
    stats = ScanStats()
    test = scan_run(path, stats=stats).filter(pl.col("stage") == 3).collect()
    assert test.height == 20 and stats.chunks_probed == 0
    assert stats.chunks_read == stats.chunks_total


def test_head_opens_the_next_log_only_for_rows_it_still_needs(run):
    one = ScanStats()
    assert scan_run(run, stats=one).select("step").head(164).collect().height == 164
    assert one.files == 1  # the first log held them all
    two = ScanStats()
    got = scan_run(run, stats=two).select("step", "replication").head(165).collect()
    assert got["replication"].to_list()[-2:] == [0, 1] and two.files == 2


def test_head_of_an_unfinished_log_warns_too(tmp_path):
    path = tmp_path / "rep-000.mcap"
    write_known_log(path, PLAN, known_act, chunk_size=2000)
    path.write_bytes(path.read_bytes()[:-200])
    with pytest.warns(IncompleteLogWarning, match="never finished"):
        assert scan_run(path).head(5).collect().height == 5


def test_the_trial_scan_counts_what_it_reads(run):
    stats = ScanStats()
    scan_trials(run, stats=stats).select("stage").collect()
    assert stats.files == 2 and stats.rows == 2 * sum(TRIALS.values()) and stats.bytes_read > 0
    assert stats.fields == {"stage"}


def test_a_scan_checks_crcs_only_when_asked(tmp_path):
    """A chunk's stored CRC changed, its data intact: read as it is by default, refused with
    ``verify_crc``."""
    from mcap.opcode import Opcode

    from grounding.logging.errors import LogFormatError
    from grounding.logging.records import Records

    path = tmp_path / "rep-000.mcap"
    write_known_log(path, PLAN, known_act, chunk_size=2000)
    data = bytearray(path.read_bytes())
    # a chunk of steps and one of trials (the writer's first holds the robot); a CRC follows
    # the start and end times and the uncompressed size
    for body in [at for op, at, _ in Records(data) if op == Opcode.CHUNK][1:3]:
        crc = body + 24
        data[crc:crc + 4] = bytes(b ^ 0xFF for b in data[crc:crc + 4])
    path.write_bytes(bytes(data))
    run = open_run(path, verify=False)  # the data section's own CRC is not checked either
    for scan in (scan_run, scan_trials):
        assert scan(run).select("stage").collect().height > 0
        with pytest.raises(LogFormatError, match="CRC"):
            scan(run, verify_crc=True).select("stage").collect()


def test_a_count_needs_no_column_and_the_first_epoch_is_a_key_like_any(run):
    assert scan_run(run).select(pl.len()).collect().item() == 2 * 164
    assert scan_trials(run).select(pl.len()).collect().item() == 2 * 29
    stats = ScanStats()
    first = scan_run(run, stats=stats).filter(pl.col("stage") == 0, pl.col("epoch") == 0)
    assert first.select(pl.len()).collect().item() == 2 * 12  # 3 imitations of 4 steps
    assert stats.files == 2 and stats.files_skipped == 0


def test_the_eager_frames_take_an_opened_run_too(run):
    opened = open_run(run)
    assert frames.steps(opened, ["hidden"]).height == 2 * 164
    assert frames.trials(opened).height == 2 * 29
