"""The lazy scans: the same rows and columns as the eager reader, and only the work a query
needs (fields decoded, chunks read, files opened, rows before a limit)."""

import warnings

import numpy as np
import polars as pl
import pytest
from polars.testing import assert_frame_equal
from scan_support import rechunk, rechunk_run

from grounding.analysis import ScanStats, frames, scan_run, scan_trials
from grounding.analysis.errors import AnalysisError
from grounding.analysis.frames import lookup
from grounding.analysis.scan import conjuncts
from grounding.analysis.source import open_run
from grounding.core.names import PHASES, STAGES
from grounding.logging import cdr, message_records, schema
from grounding.logging.chunk_rows import gathered
from grounding.logging.errors import IncompleteLogWarning, LogFormatError
from grounding.logging.reader import read_log
from grounding.logging.selective import batches as batches_of

FIELDS = [f.name for f in schema.STEP_FIELDS]
TEST = schema.STAGE_CODE["TEST"]


@pytest.fixture(scope="module")
def chunked(logged_smoke, tmp_path_factory):
    """The smoke run with its logs in ~20 kB chunks (~55 steps each): dozens of chunks."""
    return rechunk_run(logged_smoke, tmp_path_factory.mktemp("chunked") / "run")


def eager_steps(path) -> pl.DataFrame:
    """What the eager path gives: read_log, then frames' columns, plus the log times."""
    run = open_run(path)
    parts = []
    for ref in run.logs:
        log = read_log(ref.path)
        frame = frames.step_frame(log, run.meta, ref.replication, FIELDS)
        parts.append(frame.with_columns(
            log_time_ns=pl.Series(log.step_log_time_ns.astype(np.int64)),
            stage_name=pl.Series([STAGES[s] for s in log.steps["stage"]],
                                 dtype=pl.Enum(STAGES))))
    return pl.concat(parts)


def eager_trials(path) -> pl.DataFrame:
    run = open_run(path)
    parts = []
    for ref in run.logs:
        log = read_log(ref.path)
        parts.append(frames.trial_frame(log, run.meta, ref.replication).with_columns(
            log_time_ns=pl.Series(log.trial_log_time_ns.astype(np.int64))))
    return pl.concat(parts)


def _sizes(run) -> int:
    return sum(p.stat().st_size for p in run.glob("*.mcap"))


@pytest.mark.parametrize("which", ["logged_smoke", "chunked"])
def test_every_column_equals_the_eager_reader(which, request):
    run = request.getfixturevalue(which)
    lazy = scan_run(run)
    got = lazy.collect()
    assert got.schema == lazy.collect_schema()
    eager = eager_steps(run)
    assert got.height == eager.height > 0
    assert_frame_equal(got.select(eager.columns), eager)
    assert got["phase_name"].cast(pl.String).to_list() == [PHASES[p] for p in got["phase"]]
    assert got.schema["hidden"] == pl.Array(pl.Float32, schema.N_HIDDEN)
    assert sorted(got["replication"].unique()) == [0, 1]


@pytest.mark.parametrize("which", ["logged_smoke", "chunked"])
def test_trials_equal_the_eager_reader(which, request):
    run = request.getfixturevalue(which)
    got = scan_trials(run).collect()
    eager = eager_trials(run)
    assert_frame_equal(got.select(eager.columns), eager)
    assert got.schema["n_steps"] == pl.UInt32 and got["stage_name"].dtype == pl.Enum(STAGES)


@pytest.mark.parametrize(("query", "decoded"), [
    (lambda lf: lf.select("hidden"), {"hidden"}),
    (lambda lf: lf.filter(pl.col("stage") == TEST).select("hidden"), {"hidden", "stage"}),
    (lambda lf: lf.select("word_name", "level"), {"word"}),
    (lambda lf: lf.select("global_epoch", "log_time_ns"), {"stage", "epoch", "log_time"}),
    (lambda lf: lf.select(pl.len()), {"stage"}),  # one small field, for the height
])
def test_projection_decodes_only_the_fields_asked_for(chunked, query, decoded):
    stats = ScanStats()
    out = query(scan_run(chunked, stats=stats)).collect()
    assert out.height > 0
    assert stats.fields == decoded


def test_a_stage_filter_reads_a_few_chunks(chunked):
    stats = ScanStats()
    got = scan_run(chunked, stats=stats).filter(pl.col("stage") == TEST).select(
        "replication", "word", "hidden").collect()
    eager = eager_steps(chunked).filter(pl.col("stage") == TEST)
    assert_frame_equal(got, eager.select(got.columns))
    assert stats.files == 2 and stats.chunks_probed > 0
    assert stats.chunks_read * 5 < stats.chunks_total, stats
    assert stats.bytes_read * 2 < _sizes(chunked), stats  # small chunks: a probe reads most


def test_a_stage_filter_on_trials_reads_a_few_chunks(chunked):
    stats = ScanStats()
    got = scan_trials(chunked, stats=stats).filter(pl.col("stage_name") == "HG2").collect()
    eager = eager_trials(chunked).filter(pl.col("stage") == 2)
    assert_frame_equal(got.select(eager.columns), eager)
    assert 0 < stats.chunks_read * 2 < stats.chunks_total, stats


KEY_PREDICATES = [
    pl.col("stage_name") == "HG1",
    pl.col("epoch") == 1,
    pl.col("global_epoch").is_between(1, 3),
    pl.col("stage").is_in([0, TEST]),
    (pl.col("stage") == 2) & (pl.col("word") == 9),
    (pl.col("replication") == 1) & (pl.col("stage") == 0) & (pl.col("trial_step") < 3),
    ~(pl.col("stage") == 1) | (pl.col("epoch") > 0),
    pl.col("posture_error") > 0.2,  # no key column: every chunk, rows filtered exactly
]


@pytest.mark.parametrize("predicate", KEY_PREDICATES, ids=str)
def test_pushdown_keeps_every_matching_row(chunked, predicate):
    stats = ScanStats()
    got = scan_run(chunked, stats=stats).filter(predicate).select(
        "replication", "step", "stage", "epoch", "word", "posture_error").collect()
    eager = eager_steps(chunked).filter(predicate).select(got.columns)
    assert got.height == eager.height > 0
    assert_frame_equal(got, eager)
    assert stats.chunks_read <= stats.chunks_total


def test_a_replication_filter_skips_files(chunked):
    stats = ScanStats()
    got = scan_run(chunked, stats=stats).filter(pl.col("replication") == 1).select(
        pl.len()).collect().item()
    assert got == len(read_log(chunked / "rep-001.mcap").steps)
    assert (stats.files, stats.files_skipped) == (1, 1)
    trials = scan_trials(chunked, stats=(s := ScanStats())).filter(
        pl.col("replication") == 5).collect()
    assert trials.height == 0 and s.files == 0 and s.bytes_read == 0


def test_n_rows_stops_early(chunked):
    stats = ScanStats()
    got = scan_run(chunked, stats=stats).head(40).collect()
    assert_frame_equal(got.select(FIELDS), eager_steps(chunked).head(40).select(FIELDS))
    assert stats.files == 1 and stats.chunks_read == 1 and stats.rows == 40


def test_batches_are_at_most_batch_size():
    rows = schema.empty_trials(1000)
    rows["first_step"] = np.arange(1000)
    records = message_records.records(cdr.gather(cdr.TRIAL_LAYOUT), 1, 2, 0,
                                      np.arange(1000, dtype=np.uint64), rows)
    starts = np.arange(1000) * records.shape[1]
    blocks = [gathered(records.reshape(-1), starts[a:b], cdr.TRIAL_LAYOUT)
              for a, b in ((0, 7), (7, 400), (400, 401), (401, 1000))]
    for size, limit in ((64, None), (1000, None), (1, 5), (300, 650)):
        stats = ScanStats()
        batches = list(batches_of(iter(blocks), ["first_step", "log_time"], size, limit, stats))
        assert all(0 < len(b["first_step"]) <= size for b in batches)
        for name in ("first_step", "log_time"):
            got = np.concatenate([b[name] for b in batches])
            assert got.tolist() == list(range(1000))[:limit]
        assert stats.rows == len(range(1000)[:limit])


def test_conjuncts_split_only_a_top_level_and():
    a, b, c = pl.col("stage") == 1, pl.col("epoch") > 2, pl.col("word") == 3
    assert [str(t) for t in conjuncts(a & b & c)] == [str(a), str(b), str(c)]
    assert len(conjuncts(a | b)) == 1 and len(conjuncts(~(a & b))) == 1


def test_an_unfinished_log_reads_to_its_last_complete_chunk(chunked, tmp_path):
    data = (chunked / "rep-000.mcap").read_bytes()
    cut = tmp_path / "rep-000.mcap"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    with pytest.warns(IncompleteLogWarning, match="never finished"):
        log = read_log(cut)
    assert 0 < len(log.steps) < len(read_log(chunked / "rep-000.mcap").steps)
    with pytest.warns(IncompleteLogWarning, match="never finished"):
        got = scan_run(cut).select(FIELDS).collect()
    assert got.height == len(log.steps)
    assert_frame_equal(got, pl.DataFrame({f: log.steps[f] for f in FIELDS}))
    with pytest.warns(IncompleteLogWarning):
        trials = scan_trials(cut).collect()
    assert trials["first_step"].to_list() == log.trials["first_step"].tolist()
    stats = ScanStats()
    with pytest.warns(IncompleteLogWarning):
        hg2 = scan_run(cut, stats=stats).filter(pl.col("stage") == 2).select("step").collect()
    assert hg2["step"].to_list() == log.steps["step"][log.steps["stage"] == 2].tolist()


def test_a_talk_log_is_read_whole_not_bisected(chunked, tmp_path):
    """A talk session goes back and forth between TEST and teaching: no order to bisect."""
    talk = rechunk(chunked / "rep-000.mcap", tmp_path / "talk-000.mcap",
                   talk={"session": "talk-000.mcap", "part": "0"})
    stats = ScanStats()
    got = scan_run(talk, stats=stats).filter(pl.col("stage") == TEST).select("step").collect()
    log = read_log(talk)
    assert got["step"].to_list() == log.steps["step"][log.steps["stage"] == TEST].tolist()
    assert stats.chunks_probed == 0 and stats.chunks_read == stats.chunks_total


def test_damage_is_one_line_naming_the_file(chunked, tmp_path):
    data = bytearray((chunked / "rep-000.mcap").read_bytes())
    damaged = tmp_path / "rep-000.mcap"
    summary_start = int.from_bytes(data[-8 - 20:-8 - 12], "little")
    data[summary_start + 40] ^= 0xFF
    damaged.write_bytes(bytes(data))
    with pytest.raises(LogFormatError, match=r"rep-000\.mcap.*summary .* CRC"):
        scan_run(damaged).collect()
    data = bytearray((chunked / "rep-000.mcap").read_bytes())
    data[len(data) // 2] ^= 0xFF  # inside some chunk's compressed records
    damaged.unlink()
    damaged.write_bytes(bytes(data))
    with pytest.raises(LogFormatError, match=r"rep-000\.mcap"), warnings.catch_warnings():
        scan_run(damaged).select("step").collect()


def test_a_bad_path_fails_when_the_scan_is_made(tmp_path):
    with pytest.raises(AnalysisError, match="no such file"):
        scan_run(tmp_path / "nothing")


def test_a_lookup_is_what_replace_strict_gave():
    """The derived columns are gathers from short tables (frames.lookup), not replace_strict:
    the same values, null for a code the table lacks."""
    codes = pl.DataFrame({"c": np.random.default_rng(0).integers(0, 256, 5000).astype(np.uint8)})
    for table, dtype in ((dict(enumerate(STAGES)), pl.Enum(STAGES)),
                         ({1: 5, 3: -2, 200: 7}, pl.Int8), ({}, pl.Int32)):
        old = pl.col("c").replace_strict(table, return_dtype=dtype, default=None)
        assert codes.select(old.alias("x")).equals(codes.select(lookup("c", table, dtype)
                                                                .alias("x")))
    with pytest.raises(pl.exceptions.PolarsError):
        codes.select(lookup("c", {0: 0, 1: 50}, pl.Int32, strict=True))
