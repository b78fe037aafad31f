"""A sweep's table and report (analysis/sweep_table.py) from a sweep folder written by hand.

Two combinations (``network.architecture`` modular and full) x 3 seeds; the tasks' results are
chosen so that every cell is known: in ``modular`` all three finished, in ``full`` one
finished, one failed (a NaN) and one was never run (no rep-NNN.json), and a fourth
combination's task was interrupted.  Words A and B are basic, AB first-order.
"""

from __future__ import annotations

import json
import statistics

import polars as pl
import pytest

from grounding.analysis.errors import AnalysisError
from grounding.analysis.sweep_table import sweep_report, sweep_table, write_sweep_results
from grounding.core.runfolder import SWEEP_FORMAT, SWEEP_FORMAT_VERSION

GRID = {"network.architecture": ["modular", "full"], "seed": [7]}
COMBOS = ["network.architecture=modular,seed=7", "network.architecture=full,seed=7"]
# (combination, seed) -> {word: (final, average, success)} and whether it completed
RESULTS = {
    (0, 0): {"A": (0.1, 0.2, True), "B": (0.3, 0.4, False), "AB": (0.5, 0.6, True)},
    (0, 1): {"A": (0.2, 0.3, True), "B": (0.5, 0.6, True), "AB": (0.7, 0.8, False)},
    (0, 2): {"A": (0.3, 0.1, False), "B": (0.1, 0.2, False), "AB": (0.3, 0.4, True)},
    (1, 0): {"A": (0.05, 0.1, True), "B": (0.05, 0.1, True), "AB": (0.2, 0.3, True)},
}
LEVEL = {"A": "BG", "B": "BG", "AB": "HG1"}


def _result(c: int, s: int) -> dict:
    words = RESULTS[c, s]
    ws = {w: {"level": LEVEL[w], "final_rms": f, "average_rms": a, "success": ok,
              "final_joint_errors": [0.0] * 8} for w, (f, a, ok) in words.items()}
    levels = {lv: {k: statistics.fmean(ws[w][k] for w in ws if LEVEL[w] == lv)
                   for k in ("final_rms", "average_rms")} for lv in ("BG", "HG1")}
    return {"index": s, "seed": 1000 * c + s, "completed": True, "steps": 100 + s,
            "words": ws, "levels": levels, "stopped_at": "", "error": ""}


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "sweep"
    out.mkdir()
    tasks = []
    for c, name in enumerate(COMBOS):
        (out / name).mkdir()
        for s in range(3):
            tasks.append({"combination": name, "seed": s, "result": f"{name}/rep-00{s}.json",
                          "log": f"{name}/rep-00{s}.mcap"})
            if (c, s) in RESULTS:
                data = _result(c, s)
            elif (c, s) == (1, 1):
                data = {"index": 1, "seed": 1001, "completed": False, "steps": 5, "words": {},
                        "levels": {}, "error": "a weight became NaN in HG1 epoch 0"}
            else:
                continue  # (1, 2): never run
            (out / name / f"rep-00{s}.json").write_text(json.dumps(data))
    meta = {"format": SWEEP_FORMAT, "format_version": SWEEP_FORMAT_VERSION, "grid": GRID,
            "seeds": 3, "combinations": [
                {"name": COMBOS[0], "values": {"network.architecture": "modular", "seed": 7}},
                {"name": COMBOS[1], "values": {"network.architecture": "full", "seed": 7}}],
            "tasks": tasks, "base_config": "", "log_level": "trials", "status": "failed",
            "command": "grounding sweep --grid ..."}
    (out / "sweep.json").write_text(json.dumps(meta))
    return out, meta


def test_one_row_per_task_with_its_combination_status_and_seeds(sweep):
    out, _ = sweep
    table = sweep_table(out)
    assert table.height == 6
    assert table["combination"].to_list() == [COMBOS[0]] * 3 + [COMBOS[1]] * 3
    assert table["network.architecture"].to_list() == ["modular"] * 3 + ["full"] * 3
    assert table["run_seed"].to_list() == [7] * 6  # a grid over the config's seed
    assert table["seed"].to_list() == [0, 1, 2, 0, 1, 2]
    assert table["status"].to_list() == ["complete"] * 4 + ["failed", "not run"]
    assert table["replication_seed"].to_list() == [0, 1, 2, 1000, 1001, None]
    assert table["steps"].to_list() == [100, 101, 102, 100, 5, None]
    assert table["error"].to_list() == [""] * 4 + ["a weight became NaN in HG1 epoch 0", ""]


def test_each_tasks_levels_words_and_success_rates(sweep):
    out, _ = sweep
    row = sweep_table(out).row(0, named=True)
    assert row["final_rms_BG"] == pytest.approx(0.2) and row["average_rms_HG1"] == 0.6
    assert row["success_rate_BG"] == 0.5 and row["success_rate_HG1"] == 1.0
    assert row["success_rate"] == pytest.approx(2 / 3)
    assert (row["final_rms_A"], row["success_A"], row["success_B"]) == (0.1, True, False)
    assert "final_rms_HG2" not in sweep_table(out).columns  # no task has that level
    failed = sweep_table(out).row(4, named=True)
    assert failed["final_rms_BG"] is None and failed["success_A"] is None
    assert failed["success_rate"] is None
    assert sweep_table(out).schema["success_AB"] == pl.Boolean


def test_the_report_gives_each_combinations_mean_and_sd_over_its_complete_seeds(sweep):
    out, meta = sweep
    text = sweep_report(sweep_table(out), meta)
    assert text.startswith("# Sweep: 2 combinations × 3 seeds\n")
    assert "6 tasks: 4 complete, 1 failed, 1 not run." in text
    assert "Command: `grounding sweep --grid ...`." in text
    assert "Grid: `network.architecture` = modular, full; `seed` = 7." in text
    assert "the paper's final errors: BG 0.08, HG1 0.05." in text
    bg = [statistics.fmean(RESULTS[0, s][w][0] for w in ("A", "B")) for s in range(3)]
    bga = [statistics.fmean(RESULTS[0, s][w][1] for w in ("A", "B")) for s in range(3)]
    hg1 = [RESULTS[0, s]["AB"][0] for s in range(3)]
    hg1a = [RESULTS[0, s]["AB"][1] for s in range(3)]
    cells = [f"{statistics.fmean(v):.3f} ± {statistics.stdev(v):.3f}"
             for v in (bg, bga, hg1, hg1a)]
    assert f"| modular | 7 | 3 | {' | '.join(cells)} |" in text
    assert "| full | 7 | 1 | 0.050 | 0.100 | 0.200 | 0.300 |" in text  # one seed: no sd
    assert ("| network.architecture | run_seed | n | BG final | BG average | HG1 final | "
            "HG1 average |") in text


def test_the_report_gives_the_success_rates_over_the_complete_seeds(sweep):
    out, meta = sweep
    text = sweep_report(sweep_table(out), meta)
    # modular: BG 1/2, 2/2, 0/2 -> 50 %; HG1 1, 0, 1 -> 67 %; all 2/3, 2/3, 1/3 -> 56 %
    assert "| modular | 7 | 3 | 50 % | 67 % | 56 % |" in text
    assert "| full | 7 | 1 | 100 % | 100 % | 100 % |" in text
    assert "## Failed tasks\n\n- `network.architecture=full,seed=7` seed 1: a weight became NaN" \
        in text


def test_a_combination_without_a_complete_seed_prints_dashes(sweep):
    out, meta = sweep
    table = sweep_table(out).with_columns(
        status=pl.when(pl.col("network.architecture") == "full").then(pl.lit("interrupted"))
        .otherwise(pl.col("status")))
    text = sweep_report(table, meta)
    assert "| full | 7 | 0 | – | – | – | – |" in text
    assert "| full | 7 | 0 | – | – | – |" in text
    assert "## Failed tasks" not in text
    assert "6 tasks: 3 complete, 3 interrupted." in text


def test_the_results_are_written_beside_the_sweep_and_rewritten_on_resume(sweep):
    """The table, the report (Markdown and HTML, the figure of the errors in it) and the
    figure, each rewritten whole."""
    out, meta = sweep
    table, report = write_sweep_results(out)
    assert table == out / "results.parquet" and report == out / "report.html"
    assert pl.read_parquet(table).equals(sweep_table(out))
    caption = ("Final (left) and average (right) test RMS per level and combination: bars the "
               "mean over complete seeds, dots one seed each, grey ticks the paper's final "
               "values.")
    with_figure = sweep_report(sweep_table(out), meta).replace(
        "\n## Success rates", f"\n![{caption}](errors.png)\n\n*{caption}*\n\n## Success rates")
    assert (out / "report.md").read_text() == with_figure
    assert (out / "errors.png").stat().st_size > 1000
    again, _ = write_sweep_results(out)  # the sweep's own files, replaced whole
    assert pl.read_parquet(again).height == 6


def test_a_sweep_folder_of_the_wrong_shape_is_one_line(sweep, tmp_path):
    out, meta = sweep
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "sweep.json").write_text(json.dumps(meta | {"format": "something else"}))
    with pytest.raises(AnalysisError, match="not a grounding-sweep file"):
        sweep_table(bad)
    (bad / "sweep.json").write_text(json.dumps({k: v for k, v in meta.items() if k != "grid"}))
    with pytest.raises(AnalysisError, match="grid"):
        sweep_table(bad)
    (bad / "sweep.json").write_text(json.dumps(meta | {"tasks": []}))
    with pytest.raises(AnalysisError, match="the sweep has no tasks"):
        sweep_table(bad)


def test_the_whole_report_of_the_sweep_reads_so(sweep):
    out, meta = sweep
    assert sweep_report(sweep_table(out), meta) == """\
# Sweep: 2 combinations × 3 seeds

6 tasks: 4 complete, 1 failed, 1 not run.

Command: `grounding sweep --grid ...`.

Grid: `network.architecture` = modular, full; `seed` = 7.

Seeds: task s of a combination is its replication s (seed `SeedSequence([config.seed, s])`), \
as in `grounding run --replications N`.

One row per task: `results.parquet`.

## Test RMS posture error per level (rad)

Mean ± sd over the complete seeds of each combination; the paper's final errors: BG 0.08, \
HG1 0.05.

| network.architecture | run_seed | n | BG final | BG average | HG1 final | HG1 average |
|---|---|---|---|---|---|---|
| modular | 7 | 3 | 0.250 ± 0.087 | 0.300 ± 0.150 | 0.500 ± 0.200 | 0.600 ± 0.200 |
| full | 7 | 1 | 0.050 | 0.100 | 0.200 | 0.300 |

## Success rates

Share of the words executed successfully at test (every driven joint within the success \
tolerance of the demonstrator's at the last step), over the complete seeds.

| network.architecture | run_seed | n | BG | HG1 | all words |
|---|---|---|---|---|---|
| modular | 7 | 3 | 50 % | 67 % | 56 % |
| full | 7 | 1 | 100 % | 100 % | 100 % |

## Failed tasks

- `network.architecture=full,seed=7` seed 1: a weight became NaN in HG1 epoch 0
"""


def _one_combination(tmp_path, results: list[dict | None], grid: dict, values: dict,
                     name: str = "c") -> tuple:
    out = tmp_path / "sweep"
    (out / name).mkdir(parents=True)
    tasks = [{"combination": name, "seed": s, "result": f"{name}/rep-00{s}.json",
              "log": f"{name}/rep-00{s}.mcap"} for s in range(len(results))]
    for s, r in enumerate(results):
        if r is not None:
            (out / name / f"rep-00{s}.json").write_text(json.dumps(r))
    meta = {"format": SWEEP_FORMAT, "format_version": SWEEP_FORMAT_VERSION, "grid": grid,
            "seeds": len(results), "combinations": [{"name": name, "values": values}],
            "tasks": tasks, "base_config": "", "log_level": "trials", "status": "complete"}
    (out / "sweep.json").write_text(json.dumps(meta))
    return out, meta


def test_grid_values_of_every_type_print_as_toml_writes_them(tmp_path):
    """Two seeds, both complete: mean ± sd; one combination, and floats, booleans and lists
    in the grid."""
    grid = {"curriculum.hg_learning_rate": [0.03], "sim.wheel_collision": [True],
            "x.pair": [[0.5, 2.5]], "y.off": [False]}
    values = {"curriculum.hg_learning_rate": 0.03, "sim.wheel_collision": True,
              "x.pair": [0.5, 2.5], "y.off": False}
    out, meta = _one_combination(tmp_path, [_result(0, 0), _result(0, 1)], grid, values)
    text = sweep_report(sweep_table(out), meta)
    assert text.startswith("# Sweep: 1 combination × 2 seeds\n")
    assert ("Grid: `curriculum.hg_learning_rate` = 0.03; `sim.wheel_collision` = true; "
            "`x.pair` = [0.5, 2.5]; `y.off` = false.") in text
    assert "| 0.03 | true | [0.5, 2.5] | false | 2 | 0.275 ± 0.106 |" in text
    table = sweep_table(out)
    assert table["sim.wheel_collision"].to_list() == [True, True]


def test_one_task_interrupted_and_one_never_run_leave_the_table_typed(tmp_path):
    stopped = _result(0, 0) | {"completed": False, "words": {}, "levels": {}}
    out, meta = _one_combination(tmp_path, [stopped, None], {"seed": [1]}, {"seed": 1})
    table = sweep_table(out)
    assert table["status"].to_list() == ["interrupted", "not run"]
    assert table["success_rate"].to_list() == [None, None]
    for column, dtype in (("success_rate", pl.Float64), ("replication_seed", pl.Int64),
                          ("steps", pl.Int64), ("seed", pl.Int64), ("error", pl.String)):
        assert table.schema[column] == dtype, column
    text = sweep_report(table, meta)
    assert "# Sweep: 1 combination × 2 seeds" in text
    assert "2 tasks: 1 interrupted, 1 not run." in text
    assert "| 1 | 0 | – | –" not in text  # no level columns: no task reached the test
    assert text.splitlines()[-3:] == ["| run_seed | n | all words |", "|---|---|---|",
                                      "| 1 | 0 | – |"]


def test_a_sweep_of_one_task_and_a_task_of_an_unknown_combination(tmp_path):
    out, meta = _one_combination(tmp_path, [_result(0, 0)], {"seed": [1]}, {"seed": 1})
    table = sweep_table(out)
    assert table.height == 1 and table["final_rms_BG"].to_list() == [pytest.approx(0.2)]
    assert sweep_report(table, meta).startswith("# Sweep: 1 combination × 1 seed\n")
    meta["tasks"][0]["combination"] = "elsewhere"
    (out / "sweep.json").write_text(json.dumps(meta))
    assert sweep_table(out)["run_seed"].to_list() == [None]
