"""bench/bench_logged.py's compression table reads back a log of any of the writer's
compressions (it once assumed zstd and raised on ``--compression none`` or ``lz4``)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest
from fake_logs import write_fake_log

BENCH = Path(__file__).resolve().parents[1] / "bench"


@pytest.fixture(scope="module")
def bench_logged():
    sys.path.insert(0, str(BENCH))  # as a script of bench/ runs
    try:
        spec = importlib.util.spec_from_file_location("bench_logged", BENCH / "bench_logged.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(BENCH))
    return module


@pytest.mark.parametrize("compression", ["zstd", "lz4", ""])
def test_compression_table_reads_every_compression(bench_logged, tmp_path, compression):
    path = tmp_path / "log.mcap"
    blocks, _ = write_fake_log(path, 20, compression=compression, chunk_size=20_000)
    steps = sum(len(b) for b in blocks)
    lines = bench_logged.compression_costs(path, steps, path.stat().st_size)
    assert [line.split(":")[0].strip() for line in lines] == \
        ["zstd 3", "zstd 2", "zstd 1", "zstd -1", "lz4 0"]
    sizes = [float(line.split(",")[1].split()[0]) for line in lines]
    assert sizes[0] <= sizes[2] < sizes[4]  # more compression, fewer bytes a step


def test_each_side_takes_the_first_turn_in_half_the_rounds(bench_logged, monkeypatch):
    """The place in the turns is worth about 3 % on this VM (README, "Benchmarks"): the
    pair's order alternates, so that it cancels over the rounds."""
    orders = []

    def run_sliced(sides, turn_s, self_stopping):
        orders.append(list(sides))
        return {name: type("T", (), {"seconds": 1.0, "stdout": '{"steps": 1}'})()
                for name in sides}

    monkeypatch.setattr(bench_logged, "run_sliced", run_sliced)
    for k in range(4):
        bench_logged.sliced_pair([], Path("x.mcap"), 1.0, logged_first=k % 2 == 1)
    assert orders == [["off", "steps"], ["steps", "off"]] * 2
