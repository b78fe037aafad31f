"""Data that explains itself: the joints of the 8-vectors by name, the joint error beside the
network's error, the NaN contract docs/ANALYSIS.md states (checked on a real smoke run's logs,
phase by phase), a filter with a name no Enum holds refused in one line, and `grounding export
--to parquet`, read back by DuckDB with docs/ANALYSIS.md's own query and by pandas."""

import re
from pathlib import Path

import numpy as np
import polars as pl
import pytest

from grounding.analysis import (
    by_joint,
    export_parquet,
    joint_names,
    open_run,
    scan_run,
    scan_trials,
)
from grounding.analysis.errors import AnalysisError
from grounding.core.body import OUTPUT_NAMES

DOC = Path(__file__).resolve().parents[1] / "docs" / "ANALYSIS.md"
VECTORS = ("target", "error", "joint_error")


def test_the_joints_have_the_logs_names(logged_smoke):
    run = open_run(logged_smoke)
    assert joint_names(run) == run.meta.outputs.names == OUTPUT_NAMES
    frame = scan_run(run).select(*by_joint("imitator_angles", run)).head(5).collect()
    assert frame.columns == [f"imitator_angles.{n}" for n in OUTPUT_NAMES]
    whole = scan_run(run).select("imitator_angles").head(5).collect()["imitator_angles"]
    assert np.array_equal(frame.to_numpy(), whole.to_numpy())


def test_the_joint_error_is_demonstrator_minus_imitator_and_its_rms_the_posture_error(
        logged_smoke):
    steps = scan_run(logged_smoke).filter(pl.col("phase_name") != "recall").select(
        "demonstrator_angles", "imitator_angles", "joint_error", "posture_error").collect()
    d, i = (steps[c].to_numpy() for c in ("demonstrator_angles", "imitator_angles"))
    joint = steps["joint_error"].to_numpy()
    assert np.array_equal(joint, d - i)
    rms = np.sqrt((joint.astype(np.float64) ** 2).mean(axis=1))
    assert np.allclose(rms, steps["posture_error"].to_numpy(), atol=1e-6)


def _nan_share(frame: pl.DataFrame, column: str) -> float:
    values = frame[column].to_numpy()
    return float(np.isnan(values.reshape(len(values), -1)).any(axis=1).mean())


@pytest.mark.parametrize("phase, nan", [
    ("imitate", ()),
    ("recall", ("target", "error", "posture_error", "joint_error")),
    ("transfer", ("target", "error")),  # in part: the outputs a cycle does not teach
    ("test", ("target", "error")),
])
def test_the_nan_contract_of_each_phase(logged_smoke, phase, nan):
    """docs/ANALYSIS.md's table "Where a value is NaN", row by row."""
    steps = scan_run(logged_smoke).filter(pl.col("phase_name") == phase).collect()
    assert steps.height
    floats = [c for c, t in steps.schema.items()
              if t in (pl.Float32, pl.Float64) or (isinstance(t, pl.Array)
                                                    and t.inner == pl.Float32)]
    for column in floats:
        if phase == "transfer" and column in nan:  # the outputs the cycles share out
            values = steps[column].to_numpy()
            assert np.isfinite(values).any() and np.isnan(values).any(), column
            continue
        assert _nan_share(steps, column) == (1.0 if column in nan else 0.0), (phase, column)
    if phase in ("recall", "test"):
        assert (steps["learning_rate"] == 0).all()
    doc = DOC.read_text()
    row = next(line for line in doc.splitlines() if line.startswith(f"| `{phase}`"))
    assert all(f"`{c}`" in row.split("|")[3] for c in nan), row
    trials = scan_trials(logged_smoke).collect()
    assert not np.isnan(trials["final_posture_error"].to_numpy()).any()


@pytest.mark.parametrize("where, column, name", [
    (pl.col("stage_name") == "TEXT", "stage_name", "TEXT"),
    (pl.col("phase_name") != "imitation", "phase_name", "imitation"),
    ((pl.col("epoch") > 0) & (pl.col("word_name") == "GRABB"), "word_name", "GRABB"),
])
def test_a_filter_with_a_name_no_enum_holds_is_refused(logged_smoke, where, column, name):
    with pytest.raises(AnalysisError) as caught:
        scan_run(logged_smoke).filter(where).select("step").collect()
    text = str(caught.value)
    assert "\n" not in text and f"{column} holds no {name!r}" in text
    assert "TEST" in text or "imitate" in text or "CLOSE_LEFT_ARM" in text  # the names there


def test_a_filter_with_a_real_name_selects_its_rows(logged_smoke):
    n = scan_run(logged_smoke).filter(pl.col("stage_name") == "TEST").select(pl.len())
    assert n.collect().item() > 0


@pytest.fixture(scope="module")
def exported(logged_smoke, tmp_path_factory):
    return export_parquet(logged_smoke, tmp_path_factory.mktemp("export") / "parquet")


def test_the_parquet_export_holds_the_scans(logged_smoke, exported):
    steps = pl.read_parquet(exported / "steps.parquet")
    scanned = scan_run(logged_smoke).collect()
    assert steps.columns == scanned.columns
    names = [pl.col(c).cast(pl.String) for c in ("stage_name", "phase_name", "word_name")]
    assert steps.with_columns(names).equals(scanned.with_columns(names))
    trials = pl.read_parquet(exported / "trials.parquet")
    assert trials.height == scan_trials(logged_smoke).collect().height


def test_the_documented_duckdb_query_runs_on_the_export(exported):
    duckdb = pytest.importorskip("duckdb")
    block = re.search(r"<!-- duckdb example -->\n```python\n(.*?)```", DOC.read_text(), re.S)
    assert block, "docs/ANALYSIS.md lost its DuckDB example"
    code = block.group(1).replace("runs/first/parquet", str(exported))
    space: dict = {}
    exec(code, space)  # the documented lines, as a reader runs them
    worst = space["worst"]
    test = pl.read_parquet(exported / "steps.parquet").filter(pl.col("stage_name") == "TEST")
    assert len(worst) == test["word_name"].n_unique()
    expected = test.group_by(pl.col("word_name").cast(pl.String)).agg(
        pl.col("joint_error").arr.get(6).abs().max())
    got = dict(zip(worst["word_name"], worst["left_wheels_rad"], strict=True))
    for word, value in expected.iter_rows():
        assert got[word] == pytest.approx(value, rel=1e-6)
    assert duckdb.sql(f"SELECT count(*) FROM '{exported}/trials.parquet'").fetchone()[0] > 0


def test_pandas_reads_the_export(exported):
    pd = pytest.importorskip("pandas")
    trials = pd.read_parquet(exported / "trials.parquet")
    means = trials.groupby("stage_name", observed=True)["final_posture_error"].mean()
    assert set(means.index) == {"BG", "HG1", "HG2", "TEST"}


def test_the_export_never_overwrites_and_refuses_unknown_names(logged_smoke, exported, tmp_path):
    from grounding.core.files import WriteError

    with pytest.raises(WriteError):
        export_parquet(logged_smoke, exported)
    with pytest.raises(AnalysisError):
        export_parquet(logged_smoke, tmp_path / "x", words=["GRABB"])
    assert not (tmp_path / "x").exists() and list(tmp_path.iterdir()) == []


def test_export_to_parquet_on_the_command_line(logged_smoke, tmp_path, cli):
    out = tmp_path / "test-steps"
    r = cli("export", str(logged_smoke), "--to", "parquet", "--stage", "TEST", "--out", str(out))
    assert r.returncode == 0, r.stderr
    steps = pl.read_parquet(out / "steps.parquet")
    assert steps["stage_name"].unique().to_list() == ["TEST"]
    r = cli("export", str(logged_smoke), "--to", "parquet", "--every", "2", "--out",
            str(tmp_path / "y"))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
