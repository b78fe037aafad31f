"""pytest plugin for the mutation run (bench/mutation.py); never loaded by the normal suite.

mutmut loads it with ``-p tests.mutation_plugin`` ([tool.mutmut] pytest_add_cli_args) into
every pytest session it starts inside its mutants folder: the stats run (which records which
tests call which function), the clean run, and one session per mutant.  It does five things
mutmut cannot know about this project:

- It keeps only the tests that pyproject.toml's [tool.grounding.mutation] tests lists (globs):
  mutmut is given all of tests/, because it forgets every verdict when its own test selection
  changes, and a new test file should not cost a whole run.
- It checks that ``grounding`` is imported from the mutants folder.  An editable install maps
  ``grounding.*`` to the repository's folders; if that mapping won, every mutant would survive
  and the score would be a lie, so the session stops instead.
- It lets the processes a test starts see the mutants: the CLI that ``run_cli`` starts and the
  pool workers that start in turn get the mutants folder on PYTHONPATH (the active mutant's
  name they inherit from MUTANT_UNDER_TEST).  In the stats run they also get
  tests/mutation_hooks/ (its sitecustomize.py writes the functions they call to a file), so a
  function that only a subprocess calls is still credited to the test that started it.
- It credits what a module- or session-scoped fixture calls to every test that uses the
  fixture, not only to the first one (mutmut's default: hits go to the test running when they
  happen).  A mutant in the curriculum would otherwise be tried against one test of
  tests/test_science.py, whichever set up the learning run first, not the one that checks it.
- It runs a mutant's tests cheapest first (its own time plus its fixtures' set-up, as the stats
  run measured them), so that a mutant a unit test kills never waits for a learning run, and
  writes one line per mutant to mutation-sessions.log in the mutants folder: its wall time,
  the tests it ran, and the test that killed it (bench/mutation.py reports from it).
"""

from __future__ import annotations

import fnmatch
import json
import os
import time
import tomllib
from pathlib import Path

import pytest

HOOKS = Path(__file__).parent / "mutation_hooks"  # sitecustomize.py for subprocesses
COSTS = "mutation-costs.json"  # in the mutants folder: per test, its cost in seconds
SESSIONS = "mutation-sessions.log"  # in the mutants folder: one JSON line per mutant tried


def _trying() -> bool:
    """A session that tries a mutant (not the stats, clean, forced-fail or listing run)."""
    return _mutant() not in ("", "stats", "fail", "list_all_tests", "mutant_generation")


def _mutant() -> str:
    return os.environ.get("MUTANT_UNDER_TEST", "")


def _stats_mode() -> bool:
    return _mutant() == "stats"


def _state():
    from mutmut.state import state

    return state()


# ------------------------------------------------------------------ set-up
def pytest_configure(config):
    here = Path.cwd().resolve()  # mutmut runs every session inside its mutants folder
    import grounding.learner.network as probe

    where = Path(probe.__file__).resolve()
    if not where.is_relative_to(here):
        raise pytest.UsageError(f"the mutation run imports grounding from {where.parent}, not "
                                f"from the mutants folder {here}: every mutant would survive")
    paths = [str(here)] + ([str(HOOKS)] if _stats_mode() else [])
    old = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p and p not in paths]
    os.environ["PYTHONPATH"] = os.pathsep.join(paths + old)
    if _stats_mode():
        hits = here / "subprocess-hits"
        hits.mkdir(exist_ok=True)
        for f in hits.iterdir():
            f.unlink()
        os.environ["MUTATION_HITS"] = str(hits)


def _drain() -> set[str]:
    """The functions subprocesses have called since the last drain (stats run only)."""
    folder = os.environ.get("MUTATION_HITS")
    names: set[str] = set()
    if not folder:
        return names
    for f in Path(folder).glob("*.hits"):
        names.update(line for line in f.read_text().splitlines() if line)
        f.unlink()
    return names


# ------------------------------------------------------------------ the stats run
_fixture_hits: dict[int, set[str]] = {}  # id(FixtureDef) of a wider-scoped fixture -> hits
_fixture_cost: dict[int, float] = {}  # the same fixtures' set-up time
_costs: dict[str, float] = {}  # nodeid -> call time + the set-up of its wider fixtures


@pytest.hookimpl(hookwrapper=True)
def pytest_fixture_setup(fixturedef, request):
    if not _stats_mode():
        yield
        return
    st = _state()
    outer, st._stats = st._stats, set()
    start = time.perf_counter()
    try:
        yield
    finally:
        hits = st._stats | _drain()
        st._stats = outer | hits
        if fixturedef.scope != "function":
            _fixture_hits.setdefault(id(fixturedef), set()).update(hits)
            _fixture_cost[id(fixturedef)] = (_fixture_cost.get(id(fixturedef), 0.0)
                                             + time.perf_counter() - start)


def _wide_fixtures(item) -> list:
    defs = getattr(item, "_fixtureinfo", None)
    if defs is None:
        return []
    return [fd for name in item.fixturenames for fd in defs.name2fixturedefs.get(name, ())
            if fd.scope != "function"]


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_teardown(item, nextitem):
    if not _stats_mode():
        return
    extra = _drain()
    for fd in _wide_fixtures(item):
        extra |= _fixture_hits.get(id(fd), set())
    st = _state()
    st._stats |= extra
    # mutmut times a test by its call alone, and sets a mutant's time-out from the times of its
    # tests: a test whose learning run is a shared fixture would look instant, and a mutant
    # timed out while that run is set up would count as killed
    if item.nodeid in st.duration_by_test:
        st.duration_by_test[item.nodeid] += sum(_fixture_cost.get(id(fd), 0.0)
                                                for fd in _wide_fixtures(item))


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item):
    start = time.perf_counter()
    yield
    if _stats_mode():
        _costs[item.nodeid] = time.perf_counter() - start + sum(
            _fixture_cost.get(id(fd), 0.0) for fd in _wide_fixtures(item))


def pytest_sessionfinish(session):
    if _stats_mode() and _costs:
        path = Path.cwd() / COSTS
        known = json.loads(path.read_text()) if path.exists() else {}
        known.update(_costs)
        path.write_text(json.dumps(known, indent=1, sort_keys=True))


# ------------------------------------------------------------------ which tests, in which order
def _selected(nodeid: str, patterns: list[str]) -> bool:
    """A test file's glob selects its tests; a glob that starts with ``!`` and names tests
    (``file::name*``) takes those out again."""
    file = nodeid.split("::")[0]
    chosen = any(fnmatch.fnmatch(file, p) for p in patterns if not p.startswith("!"))
    return chosen and not any(fnmatch.fnmatch(nodeid, p[1:]) for p in patterns
                              if p.startswith("!"))


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(session, config, items):
    """Only the mutation run's tests; for a mutant, cheapest first, a module's tests kept
    together (so its fixtures are set up once)."""
    pyproject = tomllib.loads((Path(config.rootpath) / "pyproject.toml").read_text())
    patterns = pyproject["tool"]["grounding"]["mutation"]["tests"]
    if os.environ.get("MUTATION_TESTS"):  # bench/mutation.py --tests
        patterns = os.environ["MUTATION_TESTS"].split(",")
    keep = [it for it in items if _selected(it.nodeid, patterns)]
    if len(keep) != len(items):
        config.hook.pytest_deselected(items=[it for it in items
                                             if not _selected(it.nodeid, patterns)])
        items[:] = keep
    if not _trying():
        return
    path = Path.cwd() / COSTS
    if not path.exists():
        return
    costs = json.loads(path.read_text())

    def cost(item) -> float:
        return costs.get(item.nodeid, 1.0)

    first: dict[str, float] = {}
    for item in items:
        module = item.nodeid.split("::")[0]
        first[module] = min(first.get(module, float("inf")), cost(item))
    items.sort(key=lambda it: (first[it.nodeid.split("::")[0]], it.nodeid.split("::")[0],
                               cost(it)))


_session = {"start": 0.0, "ran": 0, "killer": None}


def pytest_sessionstart(session):
    _session.update(start=time.perf_counter(), ran=0, killer=None)


def pytest_runtest_logreport(report):
    if not _trying():
        return
    if report.when == "call" or (report.when == "setup" and report.failed):
        _session["ran"] += 1
    if report.failed and _session["killer"] is None:
        _session["killer"] = report.nodeid


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    if not _trying():
        return
    line = {"mutant": _mutant(), "wall_s": round(time.perf_counter() - _session["start"], 3),
            "tests_run": _session["ran"], "killed_by": _session["killer"]}
    with open(Path.cwd() / SESSIONS, "a") as f:
        f.write(json.dumps(line) + "\n")
