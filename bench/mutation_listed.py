"""The mutations issue 18 lists, each applied to a scratch copy, and the tests that must fail.

    .venv/bin/python bench/mutation_listed.py [NUMBER ...]

A reviewer applied these by hand and every test passed (issue 18, "Why"): 15 that survived,
and two that only one test caught by chance.  Here each is applied in turn to a copy of the
package in a temporary folder (the layout bench/mutation.py uses: grounding/<subpackage>/,
first on sys.path and PYTHONPATH, so subprocesses run the mutant too), the tests named for it
run there, and each of them must fail; then the copy is restored.  The source tree is only
read.  Prints one line per mutation: the tests that failed, and any that did not (exit 1 if
one did not).  docs/TESTING.md's table is this list; `mutmut` generates many more of the same
kinds (bench/mutation.py).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

S = "tests/test_science.py::"
E = "tests/test_mutants_episode.py::"
C = "tests/test_mutants_curriculum.py::"
L = "tests/test_contract_log.py::"

# (what the issue says, file, text, its mutation, the tests that must fail)
LISTED: list[tuple[str, str, str, str, list[str]]] = [
    ("the success rule flipped (<= -> >)", "learner/action.py",
     "abs(e) <= tolerance", "abs(e) > tolerance",
     [S + "test_success_is_every_joint_within_the_tolerance_at_the_boundary",
      S + "test_every_word_of_the_learning_fixture_is_learned",
      E + "test_success_is_judged_per_joint_not_on_the_rms"]),
    ("the TEST stage taught by imitation", "learner/episode.py",
     '"test", 0.0, None)', '"test", 0.0, "imitate")',
     [S + "test_the_test_stage_does_not_learn",
      E + "test_a_test_trial_does_not_learn_and_logs_no_target"]),
    ("the TEST stage learning at lr 0.05 from an imitation teacher", "learner/episode.py",
     '"test", 0.0, None)', '"test", 0.05, "imitate")',
     [S + "test_the_test_stage_does_not_learn",
      S + "test_the_test_checkpoint_holds_hg2s_weights",
      E + "test_a_test_trial_does_not_learn_and_logs_no_target"]),
    ("no rehearsal in HG1", "learner/curriculum.py",
     'lowest = top if stage == "HG2" and not cfg.rehearse_in_hg2 else 0',
     'lowest = top if stage == "HG1" or not cfg.rehearse_in_hg2 else 0',
     [S + "test_each_epoch_holds_the_papers_trials",
      C + "test_stage_words_in_lexicon_order",
      C + "test_the_papers_lexicon_gives_its_13_hg1_trials_and_every_word_in_hg2"]),
    ("HG at learning rate 0.05", "learner/curriculum.py",
     'return cfg.hg_learning_rate if trial.kind == "transfer"',
     'return 0.05 if trial.kind == "transfer"',
     [S + "test_every_phase_learns_at_the_configured_rate",
      C + "test_learning_rate_per_stage_and_kind"]),
    ("shuffling off", "learner/curriculum.py",
     "if cfg.shuffle_trials and stage != TEST:", "if False:",
     [S + "test_trials_are_shuffled_every_epoch",
      C + "test_shuffling_draws_one_permutation_per_epoch_from_the_generator"]),
    ("a hidden-layer derivative without its 0.5", "learner/kernels.py",
     "dk = back[k] * 0.5 * (1.0 - h[k] * h[k])", "dk = back[k] * (1.0 - h[k] * h[k])",
     ["tests/test_gradient.py::test_a_backprop_step_follows_the_numeric_gradient_of_every_group"]),
    ("a motor deadband of 0", "config/sim.py",
     "deadband: Annotated[float, Range(ge=0, lt=1)] = 0.05",
     "deadband: Annotated[float, Range(ge=0, lt=1)] = 0.0",
     ["tests/test_contract_motor.py::test_the_motor_constants_are_the_documented_ones",
      "tests/test_contract_motor.py::test_a_command_inside_the_deadband_holds_the_joint"]),
    ("sequential transfer with its cycles reversed", "learner/episode.py",
     "for cycle, part in enumerate(parts):\n", "for cycle, part in enumerate(parts[::-1]):\n",
     [S + "test_sequential_transfer_runs_one_cycle_per_defining_word_in_order",
      E + "test_a_transfer_trial_recalls_then_trains_on_the_recalled_outputs[sequential]"]),
    ("a trial's n_steps one short", "learner/episode.py",
     '"n_steps": self.step - first_step,', '"n_steps": self.step - first_step - 1,',
     [L + "test_consecutive_trials_tile_the_steps",
      E + "test_an_imitation_trial_logs_every_step_as_it_happened"]),
    ("the logged error with its sign flipped", "learner/action.py",
     'r["error"][j] = row[kernels.COL_TARGET + j] - row[kernels.COL_OUT + j]',
     'r["error"][j] = row[kernels.COL_OUT + j] - row[kernels.COL_TARGET + j]',
     [L + "test_the_logged_error_is_target_minus_output",
      E + "test_an_imitation_trial_logs_every_step_as_it_happened"]),
    ("the footer's summary CRC wrong", "logging/container.py",
     "crc = zlib.crc32(footer_head, zlib.crc32(body))", "crc = zlib.crc32(body)",
     [L + "test_the_summary_crc_covers_the_summary_and_the_footer_up_to_it"]),
    ("message-index offsets restarting at 0 for each block", "logging/container.py",
     "locs = np.concatenate([first + np.arange(", "locs = np.concatenate([0 + np.arange(",
     [L + "test_every_message_index_entry_lands_on_its_message"]),
    ("the report's paper column with HG1 and HG2 swapped", "core/names.py",
     '{"BG": 0.08, "HG1": 0.05, "HG2": 0.09}', '{"BG": 0.08, "HG1": 0.09, "HG2": 0.05}',
     ["tests/test_contract_report.py::test_the_papers_values_are_section_3s",
      "tests/test_contract_report.py::test_report_md_puts_each_paper_value_in_its_levels_row",
      "tests/test_contract_report.py::test_the_runs_printed_table_quotes_each_levels_paper_value"]),
    ("a bare `grounding` exiting 0", "cli/main.py",
     "        parser.print_help()\n        return 2",
     "        parser.print_help()\n        return 0",
     ["tests/test_contract_cli.py::test_bare_grounding_is_exit_2_with_its_usage"]),
    # the two that one test caught only by failing to reach a tolerance
    ("a transfer taught by the demonstrator", "learner/episode.py",
     'lr, merge(records),', 'lr, "imitate",',
     [S + "test_grounding_transfer_never_learns_from_the_demonstrator",
      S + "test_merge_transfer_teaches_each_output_from_the_defining_word_that_drives_it",
      E + "test_a_transfer_trial_recalls_then_trains_on_the_recalled_outputs[merge]"]),
    ("a basic word's program at half strength", "sim/demonstrator.py",
     "program[:, i] = sign * peak * _push(steps, fraction)",
     "program[:, i] = 0.5 * sign * peak * _push(steps, fraction)",
     ["tests/test_contract_demonstrator.py::test_a_basic_words_servo_program_is_its_half_sine_push"]),
]


def copy_tree(into: Path) -> None:
    """The package under into/grounding/<subpackage>/ and tests/ beside it."""
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    mapping = pyproject["tool"]["setuptools"]["package-dir"]
    folders = set(mapping.values())
    ignore = shutil.ignore_patterns("__pycache__")
    for name, folder in mapping.items():
        if any(folder != f and folder.startswith(f + "/") for f in folders):
            continue
        shutil.copytree(ROOT / folder, into / "grounding" / name.removeprefix("grounding."),
                        ignore=ignore)
    shutil.copytree(ROOT / "tests", into / "tests", ignore=ignore)
    shutil.copy2(ROOT / "pyproject.toml", into / "pyproject.toml")


def failed_tests(tree: Path, tests: list[str]) -> tuple[set[str], set[str]]:
    """Run ``tests`` in ``tree``; the node ids that failed or errored, and those that ran."""
    report = tree / "report.xml"
    env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_DISABLE_JIT="1")
    subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                    "-m", "", f"--junitxml={report}", *tests], cwd=tree, env=env,
                   capture_output=True, text=True)
    failed, ran = set(), set()
    for case in ET.parse(report).iter("testcase"):
        module = case.get("classname", "").replace(".", "/")
        nodeid = f"{module}.py::{case.get('name')}"
        ran.add(nodeid)
        if case.find("failure") is not None or case.find("error") is not None:
            failed.add(nodeid)
    report.unlink()
    return failed, ran


def _matching(name: str, ids: set[str]) -> bool:
    """A named test is a node id, or a parametrized test's name (then any of its cases)."""
    return name in ids or any(i.startswith(name + "[") for i in ids)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("numbers", nargs="*", type=int, metavar="NUMBER",
                    help=f"only these of the list (1 to {len(LISTED)}); default: all")
    args = ap.parse_args()
    wrong = [n for n in args.numbers if not 1 <= n <= len(LISTED)]
    if wrong:
        ap.error(f"no mutation numbered {wrong[0]}: the list has 1 to {len(LISTED)}")
    picked = set(args.numbers)
    bad = 0
    # each named test must fail under its mutation: all cases of a parametrized one run, and
    # one failing case counts
    with tempfile.TemporaryDirectory(prefix="mutation-listed-") as tmp:
        tree = Path(tmp)
        copy_tree(tree)
        clean, _ = failed_tests(tree, sorted({t for *_, ts in LISTED for t in ts}))
        if clean:
            print("these tests fail without any mutation:", *sorted(clean), sep="\n  ")
            return 2
        for number, (what, file, old, new, tests) in enumerate(LISTED, 1):
            if picked and number not in picked:
                continue
            target = tree / "grounding" / file
            original = target.read_text()
            if original.count(old) != 1:
                print(f"{number:2d}. {what}: {file} does not hold {old!r} once")
                bad += 1
                continue
            t = time.perf_counter()
            target.write_text(original.replace(old, new))
            try:
                failed, ran = failed_tests(tree, tests)
            finally:
                target.write_text(original)
            missed = [x for x in tests if not _matching(x, failed)]
            unknown = [x for x in tests if not _matching(x, ran)]
            status = "caught" if not missed else "NOT CAUGHT by " + ", ".join(missed)
            print(f"{number:2d}. {what} ({file}): {status}; {len(tests) - len(missed)} of "
                  f"{len(tests)} named tests fail ({time.perf_counter() - t:.0f} s)"
                  + (f"; never ran: {unknown}" if unknown else ""), flush=True)
            bad += bool(missed)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
