"""The faults whose right ending is not a refusal: two runs racing for one folder (one wins),
the ``--no-verify`` escape hatch (it reads the damaged log and says what it skipped), and a
log that was never finished (read up to its last chunk, with a warning that says so)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

from fault_registry import as_killed
from fault_support import cut, grounding, replace_once

QUICK = ("--preset", "smoke", "--quiet", "--no-report", "--no-replay", "--log", "trials")


def test_two_runs_started_into_one_folder_one_wins(tmp_path):
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "grounding.cli.main", "run", *QUICK, "--out", str(out)]
    runs = [subprocess.Popen([*cmd, "--seed", str(seed)], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True) for seed in (1, 2)]
    done = [(p.wait(timeout=300), p.stderr.read()) for p in runs]
    for p in runs:
        p.stdout.close()
        p.stderr.close()
    codes = sorted(code for code, _ in done)
    assert codes == [0, 2], done
    loser = next(err for code, err in done if code == 2)
    assert "already exists; a run is never overwritten" in loser.splitlines()[0]
    winner = 1 + [code for code, _ in done].index(0)
    assert json.loads((out / "manifest.json").read_text())["seed"] == winner
    assert json.loads((out / "summary.json").read_text())["run_seed"] == winner


def test_no_verify_reads_a_damaged_log_and_says_what_it_skips(logged_run, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(logged_run, out)
    replace_once(out / "rep-000.mcap", b"success_tolerance = 0.1", b"success_tolerance = 0.9")
    refused = grounding("replay", str(out), "--out", str(tmp_path / "a.rrd"))
    assert refused.code == 2 and "does not match its CRC" in refused.stderr
    r = grounding("replay", str(out), "--out", str(tmp_path / "b.rrd"), "--no-verify")
    assert r.code == 0, r.stderr
    assert r.stderr.splitlines()[0] == ("grounding replay: --no-verify: the logs' CRCs are not "
                                        "checked (data section, metadata, summary, chunks)")
    assert (tmp_path / "b.rrd").stat().st_size > 0 and not (tmp_path / "a.rrd").exists()
    assert "CRC" in grounding("replay", "--help").stdout


def test_an_unfinished_log_is_read_to_its_last_chunk_and_called_unfinished(logged_run, tmp_path):
    out = tmp_path / "run"
    as_killed(shutil.copytree(logged_run, out))
    log = out / "rep-000.mcap"
    cut(log, log.stat().st_size - 300)  # the summary and part of the last chunk gone
    r = grounding("replay", str(out), "--stage", "BG", "--out", str(tmp_path / "bg.rrd"))
    assert r.code == 0, r.stderr
    first = r.stderr.splitlines()[0]
    assert first.startswith("grounding replay: warning: ") and "never finished" in first
    assert "not a grounding log" not in r.stderr
