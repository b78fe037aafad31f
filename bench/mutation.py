"""Mutation testing of the science, the analysis and the operator: one command, outside the
default suite.

    .venv/bin/python bench/mutation.py [--fresh] [--jobs N] [--check-equivalent]
                                       [--allow-dirty] [--report-only] [MUTANT ...]

Runs mutmut (the `dev` extra installs it) on the modules [tool.mutmut] only_mutate lists in
pyproject.toml (the network and its kernels, the success rule, the curriculum, grounding
transfer, the episode loop, scoring, the motor and its kernels, the MCAP container; the
analysis's modules that compute a result; the operator) against the tests
[tool.grounding.mutation] tests lists, then prints per module the mutants generated, killed,
survived, timed out and without tests, and the score:

    score = (killed + timeout) / (generated - equivalent - not tried)

where the equivalent mutants are those bench/mutation_equivalent.toml lists, each with the
reason no test can tell it from the original, and a mutant is "not tried" when the run was cut
short or given only some mutants (the score is then of those tried, says so, and the run
fails).  A listed mutant is never run (it would cost every test that reaches it, for
nothing): it is marked skipped before mutmut runs, unless
``--check-equivalent``, which tries them all and fails if one is killed.  The same table,
and every survivor's diff, go to mutants/results.md and mutants/results.json.  Exit status 1
if a module's score is below 95 % (so the whole run's too), or if a mutant listed as
equivalent no longer exists or was killed (the list is then out of date).

mutmut keeps its verdicts in mutants/: a second run tries only the mutants of functions that
changed and re-tries survivors that new or changed tests cover.  ``--fresh`` starts from
nothing (what docs/TESTING.md's timing is of).  ``MUTANT ...`` (names or globs as mutmut prints
them) re-tries only those.

Why a staging tree.  mutmut copies the code it mutates into a folder and names each mutant
after the file's path (``learner/network.py`` -> ``learner.network.x_...``), then only runs a
mutant when a function of the module of that name is called.  Our import package is mapped
from top-level folders ([tool.setuptools.package-dir]) and installed editable, so the tests
import ``grounding.learner.network`` from the repository, a name no path spells.  So this
script copies the package's folders into mutants/grounding/<subpackage>/, where a file's path
is its import name, with pyproject.toml and tests/, and runs mutmut there: its mutants
folder, mutants/mutated/, comes first on sys.path, ahead of the editable install, and
tests/mutation_plugin.py refuses to run if it does not.

Why the kernels run as Python.  The arithmetic of a control step is compiled by numba
(learner/kernels.py, sim/kernels.py).  mutmut does not mutate decorated functions, and the
dispatch it puts in front of each mutated function cannot run inside compiled code, so in the
staging copy the ``@jit`` lines are commented out (line numbers unchanged) and NUMBA_DISABLE_JIT
is set: the kernels run as the plain Python they are written in, which tests/test_kernels.py
holds to the bit against its references, and are mutated like everything else.

Why some functions are marked.  The functions [tool.grounding.mutation] not_mutated names (globs:
the analysis's figure drawing) get ``# pragma: no mutate block`` after their header in the
staging copy, so that mutmut leaves them whole: a figure is drawn from tables the tests check,
and a colour or a font size changed is no behaviour a test should pin.

The source tree is only read.  A modified product .py file (a hand-applied mutation, say) stops
the run before anything is copied, unless ``--allow-dirty``.
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import filecmp
import fnmatch
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))
from mutation_table import TARGET, summarise  # noqa: E402

STAGE = ROOT / "mutants"
EQUIVALENT = ROOT / "bench" / "mutation_equivalent.toml"
JIT_LINE = re.compile(r"^@jit\s*$")
STATUS = {  # mutmut's exit codes (mutmut.stats.status_by_exit_code), as counted here
    1: "killed", 3: "killed", 0: "survived", 5: "no tests", 33: "no tests", 34: "skipped",
    36: "timeout", -24: "timeout", 24: "timeout", 152: "timeout", 255: "timeout",
    -11: "segfault", -9: "segfault", None: "not checked", 37: "type check",
}


# ------------------------------------------------------------------ the staging tree
def dirty_product_files() -> list[str]:
    """Modified or untracked .py files outside tests/, bench/ and docs/."""
    out = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain"], capture_output=True,
                         text=True, check=True).stdout
    paths = [line[3:].strip() for line in out.splitlines()]
    return [p for p in paths if p.endswith(".py")
            and not p.startswith(("tests/", "bench/", "docs/"))]


def _sync_file(src: Path, dst: Path, text: str | None = None) -> None:
    """Write ``dst`` only if it would change, so mutmut's per-file cache keeps its mutants."""
    if text is None:
        if dst.exists() and filecmp.cmp(src, dst, shallow=False):
            return
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, dst)
        return
    if dst.exists() and dst.read_text() == text:
        return
    dst.parent.mkdir(parents=True, exist_ok=True)
    dst.write_text(text)


def _sync_tree(src: Path, dst: Path, transform=None) -> None:
    wanted = set()
    for path in src.rglob("*"):
        if "__pycache__" in path.parts or path.is_dir():
            continue
        rel = path.relative_to(src)
        wanted.add(rel)
        text = transform(path) if transform else None
        _sync_file(path, dst / rel, text)
    if dst.exists():
        for path in list(dst.rglob("*")):
            if path.is_file() and "__pycache__" not in path.parts \
                    and path.relative_to(dst) not in wanted:
                path.unlink()


def _unjit(text: str) -> str:
    """A kernel module's text with its ``@jit`` decorators commented out."""
    if "numba" not in text:
        return text
    return "".join("# @jit  (off for the mutation run: bench/mutation.py)\n"
                   if JIT_LINE.match(line) else line for line in text.splitlines(True))


def _header_ends(text: str, names: list[str]) -> list[int]:
    """The line (0-based) on which the header of each function whose name matches one of
    ``names`` (globs) ends: the line of the colon before its body."""
    tree = ast.parse(text)
    ends = []
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and any(
                fnmatch.fnmatchcase(node.name, n) for n in names):
            ends.append(node.body[0].lineno - 2)  # bodies start on the line after the colon
    return ends


def _unmutated(text: str, names: list[str]) -> str:
    """``text`` with ``# pragma: no mutate block`` after the header of each function that
    ``names`` matches, so that mutmut leaves the whole function alone (line numbers kept)."""
    lines = text.splitlines(True)
    for i in _header_ends(text, names):
        line = lines[i].rstrip("\n")
        if "#" in line or not line.rstrip().endswith(":"):
            raise SystemExit(f"cannot mark the function ending its header on line {i + 1} "
                             f"as not mutated: {line!r}")
        lines[i] = line + "  # pragma: no mutate block\n"
    return "".join(lines)


def _staged(path: Path, names: list[str]) -> str | None:
    """What the staging tree holds of a package file (None: the file as it is)."""
    if path.suffix != ".py":
        return None
    text = path.read_text()
    staged = _unmutated(_unjit(text), names) if names else _unjit(text)
    return None if staged == text else staged


def build_stage(pyproject: dict) -> None:
    """mutants/: the package under grounding/, tests/, the tools/ the tests import (the
    fakes), and pyproject.toml for mutmut."""
    mapping = pyproject["tool"]["setuptools"]["package-dir"]
    not_mutated = pyproject["tool"]["grounding"]["mutation"].get("not_mutated", [])
    folders = sorted(set(mapping.values()))
    for name, folder in mapping.items():
        if any(folder != f and folder.startswith(f + "/") for f in folders):
            continue  # copied with its parent folder
        sub = name.removeprefix("grounding.")
        _sync_tree(ROOT / folder, STAGE / "grounding" / sub,
                   lambda path: _staged(path, not_mutated))
    _sync_tree(ROOT / "tests", STAGE / "tests")
    _sync_tree(ROOT / "tools", STAGE / "tools")
    _sync_file(ROOT / "pyproject.toml", STAGE / "pyproject.toml",
               _serial((ROOT / "pyproject.toml").read_text()))


def _serial(pyproject: str) -> str:
    """The suite's pytest options without its xdist workers (``-n ...``): mutmut runs each
    mutant's tests in a process of its own and collects its stats in one."""
    lines = []
    for line in pyproject.splitlines(keepends=True):
        if line.startswith("addopts = "):
            line = re.sub(r' (-n|--maxprocesses|--dist) [^\s"]+', "", line)
        lines.append(line)
    return "".join(lines)


def sync_mutated_data(mutants_dir: Path) -> None:
    """mutmut copies the package's non-.py files (configs, lexicons) once; keep them current."""
    src = STAGE / "grounding"
    for path in src.rglob("*"):
        if path.is_file() and path.suffix != ".py" and "__pycache__" not in path.parts:
            dst = mutants_dir / "grounding" / path.relative_to(src)
            if dst.exists():
                _sync_file(path, dst)


GENERATE = """
import os
from mutmut.__main__ import (copy_also_copy_files, copy_src_dir, create_mutants,
                             setup_source_paths, store_lines_covered_by_tests)
from mutmut.configuration import config, get_mutants_dir
from mutmut.mutation.trampoline import set_mutant_under_test
set_mutant_under_test("mutant_generation")
config()
os.makedirs(get_mutants_dir(), exist_ok=True)
copy_src_dir()
copy_also_copy_files()
setup_source_paths()
store_lines_covered_by_tests()
create_mutants({jobs})
"""


def generate(jobs: int) -> None:
    """Generate the mutants as ``mutmut run`` first does (mutmut 3.10's own functions), so that
    the equivalent ones can be marked before any is tried; ``mutmut run`` then finds the files
    mutated already and keeps the marks."""
    r = subprocess.run([sys.executable, "-c", GENERATE.format(jobs=jobs)], cwd=STAGE,
                       env=run_env(), capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"generating the mutants failed:\n{r.stderr}")


SKIPPED = 34  # mutmut's exit code for "skipped"


def mark_equivalent(mutants_dir: Path, equivalent: dict[str, str], check: bool) -> None:
    """Listed mutants not tried yet (or survivors of an earlier try) are marked skipped; with
    ``check``, every listed one is set to be tried again."""
    for meta in (mutants_dir / "grounding").rglob("*.py.meta"):
        data = json.loads(meta.read_text())
        codes = data["exit_code_by_key"]
        changed = False
        for name in equivalent.keys() & codes.keys():
            new = None if check else SKIPPED if codes[name] in (None, 0) else codes[name]
            if codes[name] != new and (check or codes[name] in (None, 0)):
                codes[name] = new
                changed = True
        if changed:
            meta.write_text(json.dumps(data, indent=4))


# ------------------------------------------------------------------ the results
def load_equivalent() -> dict[str, str]:
    if not EQUIVALENT.exists():
        return {}
    data = tomllib.loads(EQUIVALENT.read_text())
    return {m["name"]: m["reason"] for m in data.get("mutant", [])}


def verdicts(mutants_dir: Path) -> dict[str, dict[str, str]]:
    """Per mutated module (its path in the repository), mutant name -> status."""
    out: dict[str, dict[str, str]] = {}
    for meta in sorted((mutants_dir / "grounding").rglob("*.py.meta")):
        data = json.loads(meta.read_text())
        module = meta.relative_to(mutants_dir / "grounding").as_posix().removesuffix(".meta")
        out[module] = {k: STATUS.get(v, "suspicious")
                       for k, v in data["exit_code_by_key"].items()}
    return out


def diff_of(name: str) -> str:
    r = subprocess.run([str(mutmut_command()), "show", name], cwd=STAGE, capture_output=True,
                       text=True, env=run_env())
    lines = [ln for ln in r.stdout.splitlines() if ln.startswith(("+", "-"))
             and not ln.startswith(("+++", "---"))]
    return "\n".join(lines) or r.stdout.strip()


def mutmut_command() -> Path:
    return Path(sys.executable).parent / "mutmut"


def run_env() -> dict[str, str]:
    env = dict(os.environ)
    env["NUMBA_DISABLE_JIT"] = "1"
    env["PYTEST_DISABLE_PLUGIN_AUTOLOAD"] = "1"  # no test here needs one; ~0.1 s a mutant
    env.pop("PYTHONPATH", None)
    return env


def run_mutmut(cmd: list[str], tests: str = "") -> int:
    """mutmut in a process group of its own, ended whole when it is done or interrupted: a
    mutant killed for its time leaves the CLI process its test started running."""
    env = run_env()
    if tests:
        env["MUTATION_TESTS"] = tests
    proc = subprocess.Popen(cmd, cwd=STAGE, env=env, start_new_session=True)
    try:
        return proc.wait()
    except KeyboardInterrupt:
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait()
        return 130
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGTERM)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fresh", action="store_true", help="forget every earlier verdict")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--allow-dirty", action="store_true",
                    help="run even if product .py files have uncommitted changes")
    ap.add_argument("--report-only", action="store_true", help="summarise the last run")
    ap.add_argument("--check-equivalent", action="store_true",
                    help="try the mutants listed as equivalent too (each must survive)")
    ap.add_argument("--tests", default="",
                    help="comma-separated globs of test files to use instead of "
                         "[tool.grounding.mutation] tests (a quick look for survivors; "
                         "verdicts are kept, and a later run with all the tests re-tries "
                         "the survivors)")
    ap.add_argument("mutants", nargs="*", help="re-try only these mutants (names or globs)")
    args = ap.parse_args()

    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    mutants_dir = STAGE / pyproject["tool"]["mutmut"].get("mutants_dir", "mutants")
    wall = None
    if not args.report_only:
        dirty = dirty_product_files()
        if dirty and not args.allow_dirty:
            print("product code has uncommitted changes (a hand-applied mutation?): "
                  + ", ".join(dirty), file=sys.stderr)
            return 2
        if not mutmut_command().exists():
            print("mutmut is not installed: pip install -e '.[dev]'", file=sys.stderr)
            return 2
        if args.fresh and STAGE.exists():
            shutil.rmtree(STAGE)
        build_stage(pyproject)
        if mutants_dir.exists():
            sync_mutated_data(mutants_dir)
        generate(args.jobs)
        mark_equivalent(mutants_dir, load_equivalent(), args.check_equivalent)
        cmd = [str(mutmut_command()), "run", "--max-children", str(args.jobs), *args.mutants]
        print("$ (cd mutants && NUMBA_DISABLE_JIT=1 " + " ".join(cmd[1:]) + ")", flush=True)
        t = time.perf_counter()
        code = run_mutmut(cmd, args.tests)
        wall = time.perf_counter() - t
        if code != 0:
            print(f"mutmut exited {code}", file=sys.stderr)
            return code
    equivalent = load_equivalent()
    text, data, score, problems = summarise(verdicts(mutants_dir), equivalent, wall)
    print()
    print(text)
    lines = ["# Mutation run", "", text, ""]
    if data["survivors"]:
        lines += ["## Survivors", ""]
        for name in data["survivors"]:
            lines += [f"### {name}", "", "```diff", diff_of(name), "```", ""]
    if equivalent:
        lines += ["## Equivalent (bench/mutation_equivalent.toml)", ""]
        lines += [f"- `{n}`: {r}" for n, r in equivalent.items()]
    (STAGE / "results.md").write_text("\n".join(lines) + "\n")
    (STAGE / "results.json").write_text(json.dumps(data, indent=1))
    print(f"\n{len(data['survivors'])} survivors not listed as equivalent"
          + (f" and {len(data['not_checked'])} mutants not tried yet" if data["not_checked"]
             else "") + f"; details: {STAGE.relative_to(ROOT)}/results.md")
    for p in problems:
        print(p, file=sys.stderr)
    return 0 if score >= TARGET and not problems else 1


if __name__ == "__main__":
    sys.exit(main())
