"""Run folders and logs open as polars frames with replication, global epoch, names and levels."""

import ast
import sys
from pathlib import Path

import polars as pl
import pytest
from fake_runs import FakeRun, paper_lexicon_toml, write_fake_run

from grounding.analysis import frames
from grounding.analysis.errors import AnalysisError
from grounding.analysis.meta import parse_lexicon
from grounding.analysis.source import open_run

ROOT = Path(__file__).resolve().parents[1]
FAKE = FakeRun(bg_epochs=2, hg1_epochs=3, hg2_epochs=2, steps_per_action=10, replications=2)


@pytest.fixture(scope="module")
def fake_run(tmp_path_factory):
    return write_fake_run(tmp_path_factory.mktemp("fake") / "run", FAKE)


def test_lexicon_levels_follow_the_descriptions():
    import tomllib

    words = parse_lexicon(tomllib.loads(paper_lexicon_toml()), "paper")
    assert words["CLOSE_LEFT_ARM"] == (0, (), False)
    assert words["GRAB"] == (1, ("CLOSE_LEFT_ARM", "CLOSE_RIGHT_ARM"), False)
    assert words["CARRY"] == (2, ("GRAB", "MOVE_FORWARD"), False)
    assert sum(level == 2 for level, _, _ in words.values()) == 3


def test_run_meta_from_the_logs(fake_run):
    run = open_run(fake_run)
    assert [r.replication for r in run.logs] == [0, 1]
    assert run.meta.epochs == {"BG": 2, "HG1": 3, "HG2": 2, "TEST": 1}
    assert run.meta.offsets == {0: 0, 1: 2, 2: 5, 3: 7}
    assert run.meta.steps_per_action == 10
    assert [m for m, _ in run.meta.modules] == ["left arm", "right arm", "lifts", "wheels"]
    assert run.status == "complete" and run.notes == []


def test_steps_of_all_replications_with_context_columns(fake_run):
    steps = frames.steps(fake_run, ["hidden", "posture_rms"])
    assert set(steps["replication"].unique()) == {0, 1}
    assert {"hidden", "posture_rms", "global_epoch", "word_name", "level"} <= set(steps.columns)
    assert "output" not in steps.columns  # only what was asked for
    assert isinstance(steps.schema["word_name"], pl.Enum)
    by_stage = steps.group_by("stage").agg(lo=pl.col("global_epoch").min(),
                                           hi=pl.col("global_epoch").max()).sort("stage")
    assert by_stage.rows() == [(0, 0, 1), (1, 2, 4), (2, 5, 6), (3, 7, 7)]
    grab = steps.filter(pl.col("word_name") == "GRAB")
    assert grab.height and (grab["level"] == 1).all()
    # a recall step scores nothing; the angles of an acting step do
    acting = steps.filter(pl.col("phase") != 1)
    assert acting["posture_rms"].is_not_nan().all()


def test_a_frame_read_of_some_fields_is_the_whole_reads_columns(fake_run):
    """The frames decode only the fields their columns need (KEYS, the columns, both robots'
    angles for a derived one), and hold the same values as the frame of the whole log."""
    from grounding.analysis.frames import KEYS, needed_fields, step_frame

    assert needed_fields(["output"]) == [*KEYS, "output"]
    assert needed_fields(["max_joint_error", "hidden"]) == [
        *KEYS, "hidden", "demonstrator_angles", "imitator_angles"]
    run = open_run(fake_run)
    columns = ["hidden", "output", "posture_rms", "max_joint_error"]
    read = frames.load(run, run.logs[1], columns).steps
    whole = step_frame(run.read(run.logs[1]), run.meta, 1, columns)
    assert read.equals(whole) and read.height


def test_trials_frame_and_single_log(fake_run):
    trials = frames.trials(fake_run)
    assert trials.height == 2 * len(frames.trials(fake_run / "rep-000.mcap"))
    one = open_run(fake_run / "rep-001.mcap")
    assert not one.is_folder and [r.replication for r in one.logs] == [1]


def test_unknown_step_column_is_refused(fake_run):
    with pytest.raises(ValueError, match="unknown step columns"):
        frames.steps(fake_run, ["hiddden"])


def test_a_log_without_the_runner_metadata_is_refused(tmp_path):
    from fake_logs import write_fake_log

    write_fake_log(tmp_path / "bare.mcap", 3)
    with pytest.raises(AnalysisError, match="no 'config' metadata"):
        open_run(tmp_path / "bare.mcap")


def test_analysis_imports_only_logging_polars_numpy_pyarrow_matplotlib():
    allowed = {"grounding", "polars", "numpy", "pyarrow", "matplotlib"}
    for path in (ROOT / "analysis").glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module] if isinstance(node, ast.ImportFrom) and node.level == 0
                     else [])
            for name in names:
                top = name.split(".")[0]
                assert top in allowed or top in sys.stdlib_module_names, f"{path.name}: {name}"
                # the arrows of docs/ARCHITECTURE.md: analysis -> core, logging
                if top == "grounding":
                    assert name.startswith(("grounding.logging", "grounding.core")), \
                        f"{path.name}: {name}"
