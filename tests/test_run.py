"""`grounding run` end to end, as a user runs it: folder, summary, determinism, bad input,
Ctrl-C and a killed run."""

import json
import os
import signal
import subprocess
import sys
import time
import warnings

import numpy as np
import pytest
from conftest import NAN_LR, faults

from grounding.logging.reader import read_log

QUICK = ["--preset", "smoke", "--no-report", "--no-replay", "--quiet"]


def test_smoke_run_leaves_a_complete_run_folder(cli, tmp_path):
    out = tmp_path / "run"
    r = cli("run", *QUICK, "--out", str(out), "--seed", "7")
    assert r.returncode == 0, r.stderr
    for name in ("config.toml", "manifest.json", "rep-000.mcap", "rep-000.json",
                 "summary.json", "checkpoints/rep-000-TEST.npz"):
        assert (out / name).exists(), name
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "complete" and manifest["logs"] == ["rep-000.mcap"]
    summary = json.loads((out / "summary.json").read_text())
    for level in ("BG", "HG1", "HG2"):
        for metric in ("final_rms", "average_rms"):
            assert set(summary["levels"][level][metric]) == {"mean", "sd"}
    assert len(summary["words"]) == 16
    assert {"level", "final_rms", "average_rms", "success_rate"} <= set(summary["words"]["GRAB"])
    rep = summary["replications"][0]
    assert rep["seed"] == int(np.random.SeedSequence([7, 0]).generate_state(1)[0])
    log = read_log(out / "rep-000.mcap")
    assert log.complete and len(log.steps) == rep["steps"]
    assert np.array_equal(log.steps["step"], np.arange(len(log.steps)))


def test_same_seed_and_config_give_identical_step_data(cli, logged_smoke, tmp_path):
    """The smoke preset's two replications run again, with --jobs 1 (one worker process, one
    replication after the other), log the bytes conftest's ``logged_smoke`` logged (the same
    command on the default --jobs: both at once, on two cores or more)."""
    r = cli("run", *QUICK, "--out", str(tmp_path / "b"), "--jobs", "1", "--replications", "2")
    assert r.returncode == 0, r.stderr
    runs = [[read_log(folder / f"rep-00{i}.mcap").steps.tobytes() for i in range(2)]
            for folder in (logged_smoke, tmp_path / "b")]
    assert runs[0] == runs[1]
    assert runs[0][0] != runs[0][1]  # replications differ


def test_an_existing_run_folder_is_never_overwritten(cli, tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "precious.txt").write_text("keep me")
    r = cli("run", *QUICK, "--out", str(out))
    assert r.returncode == 2
    assert "never overwritten" in r.stderr and r.stderr.count("\n") == 1
    assert (out / "precious.txt").read_text() == "keep me"


@pytest.mark.parametrize("args, message", [
    (["--set", "network.architecture=ring"], "network.architecture must be one of"),
    (["--set", "curriculum.epochs=3"], "unknown config key curriculum.epochs"),
    (["--set", "curriculum.bg_epochs=-2"], "curriculum.bg_epochs must be in [0, 65535]"),
    (["--set", "imitation.alpha=fast"], "imitation.alpha must be a number"),
    (["--preset", "nope"], "unknown preset"),
    (["--config", "/nonexistent.toml"], "cannot read config"),
])
def test_bad_config_is_one_line_and_nonzero(cli, tmp_path, args, message):
    r = cli("run", "--quiet", "--out", str(tmp_path / "run"), *args)
    assert r.returncode == 2
    assert message in r.stderr and r.stderr.count("\n") == 1, r.stderr
    assert not (tmp_path / "run").exists()


def test_bad_lexicon_is_one_line_and_nonzero(cli, tmp_path):
    lex = tmp_path / "lex.toml"
    lex.write_text('basic = ["A", "B"]\ndescriptions = ["C is A and D"]\n')
    r = cli("run", *QUICK, "--out", str(tmp_path / "run"), "--set", f'lexicon="{lex}"')
    assert r.returncode == 2 and "unknown word D" in r.stderr


def test_a_nan_weight_stops_the_run_and_keeps_the_log(cli, tmp_path):
    out = tmp_path / "run"
    r = cli("run", *QUICK, "--out", str(out), "--set", f"curriculum.bg_learning_rate={NAN_LR}",
            env=faults(f"nan-weight@{NAN_LR}"))
    assert r.returncode == 1
    assert "NaN" in r.stderr and "stage BG, epoch 0" in r.stderr
    log = read_log(out / "rep-000.mcap")
    assert log.complete and len(log.steps) > 0
    assert json.loads((out / "manifest.json").read_text())["status"] == "failed"


def _start_long_run(out):
    cmd = [sys.executable, "-m", "grounding.cli.main", "run", "--out", str(out), "--quiet",
           "--no-report", "--no-replay", "--set", "curriculum.bg_epochs=400"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    log = out / "rep-000.mcap"
    deadline = time.time() + 60
    while time.time() < deadline:  # wait until a few chunks are on disk
        if log.exists() and log.stat().st_size > 3_000_000:
            return proc
        time.sleep(0.2)
    proc.kill()
    raise AssertionError("the run did not start logging")


def test_ctrl_c_stops_cleanly_and_keeps_a_finished_log(tmp_path):
    out = tmp_path / "run"
    proc = _start_long_run(out)
    os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    log = read_log(out / "rep-000.mcap")
    assert log.complete  # finished properly: summary and index written
    assert np.array_equal(log.steps["step"], np.arange(len(log.steps)))
    assert json.loads((out / "manifest.json").read_text())["status"] == "interrupted"
    assert json.loads((out / "summary.json").read_text())["replications"][0]["stopped_at"]


def test_a_killed_run_leaves_a_readable_log(tmp_path):
    out = tmp_path / "run"
    proc = _start_long_run(out)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        log = read_log(out / "rep-000.mcap")
    assert not log.complete and caught
    assert len(log.steps) > 1000
    assert np.array_equal(log.steps["step"], np.arange(len(log.steps)))


def test_a_python_caller_gets_what_the_command_gives(tmp_path, undrawn_figures):
    """grounding.experiment.run writes the run folder, its report and its replay, and every
    log carries the resolved config ([run] included) and the output map.  (The report's
    figures are built, not drawn: conftest's ``undrawn_figures``.)"""
    import tomllib

    from grounding.config.experiment import load_config
    from grounding.core.body import OUTPUT_JOINTS, OutputMap
    from grounding.experiment import run

    config = load_config(preset="smoke", overrides={"run": {"jobs": 1}})
    outcome = run(config, tmp_path / "run", show_progress=False)
    assert outcome.status == "complete" and not outcome.errors and not outcome.skipped
    assert outcome.report == tmp_path / "run" / "report"
    assert (outcome.report / "report.html").exists()
    assert outcome.replay == tmp_path / "run" / "replay.rrd" and outcome.replay.exists()
    log = read_log(tmp_path / "run" / "rep-000.mcap")
    assert tomllib.loads(log.metadata["config"]["toml"])["run"]["jobs"] == 1
    assert OutputMap.from_metadata(log.metadata).joints == OUTPUT_JOINTS


def test_run_options_come_from_the_config(cli, tmp_path):
    config = tmp_path / "c.toml"
    config.write_text('[run]\nlog = "trials"\nreport = false\nreplay = false\n')
    r = cli("run", "--preset", "smoke", "--config", str(config), "--quiet",
            "--out", str(tmp_path / "run"))
    assert r.returncode == 0, r.stderr
    manifest = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert manifest["log_level"] == "trials"
    assert not (tmp_path / "run" / "report").exists()
    assert not (tmp_path / "run" / "replay.rrd").exists()
