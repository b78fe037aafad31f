"""The scan's pushdown at its edges (analysis/scan.py), past what the known answers see: the key
ranges a predicate wants, counted exactly at the first and the last key, over empty, single and
past-the-end ranges; the key terms of an ``&`` chain found in either order, so that a filter on
a stage and a word reads only the stage's chunks; an epoch filter of integer type."""

from __future__ import annotations

import math

import polars as pl
import pytest
from known_support import Plan, known_act, known_meta, write_known_run

from grounding.analysis import ScanStats, scan_run
from grounding.analysis.scan import conjuncts, key_filter
from grounding.core.names import STAGES
from grounding.logging.selective import KEY_BITS

N = len(STAGES) << KEY_BITS  # keys: stage << 16 | epoch
TEST = 3 << KEY_BITS  # the first key of the TEST stage


def test_the_keys_a_predicate_wants_are_counted_to_the_last_one():
    f = key_filter(pl.col("stage") == 3, known_meta(), 0)  # TEST: the last 2**16 keys
    assert f.wanted(N - 1, math.inf) and f.wanted(N - 1, N) and f.wanted(N - 1, N - 1)
    assert f.every(TEST, math.inf) and f.every(TEST, N) and f.every(TEST, N - 1)
    assert f.every(TEST + 5, TEST + 5)  # a single key
    assert f.every(TEST, TEST + 1) and not f.every(TEST - 1, TEST + 1)
    assert not f.wanted(0, TEST - 1) and f.wanted(0, TEST)
    # empty ranges: past the last key, and reversed
    assert not f.wanted(N + 1, math.inf) and not f.every(N + 1, math.inf)
    assert not f.wanted(TEST + 9, TEST + 8) and not f.every(TEST + 9, TEST + 8)


def test_a_filter_on_some_epochs_counts_exactly_the_keys_in_a_range():
    f = key_filter(pl.col("epoch").is_in([2, 3, 4]) & (pl.col("stage") == 1), known_meta(), 0)
    first = (1 << KEY_BITS) + 2
    assert f.every(first, first + 2) and not f.every(first, first + 3)
    assert not f.every(first - 1, first + 2) and f.wanted(first - 1, first)
    assert f.every(first + 1, first + 2)


@pytest.mark.parametrize("key_first", [True, False])
def test_the_key_terms_of_an_and_chain_are_found_in_either_order(key_first):
    key, word = pl.col("stage") == 3, pl.col("word_name") == "GRAB"
    chain = (key & word) if key_first else (word & key)
    terms = conjuncts(chain & (pl.col("epoch") == 0))
    assert len(terms) == 3
    assert sum(t.meta.eq(key) for t in terms) == 1 and sum(t.meta.eq(word) for t in terms) == 1


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return write_known_run(tmp_path_factory.mktemp("scan") / "run", Plan(), known_act,
                           chunk_size=2000)


@pytest.mark.parametrize("key_first", [True, False])
def test_a_filter_on_a_stage_and_a_word_reads_only_the_stages_chunks(run, key_first):
    key, word = pl.col("stage") == 3, pl.col("word_name") == "GRAB"
    alone = ScanStats()
    scan_run(run, stats=alone).filter(key).select("step").collect()
    stats = ScanStats()
    rows = scan_run(run, stats=stats).filter((key & word) if key_first else (word & key)
                                             ).select("step").collect()
    assert rows.height == 4  # GRAB's test: one action of 4 steps
    assert stats.chunks_read == alone.chunks_read < stats.chunks_total


def test_an_epoch_filter_of_integer_operations_is_pushed_down(run):
    stats = ScanStats()
    odd = scan_run(run, stats=stats).filter((pl.col("epoch") & 1) == 1).select(
        "epoch").collect()
    assert set(odd["epoch"]) == {1}
    assert stats.chunks_read < stats.chunks_total


def test_a_term_on_every_key_column_is_pushed_down(run):
    """A term whose columns are all the key columns is a key term too (not only a term on
    some of them)."""
    term = pl.any_horizontal(pl.col("replication") == 9, pl.col("stage") == 3,
                             pl.col("stage_name") == "TEST", pl.col("epoch") == 99,
                             pl.col("global_epoch") == 99)
    stats = ScanStats()
    rows = scan_run(run, stats=stats).filter(term).select("step").collect()
    assert rows.height == 20 and stats.chunks_read < stats.chunks_total


def test_a_head_reads_no_chunk_ahead_of_the_rows_it_needs(run):
    stats = ScanStats()
    assert scan_run(run, stats=stats).select("step").head(5).collect().height == 5
    assert stats.chunks_read == 1 and stats.chunks_total > 3


def test_a_scans_plan_names_its_stream_and_its_logs(run):
    plan = scan_run(run).select("step").explain()
    assert "grounding /step" in plan and f"1 logs of {run}" in plan
