"""The repository layout: one folder a job, imports one way, and no shadowed standard library
(docs/ARCHITECTURE.md, "The arrows")."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# What each folder's modules may import of the project (docs/ARCHITECTURE.md's table).
# Everything else of `grounding` is forbidden to it; what is not `grounding` is not this test's
# business.
MAY_IMPORT = {
    "core": set(),
    "config": {"core"},
    "sim": {"core", "config"},
    "logging": {"core"},
    "learner": {"core", "config", "sim"},
    "analysis": {"core", "config", "logging"},
    "experiment": {"core", "config", "learner", "logging", "analysis"},
    "talk": {"core", "config", "learner", "logging"},
    "cli": {"core", "config", "sim", "learner", "logging", "analysis", "experiment", "talk",
            "configs"},
    "configs": set(),
}
# core holds shared names and formats: the standard library only
CORE_MAY_IMPORT = set(sys.stdlib_module_names) | {"grounding"}


def _imports(path: Path) -> list[tuple[int, str]]:
    """Every absolute import in a module (function-level ones too), with its line."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.append((node.lineno, node.module))
    return out


def _modules(folder: str) -> list[Path]:
    return sorted((ROOT / folder).rglob("*.py"))


def test_every_package_folder_has_a_row():
    folders = {p.parent.relative_to(ROOT).parts[0] for p in ROOT.glob("*/*.py")
               if p.parent.name not in ("tests", "bench", "studies", "tools", "examples", ".venv")}
    assert folders <= set(MAY_IMPORT), folders - set(MAY_IMPORT)
    pyproject = (ROOT / "pyproject.toml").read_text()
    for folder in MAY_IMPORT:
        assert f'"grounding.{folder}" = "{folder}"' in pyproject, folder


@pytest.mark.parametrize("folder", sorted(MAY_IMPORT))
def test_imports_point_one_way(folder):
    allowed = MAY_IMPORT[folder] | {folder}
    for path in _modules(folder):
        for line, name in _imports(path):
            parts = name.split(".")
            if parts[0] == "grounding" and len(parts) > 1:
                assert parts[1] in allowed, \
                    f"{path.relative_to(ROOT)}:{line} imports {name} ({folder} may not)"


def test_core_needs_only_the_standard_library():
    for path in _modules("core"):
        for line, name in _imports(path):
            assert name.split(".")[0] in CORE_MAY_IMPORT, \
                f"{path.relative_to(ROOT)}:{line} imports {name}"


def test_stdlib_logging_is_imported_from_the_repository_root():
    code = ("import logging, sys; import grounding.logging.schema; "
            "import grounding.logging.rerun.export; "
            "print(logging.__file__); print(hasattr(logging, 'getLogger'))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout.split()
    assert not out[0].startswith(str(ROOT)), out[0]
    assert out[1] == "True"


def test_logging_folder_has_no_init():
    assert not (ROOT / "logging" / "__init__.py").exists()


def test_parts_do_not_import_upwards():
    """sim and logging know nothing of learner, experiment, talk or analysis; learner nothing
    of logging (its records go through a recorder the experiment wires to the log), the config
    nothing but core; analysis never imports sim, learner, experiment or talk (arrows point one
    way)."""
    upper = ("grounding.learner", "grounding.experiment", "grounding.talk", "grounding.analysis")
    forbidden = {"sim": (*upper, "grounding.logging"),
                 "logging": (*upper, "grounding.sim"),
                 "learner": ("grounding.logging", "grounding.experiment", "grounding.talk",
                             "grounding.analysis"),
                 "config": (*upper, "grounding.sim", "grounding.logging"),
                 "analysis": ("grounding.learner", "grounding.experiment", "grounding.talk",
                              "grounding.sim")}
    for folder, names in forbidden.items():
        for path in _modules(folder):
            text = path.read_text()
            for name in names:
                assert f"import {name}" not in text and f"from {name}" not in text, \
                    f"{path.relative_to(ROOT)} imports {name}"


def _tracked(*suffixes: str) -> list[Path]:
    """The repository's files (as git knows them, this one's untracked ones included)."""
    listed = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"],
                            cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()
    return [ROOT / p for p in listed if p.endswith(suffixes) and (ROOT / p).is_file()]


def test_nothing_refers_to_a_design_file_outside_the_repository():
    """What the code needs of its design is docs/ARCHITECTURE.md's and the README's."""
    banned = "DESIGN"  # the notes' name, with or without its suffix or a path before it
    found = [f"{p.relative_to(ROOT)}:{i}" for p in _tracked(".py", ".md", ".toml")
             if p != Path(__file__).resolve()
             for i, line in enumerate(p.read_text().splitlines(), 1) if banned in line]
    assert not found, found


def test_no_issue_numbers_in_the_packages_comments_and_docstrings():
    """The story of a change is git's: the package says why, not which issue."""
    import re

    issue = re.compile(r"\bissues? #?[0-9]+", re.IGNORECASE)
    found = [f"{p.relative_to(ROOT)}:{i}" for folder in MAY_IMPORT
             for p in (ROOT / folder).rglob("*.py")
             for i, line in enumerate(p.read_text().splitlines(), 1) if issue.search(line)]
    assert not found, found
