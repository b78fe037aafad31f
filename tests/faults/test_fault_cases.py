"""Issue 14's faults, each as a user meets it: a bad input, a damaged file, a dying worker, a
Ctrl-C at a bad moment, a full disk, a folder the user may not write to.

Every case asserts the same four things: the exit status; that the first line of stderr is the
message (a pattern of it); that there is no traceback; and that nothing that existed before
changed (a SHA-256 of every file of the folders involved, before and after), with no
temporary file left behind.  Some cases check more (what the run folder says afterwards).

Cases refused before any work run in this process (no start-up to pay); the rest run
`grounding` in its own process, with faults injected through ``inject/sitecustomize.py``.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import fault_cases_ends  # noqa: F401  (registers its cases)
import fault_cases_files  # noqa: F401  (registers its cases)
import fault_cases_inputs  # noqa: F401  (registers its cases)
import fault_cases_links  # noqa: F401  (registers its cases)
import fault_cases_runs  # noqa: F401  (registers its cases)
import pytest
from conftest import shared
from fault_registry import CASES, Ctx
from fault_support import (
    can_mount,
    changed,
    grounding,
    grounding_here,
    snapshot,
    temporaries,
)


@pytest.fixture(scope="session")
def mountable():
    """A tmpfs can be mounted (GROUNDING_TEST_NO_TMPFS=1 tries the patched writer instead)."""
    return not os.environ.get("GROUNDING_TEST_NO_TMPFS") and can_mount()


@pytest.fixture(scope="session")
def fault_sweep(tmp_path_factory) -> Path:
    def make(out: Path) -> None:
        r = grounding("sweep", "--preset", "smoke", "--grid", "imitation.alpha=0.5", "--seeds",
                      "1", "--log", "trials", "--quiet", "--out", str(out))
        assert r.code == 0, r.stderr

    return shared(tmp_path_factory, "fault-sweep/sweep", make)


@pytest.mark.parametrize("name", list(CASES))
def test_fault(name, tmp_path, request, mountable):
    make, code, first = CASES[name]
    ctx = Ctx(tmp_path, request.getfixturevalue, mountable)
    try:
        call = make(ctx)
        before = snapshot(*call.watch)
        if call.here:
            result = grounding_here(*call.args)
        else:
            result = grounding(*call.args, faults=call.faults, obey_modes=call.obey_modes,
                               env=call.env, stdin=call.stdin, descriptors=call.descriptors)
        assert "Traceback" not in result.stderr + result.stdout, result.stderr
        assert result.code == code, (result.code, result.stderr, result.stdout[-2000:])
        assert re.search(first, result.first_line), (first, result.stderr)
        assert not changed(before, snapshot(*call.watch)), "a file that existed changed"
        assert not temporaries(*call.watch), "a temporary file was left behind"
        if call.after is not None:
            call.after(result)
    finally:
        for cleanup in reversed(ctx.cleanups):
            cleanup()
        for disk in reversed(ctx.disks):
            disk.__exit__(None, None, None)


def test_there_are_enough_cases():
    assert len(CASES) >= 40
