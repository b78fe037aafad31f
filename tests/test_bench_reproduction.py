"""studies/reproduction_table.py's per-word table and studies/transfer_split.py's fit, on made-up
inputs whose answers are known."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[1] / "studies"


def _module(name: str):
    spec = importlib.util.spec_from_file_location(name, BENCH / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _summary(folder: Path, words: dict, n: int = 10) -> Path:
    folder.mkdir()
    (folder / "summary.json").write_text(json.dumps({"words": words,
                                                     "replications_completed": n}))
    return folder


def test_the_per_word_table_gives_each_run_s_successes_and_errors(tmp_path):
    table = _module("reproduction_table")
    a = _summary(tmp_path / "a", {
        "GRAB": {"level": "HG1", "final_rms": 0.0123, "average_rms": 0.0456, "success_rate": 0.9},
        "CARRY": {"level": "HG2", "final_rms": 0.5, "average_rms": 0.25, "success_rate": 0.0}})
    b = _summary(tmp_path / "b", {
        "GRAB": {"level": "HG1", "final_rms": 0.001, "average_rms": 0.002, "success_rate": 1.0},
        "CARRY": {"level": "HG2", "final_rms": 0.003, "average_rms": 0.004, "success_rate": 0.5}},
        n=2)
    lines = table.word_table([("one", a), ("two", b)])
    assert lines[0] == "| word | level | one | two |"
    assert lines[2] == "| GRAB | HG1 | 9/10 · 0.012 (0.046) | 2/2 · 0.001 (0.002) |"
    assert lines[3] == "| CARRY | HG2 | 0/10 · 0.500 (0.250) | 1/2 · 0.003 (0.004) |"


def test_the_split_recovers_the_mixture_on_the_outputs_where_the_words_differ():
    split = _module("transfer_split")
    a = np.array([0.8, -0.6, 0.16, 0.16, 0.0, 0.0, 0.0, 0.0])
    b = np.array([0.0, 0.0, 0.16, 0.16, 0.0, 0.0, 0.3, 0.3])
    c = 0.3 * a + 0.7 * b
    c[2:6] += 0.04  # where they agree, whatever the composite does does not count
    assert split.share(c, a, b, 0.05) == pytest.approx(0.7, abs=1e-12)
    assert np.isnan(split.share(c, a, a, 0.05))


def test_the_failure_tally_counts_the_joints_off_and_the_turned_robots(tmp_path):
    tally = _module("failure_joints").tally
    ok = {"success": True, "final_joint_errors": [0.5] * 8}  # a success is never counted
    turned = {"success": False, "final_joint_errors": [0, 0, 0, 0, 0, 0, 0.3, -0.2]}
    short = {"success": False, "final_joint_errors": [0.2, 0, 0, 0, 0, 0, 0.05, 0.05]}
    for i, words in enumerate(({"PULL": turned, "GRAB": ok}, {"PULL": short, "GRAB": ok})):
        (tmp_path / f"rep-00{i}.json").write_text(json.dumps({"words": words}))
    (n, joints, opposite), = tally(tmp_path, 0.1).values()
    assert n == 2 and opposite == 1
    assert joints == {"left_wheels": 1, "right_wheels": 1, "left_shoulder_upper_arm": 1}
