"""`grounding sweep` on the local process pool: folder, table, resume, a failing task, a dying
worker, and bad input (one line, non-zero, nothing started).  Ray: tests/test_sweep_ray.py."""

import json
import shutil
import socket

import polars as pl
import pytest
from conftest import NAN_LR, faults
from sweep_support import TINY_TOML, echo_or_die

from grounding.config.experiment import ExperimentConfig
from grounding.experiment.engines import run_local
from grounding.experiment.grid import SweepError, parse_grid, split_values
from grounding.experiment.runner import Job
from grounding.learner.replication import replication_seed
from grounding.logging.reader import read_log

GRID = ["--grid", "network.architecture=modular,full"]
COMBOS = ["network.architecture=modular", "network.architecture=full"]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    path = tmp_path_factory.mktemp("cfg") / "tiny.toml"
    path.write_text(TINY_TOML)
    return str(path)


@pytest.fixture(scope="module")
def local_sweep(tiny, tmp_path_factory):
    """2 combinations x 2 seeds on the local pool (2 processes), as a user runs it."""
    from conftest import run_cli

    out = tmp_path_factory.mktemp("sweep") / "local"
    r = run_cli("sweep", "--config", tiny, *GRID, "--seeds", "2", "--jobs", "2", "--quiet",
                "--out", str(out))
    assert r.returncode == 0, r.stderr
    return out, r


def test_grid_values_are_read_as_toml():
    assert split_values('0.4, 0.5,[1,2],"a,b"') == ["0.4", "0.5", "[1,2]", '"a,b"']
    grid = parse_grid(["imitation.alpha=0.4,0.5", "sim.object_size=[0.4,0.24,1.1],[0.5,0.3,1]",
                       "network.architecture=modular,full"])
    assert grid == {"imitation.alpha": [0.4, 0.5],
                    "sim.object_size": [[0.4, 0.24, 1.1], [0.5, 0.3, 1]],
                    "network.architecture": ["modular", "full"]}
    for bad in (["x.y="], ["x.y=1,,2"], ["x.y"], ["=1,2"], ["a=1", "a=2"], []):
        with pytest.raises(SweepError):
            parse_grid(bad)


def test_a_sweep_leaves_run_folders_a_table_and_a_report(local_sweep):
    out, r = local_sweep
    assert "4 tasks run, 0 already finished, 0 failed" in r.stdout
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["status"] == "complete" and meta["seeds"] == 2
    assert [c["name"] for c in meta["combinations"]] == COMBOS
    for name in COMBOS:
        folder = out / name
        manifest = json.loads((folder / "manifest.json").read_text())
        assert manifest["status"] == "complete" and manifest["replications"] == 2
        for s in range(2):
            rep = json.loads((folder / f"rep-00{s}.json").read_text())
            assert rep["completed"] and rep["index"] == s
            assert rep["seed"] == replication_seed(0, s)  # task s = replication s
            log = read_log(folder / f"rep-00{s}.mcap")
            assert log.complete and len(log.steps) == rep["steps"]
        summary = json.loads((folder / "summary.json").read_text())
        assert summary["replications_completed"] == 2 and summary["grid"]
    table = pl.read_parquet(out / "results.parquet")
    assert table.height == 4
    assert table.select("network.architecture", "seed").rows() == [
        ("modular", 0), ("modular", 1), ("full", 0), ("full", 1)]
    assert table["status"].to_list() == ["complete"] * 4
    for col in ("final_rms_BG", "average_rms_HG2", "success_rate_HG1", "success_GRAB",
                "final_rms_CARRY", "replication_seed"):
        assert table[col].null_count() == 0, col
    report = (out / "report.md").read_text()
    assert "| modular | 2 |" in report and "± " in report and "Success rates" in report


def test_the_same_task_gives_the_same_bytes_as_grounding_run(local_sweep, tiny, tmp_path, cli):
    out, _ = local_sweep
    r = cli("run", "--config", tiny, "--set", "network.architecture=full", "--replications",
            "2", "--jobs", "1", "--quiet", "--no-report", "--no-replay",
            "--out", str(tmp_path / "run"))
    assert r.returncode == 0, r.stderr
    for s in range(2):
        a = read_log(out / COMBOS[1] / f"rep-00{s}.mcap").steps.tobytes()
        b = read_log(tmp_path / "run" / f"rep-00{s}.mcap").steps.tobytes()
        assert a == b
        assert (json.loads((out / COMBOS[1] / f"rep-00{s}.json").read_text())
                == json.loads((tmp_path / "run" / f"rep-00{s}.json").read_text()))


def test_resume_skips_finished_tasks(local_sweep, tiny, tmp_path, cli):
    out = tmp_path / "sweep"
    shutil.copytree(local_sweep[0], out)
    args = ["sweep", "--config", tiny, *GRID, "--seeds", "2", "--quiet", "--out", str(out)]
    r = cli(*args)
    assert r.returncode == 0, r.stderr
    assert "0 tasks run, 4 already finished" in r.stdout
    kept = (out / COMBOS[0] / "rep-000.mcap").stat().st_mtime_ns
    (out / COMBOS[1] / "rep-001.json").unlink()  # never finished
    path = out / COMBOS[1] / "rep-000.json"
    path.write_text(path.read_text()[:100])  # cut short by a kill
    before = read_log(out / COMBOS[1] / "rep-001.mcap").steps.tobytes()
    r = cli(*args)
    assert r.returncode == 0, r.stderr
    assert "2 tasks run, 2 already finished" in r.stdout
    assert (out / COMBOS[0] / "rep-000.mcap").stat().st_mtime_ns == kept
    assert read_log(out / COMBOS[1] / "rep-001.mcap").steps.tobytes() == before
    assert pl.read_parquet(out / "results.parquet")["status"].to_list() == ["complete"] * 4
    # a sweep never mixes configs: the same folder with another config is refused
    r = cli(*args, "--set", "curriculum.bg_epochs=2")
    assert r.returncode == 2 and "another config" in r.stderr and r.stderr.count("\n") == 1


def test_a_failing_task_is_reported_and_the_others_finish(tiny, tmp_path, cli):
    out = tmp_path / "sweep"
    r = cli("sweep", "--config", tiny, "--grid", f"curriculum.bg_learning_rate=0.05,{NAN_LR}",
            "--quiet", "--out", str(out), env=faults(f"nan-weight@{NAN_LR}"))
    assert r.returncode == 1
    lines = [x for x in r.stderr.splitlines() if "error" in x]
    assert len(lines) == 1
    assert f"curriculum.bg_learning_rate={NAN_LR} seed 0" in lines[0] and "NaN" in lines[0]
    table = pl.read_parquet(out / "results.parquet")
    assert table["status"].to_list() == ["complete", "failed"]
    assert "NaN" in table["error"][1] and table["final_rms_BG"][1] is None
    assert json.loads((out / "sweep.json").read_text())["status"] == "failed"
    assert "## Failed tasks" in (out / "report.md").read_text()
    assert read_log(out / f"curriculum.bg_learning_rate={NAN_LR}" / "rep-000.mcap").complete


def test_a_dying_worker_fails_its_task_only():
    jobs = [Job(ExperimentConfig(), "", i, "/nonexistent", "off") for i in range(4)]
    results = {}
    assert run_local([(j.index, j) for j in jobs], 2,
                     lambda key, job, res: results.__setitem__(key, res), fn=echo_or_die)
    assert sorted(results) == [0, 1, 2, 3]
    assert [results[i]["completed"] for i in range(4)] == [True, False, True, True]
    assert "worker process died" in results[1]["error"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("args, message", [
    (["--grid", "curriculum.epochs=1,2"], "unknown config key curriculum.epochs"),
    (["--grid", "curriculum.bg_epochs="], "empty value list"),
    (["--grid", "network.architecture=modular,ring"], "network.architecture must be one of"),
    (["--grid", "imitation.alpha=0.4", "--grid", "imitation.alpha=0.6"], "given twice"),
    ([], "needs at least one --grid"),
    (["--grid", "network.input_units=26,30"],  # each value is valid, one combination is not
     "combination network.input_units=30: the lexicon has 26 input units"),
    (["--grid", "imitation.alpha=0.5", "--engine", "ray", "--address", "127.0.0.1:{port}"],
     "cannot reach a Ray cluster at 127.0.0.1:"),
])
def test_bad_input_is_one_line_and_nothing_starts(cli, tmp_path, args, message):
    out = tmp_path / "sweep"
    args = [a.format(port=_free_port()) for a in args]
    r = cli("sweep", "--quiet", "--preset", "smoke", *args, "--out", str(out), timeout=60)
    assert r.returncode == 2
    assert message in r.stderr and r.stderr.count("\n") == 1, r.stderr
    assert not out.exists()


def test_a_folder_that_is_not_a_sweep_is_never_used(cli, tmp_path):
    out = tmp_path / "sweep"
    out.mkdir()
    (out / "precious.txt").write_text("keep me")
    r = cli("sweep", "--quiet", "--grid", "imitation.alpha=0.5", "--out", str(out))
    assert r.returncode == 2 and "not a sweep folder" in r.stderr
    assert sorted(p.name for p in out.iterdir()) == ["precious.txt"]
