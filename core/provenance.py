"""Where a run came from: the source commit (when the package runs from a git checkout) and the
host, for the manifest and ``grounding --version``.

The commit is asked of git itself, for the folder this package's source is in, and only when
that folder is the top of a git work tree (an editable install of a clone): an installed wheel,
or a source tree without git, records no commit rather than a wrong one.  A tree with changes
not committed says so (``+ uncommitted changes``), since then the commit alone does not
reproduce the run.  None of this goes into the logs: a log's bytes depend only on the seed, the
config and the code.
"""

from __future__ import annotations

import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path

SOURCE = Path(__file__).resolve().parents[1]  # the repository root of an editable install
DISTRIBUTION = "grounding-transfer"


def _git(*args: str) -> str | None:
    try:
        # --no-optional-locks: a status must not take the index's lock from a user's commit
        done = subprocess.run(["git", "--no-optional-locks", "-C", str(SOURCE), *args],
                              capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def commit() -> str | None:
    """``<hash>`` or ``<hash> + uncommitted changes`` of the checkout the code runs from, or
    None when it does not run from one."""
    if not (SOURCE / ".git").exists() or _git("rev-parse", "--show-toplevel") is None:
        return None
    if Path(_git("rev-parse", "--show-toplevel") or "").resolve() != SOURCE:
        return None
    head = _git("rev-parse", "HEAD")
    if head is None:
        return None
    dirty = _git("status", "--porcelain", "--untracked-files=no")
    return f"{head} + uncommitted changes" if dirty else head


def host() -> dict[str, str | int]:
    """The machine: its name, CPU model and cores, and the OS."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"name": platform.node(), "cpu": cpu, "cores": os.cpu_count() or 0,
            "os": platform.platform()}


def provenance() -> dict:
    """What a manifest records of where its run came from."""
    out: dict = {"host": host()}
    found = commit()
    if found is not None:
        out["commit"] = found
    return out


def version_line() -> str:
    """``grounding --version``: the distribution's version, and the commit if from a checkout."""
    try:
        number = metadata.version(DISTRIBUTION)
    except metadata.PackageNotFoundError:
        number = "unknown (not installed)"
    found = commit()
    return f"grounding {number} ({DISTRIBUTION}" + (f", commit {found}" if found else "") + ")"
