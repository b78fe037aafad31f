"""A sweep's table and report at the edges the known answers leave unseen
(analysis/sweep_table.py): its columns keep their types whatever the json's numbers look like
and however many tasks precede a value, the combinations keep the grid's order, a level that one
of two complete seeds measured prints its mean alone, and the errors figure is drawn only when a
complete task reached the test, shown in the HTML at the size it was drawn."""

from __future__ import annotations

import json
import re

import polars as pl
from test_known_sweep import _one_combination, _result

from grounding.analysis.document import png_size
from grounding.analysis.sweep_table import sweep_report, sweep_table, write_sweep_results
from grounding.core.runfolder import SWEEP_FORMAT, SWEEP_FORMAT_VERSION


def _sweep(tmp_path, combos: dict[str, dict], seeds: int, grid: dict) -> tuple:
    """A sweep folder of ``combos`` (name -> grid values) x ``seeds``, no task run."""
    out = tmp_path / "sweep"
    out.mkdir()
    tasks = [{"combination": name, "seed": s, "result": f"{name}/rep-{s:03d}.json",
              "log": f"{name}/rep-{s:03d}.mcap"} for name in combos for s in range(seeds)]
    meta = {"format": SWEEP_FORMAT, "format_version": SWEEP_FORMAT_VERSION, "grid": grid,
            "seeds": seeds, "combinations": [{"name": n, "values": v}
                                             for n, v in combos.items()],
            "tasks": tasks, "base_config": "", "log_level": "trials", "status": "running"}
    (out / "sweep.json").write_text(json.dumps(meta))
    return out, meta


def test_a_sweep_no_task_of_which_ran_has_typed_seed_and_step_columns(tmp_path):
    out, _ = _sweep(tmp_path, {"a": {"seed": 1}}, 2, {"seed": [1]})
    table = sweep_table(out)
    assert table["status"].to_list() == ["not run", "not run"]
    assert table.schema["replication_seed"] == pl.Int64
    assert table.schema["steps"] == pl.Int64


def test_errors_written_as_whole_numbers_are_still_floats(tmp_path):
    r = _result(0, 0)
    r["levels"] = {lv: {"final_rms": 0, "average_rms": 1} for lv in r["levels"]}
    for w in r["words"].values():
        w["final_rms"] = 0
    out, _ = _one_combination(tmp_path, [r], {"seed": [1]}, {"seed": 1})
    table = sweep_table(out)
    for column in ("final_rms_BG", "average_rms_BG", "final_rms_HG1", "final_rms_A",
                   "success_rate_BG", "success_rate"):
        assert table.schema[column] == pl.Float64, column
    assert table["average_rms_HG1"].to_list() == [1.0]


def test_a_grid_value_that_turns_float_after_a_hundred_tasks_keeps_its_value(tmp_path):
    combos = {"lr=1": {"curriculum.hg_learning_rate": 1},
              "lr=0.5": {"curriculum.hg_learning_rate": 0.5}}
    out, _ = _sweep(tmp_path, combos, 101, {"curriculum.hg_learning_rate": [1, 0.5]})
    table = sweep_table(out)
    assert table.height == 202
    assert table["curriculum.hg_learning_rate"].to_list() == [1.0] * 101 + [0.5] * 101


def test_the_reports_rows_follow_the_grids_combinations(tmp_path):
    names = [f"c{i:02d}" for i in range(40)][::-1]
    out, meta = _sweep(tmp_path, {n: {"x.k": n} for n in names}, 1, {"x.k": names})
    for n in names[::2]:  # every second one complete
        (out / n).mkdir()
        (out / n / "rep-000.json").write_text(json.dumps(_result(0, 0)))
    text = sweep_report(sweep_table(out), meta)
    rows = re.findall(r"^\| (c\d\d) \| (\d) \|", text, flags=re.M)
    half = len(rows) // 2
    assert [n for n, _ in rows[:half]] == names and [n for n, _ in rows[half:]] == names
    assert [k for _, k in rows[:half]] == ["1", "0"] * 20


def test_a_level_one_of_two_complete_seeds_measured_prints_its_mean_alone(tmp_path):
    a, b = _result(0, 0), _result(0, 1)
    del b["levels"]["HG1"]  # (a result without a level is one of the shape the runner writes)
    out, meta = _one_combination(tmp_path, [a, b], {"seed": [1]}, {"seed": 1})
    text = sweep_report(sweep_table(out), meta)
    row = next(line for line in text.splitlines() if line.startswith("| 1 | 2 |"))
    assert row.rstrip(" |").split(" | ")[4:6] == [f"{a['levels']['HG1'][k]:.3f}"
                                     for k in ("final_rms", "average_rms")]


def test_no_figure_without_a_complete_task_that_reached_the_test(tmp_path):
    stopped = _result(0, 0) | {"completed": False}  # its levels kept, not complete
    out, _ = _one_combination(tmp_path, [stopped], {"seed": [1]}, {"seed": 1})
    _, html = write_sweep_results(out)
    assert not (out / "errors.png").exists()
    assert "<img" not in html.read_text()
    assert "errors.png" not in (out / "report.md").read_text()
    assert "![" not in (out / "report.md").read_text()


def test_the_html_shows_the_figure_at_the_size_it_was_drawn(tmp_path):
    out, _ = _one_combination(tmp_path, [_result(0, 0)], {"seed": [1]}, {"seed": 1})
    _, html = write_sweep_results(out)
    w, h = png_size(out / "errors.png")
    assert f'<img src="errors.png" width="{w}" height="{h}"' in html.read_text()
