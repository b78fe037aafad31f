"""docs/REPRODUCTION.md's tables of models, printed from the run folders that made them.

Each argument is LABEL=RUN_FOLDER; the row gives per level the final (average) RMS at test, mean
± sd over replications (summary.json), the order of the levels by final error beside the
paper's (HG1 < BG < HG2), and the words that succeed in at least 9 of 10 replications.
``--words`` prints the per-word table instead: a row per word, a column per run, each cell the
replications in which the word succeeded, and its final (average) RMS, means over them.

    python studies/reproduction_table.py "servo, merge=runs/servo-merge" "torque, sequential=..."
    python studies/reproduction_table.py --words "servo, merge=runs/servo-merge" ...
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

LEVELS = ("BG", "HG1", "HG2")
PAPER = {"BG": 0.08, "HG1": 0.05, "HG2": 0.09}


def row(label: str, run: Path) -> str:
    summary = json.loads((run / "summary.json").read_text())
    levels = summary["levels"]
    cells = []
    for level in LEVELS:
        f, a = levels[level]["final_rms"], levels[level]["average_rms"]
        cells.append(f"{f['mean']:.3f} ± {f['sd']:.3f} ({a['mean']:.3f})")
    order = " < ".join(sorted(LEVELS, key=lambda v: levels[v]["final_rms"]["mean"]))
    words = summary["words"]
    ok = [w for w, v in words.items() if v["success_rate"] >= 0.9]
    above = all(levels[v]["average_rms"]["mean"] > levels[v]["final_rms"]["mean"]
                for v in LEVELS)
    n = summary["replications_completed"]
    return (f"| {label} | " + " | ".join(cells) + f" | {order} | {'yes' if above else 'no'} | "
            f"{len(ok)}/{len(words)} | {n} |")


def word_table(runs: list[tuple[str, Path]]) -> list[str]:
    """The per-word table: success count, final (average) RMS, per run."""
    summaries = [json.loads((run / "summary.json").read_text()) for _, run in runs]
    lines = ["| word | level | " + " | ".join(label for label, _ in runs) + " |",
             "|---|---|" + "---|" * len(runs)]
    for word, first in summaries[0]["words"].items():
        cells = []
        for summary in summaries:
            w, n = summary["words"][word], summary["replications_completed"]
            cells.append(f"{round(w['success_rate'] * n)}/{n} · {w['final_rms']:.3f} "
                         f"({w['average_rms']:.3f})")
        lines.append(f"| {word} | {first['level']} | " + " | ".join(cells) + " |")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", metavar="LABEL=RUN")
    parser.add_argument("--words", action="store_true",
                        help="the per-word table (success, final and average RMS per run)")
    args = parser.parse_args(argv)
    if args.words:
        runs = [(label, Path(path)) for label, _, path in
                (item.partition("=") for item in args.runs)]
        print("\n".join(word_table(runs)))
        return 0
    print("| model | BG final ± sd (average) | HG1 | HG2 | order (paper: HG1 < BG < HG2) "
          "| average > final at every level | words ≥ 9/10 | replications |")
    print("|---|---|---|---|---|---|---|---|")
    print("| the paper (section 3) | " + " | ".join(f"{PAPER[v]:.2f} (above final)"
                                                   for v in LEVELS)
          + " | HG1 < BG < HG2 | yes | 16/16 | 10 |")
    for item in args.runs:
        label, _, path = item.partition("=")
        print(row(label, Path(path)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
