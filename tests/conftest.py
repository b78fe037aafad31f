import fcntl
import os
import shutil
import signal
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import pytest

# the fakes (tools/fake_logs.py, tools/fake_runs.py) and the developer tools the tests import
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))

import talk_support  # noqa: E402
from report_support import UNDRAWN_MAIN, undrawn_save  # noqa: E402


def pytest_configure(config):
    """Ctrl-C reaches the programs the tests start, as it reaches a user's.  A suite started
    where SIGINT is ignored (a non-interactive shell's background job, `nohup`) would pass
    that on through exec, and every test that interrupts a child would wait for nothing; a
    Python handler here is reset to the default in each child instead."""
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


FAULTS = Path(__file__).parent / "faults" / "inject"  # sitecustomize.py: see its docstring
NAN_LR = 0.0123  # the learning rate at which fault nan-weight@NAN_LR poisons a weight


def faults(*names: str) -> dict[str, str]:
    """The environment that injects ``names`` into a CLI run and all its worker processes."""
    return {"PYTHONPATH": str(FAULTS), "GROUNDING_FAULTS": ",".join(names)}


def run_cli(*args: str, env: dict | None = None, timeout: float = 120, figures: bool = True):
    """Run the installed `grounding` command as a user would, in its own process
    (``figures=False``: with the report's figures built but not drawn, tests/report_support.py,
    for a test that never looks at them)."""
    e = dict(os.environ)
    if env is not None:
        e.update(env)
    main = ["-m", "grounding.cli.main"] if figures else ["-c", UNDRAWN_MAIN]
    return subprocess.run([sys.executable, *main, *args],
                          capture_output=True, text=True, timeout=timeout, env=e)


# ---------------------------------------------------------------------- made once a session
def shared(tmp_path_factory, name: str, make: Callable[[Path], object]) -> Path:
    """``<session temp>/shared/<name>``, made by ``make(path)`` once per test session.

    Under pytest-xdist a session-scoped fixture is made once per worker; what this makes is
    made once for all of them, by the first worker that asks, while the others wait for it (a
    lock file), and then read by every worker, so it must never be changed (copy it first).
    Without workers it is made in this process's own temp folder, as any fixture is.
    ``make`` must not ask for another shared thing (it runs holding the lock)."""
    base = tmp_path_factory.getbasetemp()
    root = (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "shared"
    target = root / name
    stem = root / name.replace("/", "-")
    target.parent.mkdir(parents=True, exist_ok=True)
    with open(f"{stem}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file is closed
        done = Path(f"{stem}.done")
        if not done.exists():
            if target.exists():  # what a worker whose `make` failed left behind
                shutil.rmtree(target)
            make(target)
            done.touch()
    return target


def _smoke_run(out: Path, *extra: str, preset: str = "smoke") -> None:
    r = run_cli("run", "--preset", preset, *extra, "--no-report", "--no-replay", "--quiet",
                "--out", str(out), timeout=300)
    assert r.returncode == 0, r.stderr


def trained(tmp_path_factory, name: str) -> Path:
    """talk_support's trained run ``name``, made once per session (``shared``)."""
    return shared(tmp_path_factory, f"talk-run-{name}",
                  lambda folder: talk_support.trained_run(folder.parent, name))


@pytest.fixture(scope="session")
def cli():
    return run_cli


@pytest.fixture(scope="session")
def logged_run(tmp_path_factory):
    """A real smoke run with its log of every step and its checkpoints (no report, no replay),
    made once per session by `grounding run`: for the tests that read or damage a log (copy
    it first to change it)."""
    return shared(tmp_path_factory, "logged-run/run", _smoke_run)


@pytest.fixture(scope="session")
def learned(tmp_path_factory):
    """The learning fixture (``--preset learning``: three basic words, GRAB and CARRY, every
    word learned), run by `grounding run` with its log and checkpoints (no report, no
    replay), once per session: tests/test_science.py's contracts and tests/test_oracle.py's
    comparisons read it."""
    return shared(tmp_path_factory, "learned/run",
                  lambda out: _smoke_run(out, preset="learning"))


@pytest.fixture(scope="session")
def smoke_run(tmp_path_factory):
    """A real smoke run, trained once per session: the checkpoints the talk tests load."""
    return trained(tmp_path_factory, "smoke")


@pytest.fixture
def run(smoke_run, tmp_path):
    """A private copy of the smoke run, so no two tests' talk logs meet (modules that need
    another run define their own ``run``)."""
    return talk_support.copy_run(smoke_run, tmp_path)


@pytest.fixture(scope="session")
def logged_smoke(tmp_path_factory):
    """A real two-replication smoke run with step logs (seconds; no report, no replay), made
    once per session: what the lazy scans, the reports and the examples read."""
    return shared(tmp_path_factory, "logged-smoke/run",
                  lambda out: _smoke_run(out, "--replications", "2"))


class Report(NamedTuple):
    folder: Path  # the report folder
    figures: dict  # file name -> the matplotlib figure saved there (closed, still readable)


@pytest.fixture(scope="session")
def smoke_report(logged_smoke, tmp_path_factory):
    """The real report of the two-replication smoke run, every figure drawn and saved by the
    product's own ``plots.save``, written where a run folder's report goes (``<run>/report``,
    of a copy of the run), once per worker: the tests that look at a report's figures and
    paper values read this one (tests/test_analysis_report.py, tests/test_contract_report.py;
    they run on one worker, ``GROUPS`` below).  Each figure is kept for a look at what it
    drew."""
    from grounding.analysis import plots
    from grounding.analysis.report import write_report

    run = shutil.copytree(logged_smoke, tmp_path_factory.mktemp("reported") / "run")
    figures = {}
    real_save = plots.save

    def keep(fig, path):
        figures[path.name] = fig
        return real_save(fig, path)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(plots, "save", keep)
        folder = write_report(run, workers=1)
    assert plots.save is real_save
    return Report(folder, figures)


@pytest.fixture
def undrawn_figures(monkeypatch):
    """Reports written in this test build their figures but do not draw them
    (tests/report_support.py): for a test that never looks at a figure."""
    from grounding.analysis import plots

    monkeypatch.setattr(plots, "save", undrawn_save)


# ---------------------------------------------------------------------- xdist scheduling
# The tests that share an expensive per-worker fixture run on one worker (`--dist loadgroup`,
# pyproject.toml): a test that uses one of these fixtures, directly or through another, goes
# to its group.  (The things many modules read are made once for all workers: ``shared``.)
GROUPS = {
    "smoke_report": "smoke-report",  # a report with its figures drawn, ~10 s
    "sequential": "science",  # tests/test_science.py's sequential learning run
    "demo": "sim-demo",  # tests/test_sim_demo.py: `grounding demo` under each motor
    "smoke_logs": "demonstrator-replay",  # tests/test_demonstrator_replay.py
    "local_sweep": "local-sweep",  # tests/test_sweep.py
}
# loadgroup sends the groups out first, the largest first, then every other test in the order
# collected: these start first (in this order), the tests of a second or a few of a
# process's start-up each, so that at the end no worker is still in one of them while the
# other has run out of tests.  The Ray test alone takes ~20 s, most of it Ray's start-up.
START_FIRST = ("tests/test_sweep_ray.py", "tests/test_sweep.py", "tests/faults/",
               "tests/test_run.py", "tests/test_talk_", "tests/test_analysis_")


def _start(item) -> int:
    return next((i for i, p in enumerate(START_FIRST) if item.nodeid.startswith(p)),
                len(START_FIRST))


def pytest_collection_modifyitems(config, items):
    if not os.environ.get("PYTEST_XDIST_WORKER"):
        return  # one process: nothing to group or to start first
    items.sort(key=_start)  # stable: each file's tests stay in their order
    for item in items:
        groups = sorted({GROUPS[f] for f in item.fixturenames if f in GROUPS})
        if groups:
            item.add_marker(pytest.mark.xdist_group("+".join(groups)))
