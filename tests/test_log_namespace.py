"""`logging/` is a namespace portion: the standard library's logging is never shadowed."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_logging_folder_has_no_init():
    assert not (ROOT / "logging" / "__init__.py").exists()


def test_stdlib_logging_wins_from_the_repository_root():
    code = (
        "import logging, sysconfig, grounding.logging.reader as r;"
        "print(logging.__file__); print(hasattr(logging, 'getLogger')); print(r.__name__)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.split()
    assert not out[0].startswith(str(ROOT / "logging"))
    assert out[1:] == ["True", "grounding.logging.reader"]
