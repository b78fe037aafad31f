"""Provenance: `grounding --version`, and the manifest's commit (from a git checkout only) and
host."""

import subprocess
import sys
from pathlib import Path

from grounding.core import provenance, runfolder

ROOT = Path(__file__).resolve().parents[1]


def _head() -> str | None:
    done = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True,
                          text=True)
    return done.stdout.strip() if done.returncode == 0 else None


def test_version_names_the_distribution_and_the_commit():
    done = subprocess.run([sys.executable, "-m", "grounding.cli.main", "--version"],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    line = done.stdout.strip()
    assert line.startswith("grounding ") and "grounding-transfer" in line
    head = _head()
    assert (f"commit {head}" in line) if head else "commit" not in line


def test_the_manifest_records_the_commit_and_the_host():
    made = runfolder.manifest(replications=1, seed=0, log_level="steps", status="running",
                              command="grounding run")
    assert made["host"]["cores"] >= 1 and made["host"]["name"] is not None
    head = _head()
    if head:
        assert made["commit"].split()[0] == head
    else:
        assert "commit" not in made


def test_no_commit_outside_a_checkout(monkeypatch, tmp_path):
    monkeypatch.setattr(provenance, "SOURCE", tmp_path)
    assert provenance.commit() is None
    assert "commit" not in provenance.provenance()
