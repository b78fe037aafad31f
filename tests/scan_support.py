"""Logs for the scan tests: a real log rewritten into small chunks, so that a seconds-long
smoke run has the dozens of chunks that make skipping them measurable."""

from __future__ import annotations

import shutil
from pathlib import Path

from grounding.logging.reader import read_log
from grounding.logging.writer import McapLogWriter


def rechunk(src: Path, dst: Path, chunk_size: int = 20_000, **metadata) -> Path:
    """``src``'s steps and trials, interleaved as the runner wrote them, in chunks of
    ``chunk_size`` bytes; ``metadata`` records are added to the log's own."""
    log = read_log(src)
    records = {k: v for k, v in log.metadata.items() if k != "schema"} | metadata
    first = int(log.steps["step"][0]) if len(log.steps) else 0
    with McapLogWriter(dst, urdf=log.urdf, words=log.words, metadata=records,
                       chunk_size=chunk_size) as writer:
        done = 0
        for row, t in zip(log.trials, log.trial_log_time_ns, strict=True):
            end = int(row["first_step"]) + int(row["n_steps"]) - first
            writer.write_steps(log.steps[done:end], log.step_log_time_ns[done:end])
            writer.write_trial(row, int(t))
            done = end
        writer.write_steps(log.steps[done:], log.step_log_time_ns[done:])
    return dst


def rechunk_run(src: Path, dst: Path, chunk_size: int = 20_000) -> Path:
    """A copy of run folder ``src`` whose logs are rechunked."""
    dst.mkdir(parents=True)
    for path in src.iterdir():
        if path.suffix == ".mcap":
            rechunk(path, dst / path.name, chunk_size)
        elif path.is_file():
            shutil.copy(path, dst / path.name)
    return dst
