"""The repository layout must never shadow the standard library (DESIGN.md, Layout)."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_stdlib_logging_is_imported_from_the_repository_root():
    code = ("import logging, sys; import grounding.logging.schema; "
            "print(logging.__file__); print(hasattr(logging, 'getLogger'))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout.split()
    assert not out[0].startswith(str(ROOT)), out[0]
    assert out[1] == "True"


def test_logging_folder_has_no_init():
    assert not (ROOT / "logging" / "__init__.py").exists()


def test_parts_do_not_import_upwards():
    """sim and logging know nothing of learner or analysis; analysis never imports sim or
    learner (DESIGN.md: arrows point one way)."""
    forbidden = {"sim": ("grounding.learner", "grounding.analysis", "grounding.logging"),
                 "logging": ("grounding.learner", "grounding.analysis", "grounding.sim"),
                 "analysis": ("grounding.learner", "grounding.sim")}
    for folder, names in forbidden.items():
        for path in (ROOT / folder).glob("*.py"):
            text = path.read_text()
            for name in names:
                assert f"import {name}" not in text and f"from {name}" not in text, \
                    f"{path.relative_to(ROOT)} imports {name}"
