"""The constructed run's report (tests/known_support.py), word for word: every heading,
sentence, table and caption of its report.md against tests/golden/known_report.md, and the
progress a report reports, part by part.

The golden text is the product's own output, read when it was written: the other known-answer
tests recompute its numbers by other routes (tests/test_known_report.py); this one holds that
nothing else changes unseen (a word of a sentence, a row of the configuration or the
provenance, a file's description).  Only what depends on the machine and the hour is masked:
the run's path, the manifest's date, host and versions, its commit (recorded only in a git
checkout), and the report's own time.
After a deliberate change to the report's text: read the diff, then write the new text with
``GROUNDING_WRITE_GOLDEN=1 python -m pytest tests/test_known_report_text.py``.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest
from known_support import Plan, known_act, write_known_run
from report_support import undrawn_report

from grounding.analysis.report import report_parts
from grounding.analysis.source import open_run

GOLDEN = Path(__file__).resolve().parent / "golden" / "known_report.md"
VARIES = re.compile(r"^(\| manifest (?:`created`|`host`|version `[^`]+`) \|) .* \|$",
                    re.MULTILINE)
COMMIT = re.compile(r"^\| manifest `commit` \| .* \|\n", re.MULTILINE)  # only from a checkout
SECONDS = re.compile(r"written by `grounding\.analysis` in [0-9.]+ s\.")


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    run = write_known_run(tmp_path_factory.mktemp("known-text") / "run", Plan(replications=2),
                          known_act)
    seen = []
    out = undrawn_report(run, progress=lambda *a: seen.append(a))
    return run, (out / "report.md").read_text(), seen


def normalised(md: str, run: Path) -> str:
    md = md.replace(str(run), "<run>")
    md = COMMIT.sub("", VARIES.sub(r"\1 <varies> |", md))
    return SECONDS.sub("written by `grounding.analysis` in <seconds> s.", md)


def test_the_report_reads_word_for_word_as_its_known_text(written):
    run, md, _ = written
    text = normalised(md, run)
    assert text.count("<varies>") == 9 and text.count("<seconds>") == 1
    if os.environ.get("GROUNDING_WRITE_GOLDEN"):
        GOLDEN.write_text(text)
    golden = GOLDEN.read_text()
    if text != golden:  # the first line that differs, not a 300-line diff
        pairs = zip(text.splitlines(), golden.splitlines(), strict=False)
        at = next((i for i, (a, b) in enumerate(pairs) if a != b), None)
        line = (text.splitlines()[at] if at is not None else "(lengths differ)")
        pytest.fail(f"report.md differs from {GOLDEN.name} at line {at}: {line!r}")


def test_the_progress_counts_each_log_and_part_once_in_order(written):
    """(done, total, what): 0 before the logs, one call per log read, per part written and
    for the report's files; ``report_parts`` says how many beforehand."""
    run, _, seen = written
    total = report_parts(open_run(run))
    assert total == 2 + 2 + 8 + 1
    assert seen == [(i, total, what) for i, what in enumerate([
        "reading the logs", "reading the logs", "reading the logs",
        "the verdict and Fig. 4", "each word", "the transfer excess", "the training curves",
        "hidden at test", "transfer signature", "categorical perception", "pca",
        "module activity", "hidden trajectories", "written"])]
