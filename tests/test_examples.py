"""Every script in examples/ runs on a real smoke run, as docs/ANALYSIS.md shows it, so the
worked example cannot rot; outputs are never overwritten."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "hidden_units.py"


def _run(*args: str):
    return subprocess.run([sys.executable, str(EXAMPLE), *args], capture_output=True,
                          text=True, timeout=120)


def test_the_hidden_unit_example_runs_on_a_smoke_run(logged_smoke, tmp_path):
    fig = tmp_path / "fig.png"
    r = _run(str(logged_smoke), "--out", str(fig))
    assert r.returncode == 0, r.stderr
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for word in ("GRAB", "CARRY", "other words", "CLOSE_LEFT_ARM"):
        assert word in r.stdout
    assert list(tmp_path.iterdir()) == [fig]  # no temporary file left behind


def test_the_example_never_overwrites(logged_smoke, tmp_path):
    fig = tmp_path / "fig.png"
    fig.write_bytes(b"mine")
    r = _run(str(logged_smoke), "--out", str(fig))
    assert r.returncode == 2 and fig.read_bytes() == b"mine"
    assert len(r.stderr.strip().splitlines()) == 1 and "exists" in r.stderr


@pytest.mark.parametrize("bad", ["no-such-run", "not-a-log.mcap"])
def test_a_bad_run_is_one_line(tmp_path, bad):
    path = tmp_path / bad
    if bad.endswith(".mcap"):
        path.write_bytes(b"not mcap")
    r = _run(str(path), "--out", str(tmp_path / "fig.png"))
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and r.stderr.startswith("error: ")
    assert not (tmp_path / "fig.png").exists()


def test_the_documented_study_is_the_scripts():
    """docs/ANALYSIS.md shows the study's lines; they must be the script's, in order."""
    doc = (ROOT / "docs" / "ANALYSIS.md").read_text()
    block = re.search(r"<!-- examples/hidden_units.py: study -->\n```python\n(.*?)```", doc,
                      re.S)
    assert block, "the worked example's code block is missing from docs/ANALYSIS.md"
    script = EXAMPLE.read_text()
    shown = block.group(1)
    assert shown in script, "docs/ANALYSIS.md's study differs from examples/hidden_units.py"
