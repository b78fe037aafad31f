import os
import subprocess
import sys

import pytest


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
