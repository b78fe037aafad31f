"""The registry of the fault cases, and what a case is made of: the command it runs,
what it must leave alone, and the checks of what it leaves (fault_cases_*.py define the cases,
test_fault_cases.py runs them)."""

from __future__ import annotations

import json
import shutil
import socket
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from fault_support import Result, read_only, small_disk

SMOKE = ("--preset", "smoke", "--quiet", "--no-report", "--no-replay")
TRIALS = (*SMOKE, "--log", "trials")


@dataclass
class Call:
    """What a case runs, and what it must leave alone."""

    args: list[str]
    watch: list[Path]  # folders and files whose every byte must stay as it was
    faults: tuple[str, ...] = ()
    here: bool = False  # refused before any work: run in this process
    obey_modes: bool = False  # file modes apply even to root (fault_support.grounding)
    after: Callable[[Result], None] | None = None  # more checks of what it left
    env: dict[str, str] = field(default_factory=dict)  # more of its environment
    stdin: bytes | None = None  # its standard input
    descriptors: int = 0  # its `ulimit -n` (0: as the tests')


@dataclass
class Ctx:
    tmp: Path
    fixture: Callable[[str], Path]  # pytest's getfixturevalue: the shared runs, on first use
    mount: bool  # a tmpfs can be mounted here
    disks: list = field(default_factory=list)  # open small disks, closed after the case
    cleanups: list = field(default_factory=list)  # called after the case (helper processes)

    @property
    def run(self) -> Path:
        """A logged smoke run (steps, checkpoints), shared: never to be changed."""
        return self.fixture("logged_run")

    @property
    def sweep(self) -> Path:
        """A finished sweep (trials only), shared."""
        return self.fixture("fault_sweep")

    @property
    def talk_source(self) -> Path:
        """A trained smoke run's checkpoints (conftest's smoke_run)."""
        return self.fixture("smoke_run")

    def copy_run(self, name: str = "run") -> Path:
        target = self.tmp / name
        shutil.copytree(self.run, target)
        return target

    def talk_run(self) -> Path:
        target = self.tmp / "talk"
        shutil.copytree(self.talk_source, target)
        return target

    def script(self, *lines: str) -> str:
        path = self.tmp / "lesson.txt"
        path.write_text("\n".join(lines) + "\n")
        return str(path)

    def disk(self, free_kb: int = 0, only: str = "") -> tuple[Path, tuple]:
        """A full (or nearly full) disk; ``only``: without a tmpfs, which file to refuse."""
        manager = small_disk(self.tmp / f"disk{len(self.disks)}", free_kb, self.mount, only)
        self.disks.append(manager)
        return manager.__enter__()

    def read_only(self) -> Path:
        return read_only(self.tmp / "ro")


CASES: dict[str, tuple[Callable[[Ctx], Call], int, str]] = {}


def case(code: int, first: str):
    """Register a case: its exit status and a pattern the first line of stderr matches."""
    def register(fn):
        CASES[fn.__name__.removeprefix("case_")] = (fn, code, first)
        return fn
    return register


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def read_manifest(folder: Path) -> dict:
    return json.loads((folder / "manifest.json").read_text())


def read_summary(folder: Path) -> dict:
    return json.loads((folder / "summary.json").read_text())


def as_killed(folder: Path) -> Path:
    """``folder``'s manifest as a run killed outright leaves it (status ``running``), for a
    case that cuts a log as the kill would: under a manifest that says ``complete`` an
    unfinished log is damage (tests/faults/fault_cases_ends.py)."""
    manifest = read_manifest(folder) | {"status": "running"}
    (folder / "manifest.json").write_text(json.dumps(manifest))
    return folder


def run_setting(ctx: Ctx, *settings: str) -> Call:
    """`grounding run` with ``--set`` for each setting, refused before any folder is made."""
    sets = [arg for setting in settings for arg in ("--set", setting)]
    return Call(["run", *SMOKE, *sets, "--out", str(ctx.tmp / "r")], [ctx.tmp], here=True,
                after=lambda r: absent(ctx.tmp / "r"))


# ---------------------------------------------------------------------- checks
def absent(path: Path) -> None:
    assert not path.exists(), f"{path} was left behind"


def empty(path: Path) -> None:
    assert path.is_dir() and not any(path.iterdir()), f"{path} was written into"


def status_is(folder: Path, status: str) -> None:
    assert read_manifest(folder)["status"] == status


def not_in(text: str, out: str) -> None:
    assert text not in out


def no_pickle_advice(r: Result) -> None:
    assert "pickle" not in r.stderr
