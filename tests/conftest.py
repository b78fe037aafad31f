import os
import subprocess
import sys
from pathlib import Path

import pytest
import talk_support

FAULTS = Path(__file__).parent / "faults" / "inject"  # sitecustomize.py: see its docstring
NAN_LR = 0.0123  # the learning rate at which fault nan-weight@NAN_LR poisons a weight


def faults(*names: str) -> dict[str, str]:
    """The environment that injects ``names`` into a CLI run and all its worker processes."""
    return {"PYTHONPATH": str(FAULTS), "GROUNDING_FAULTS": ",".join(names)}


def run_cli(*args: str, env: dict | None = None, timeout: float = 120):
    """Run the installed `grounding` command as a user would, in its own process."""
    e = dict(os.environ)
    if env is not None:
        e.update(env)
    return subprocess.run([sys.executable, "-m", "grounding.cli.main", *args],
                          capture_output=True, text=True, timeout=timeout, env=e)


@pytest.fixture(scope="session")
def cli():
    return run_cli


@pytest.fixture(scope="session")
def logged_run(tmp_path_factory):
    """A real smoke run with its log of every step and its checkpoints (no report, no replay),
    made once per session by `grounding run`: for the tests that read or damage a log (copy
    it first to change it)."""
    out = tmp_path_factory.mktemp("logged-run") / "run"
    r = run_cli("run", "--preset", "smoke", "--quiet", "--no-report", "--no-replay",
                "--out", str(out))
    assert r.returncode == 0, r.stderr
    return out


@pytest.fixture(scope="session")
def smoke_run(tmp_path_factory):
    """A real smoke run, trained once per session: the checkpoints the talk tests load."""
    return talk_support.trained_run(tmp_path_factory.getbasetemp(), "smoke")


@pytest.fixture
def run(smoke_run, tmp_path):
    """A private copy of the smoke run, so no two tests' talk logs meet (modules that need
    another run define their own ``run``)."""
    return talk_support.copy_run(smoke_run, tmp_path)


@pytest.fixture(scope="session")
def logged_smoke(tmp_path_factory):
    """A real two-replication smoke run with step logs (seconds; no report, no replay), made
    once per session: what the lazy scans and the examples read."""
    out = tmp_path_factory.mktemp("logged-smoke") / "run"
    r = run_cli("run", "--preset", "smoke", "--replications", "2", "--no-report", "--no-replay",
                "--quiet", "--out", str(out), timeout=300)
    assert r.returncode == 0, r.stderr
    return out
