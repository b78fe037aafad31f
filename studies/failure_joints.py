"""Which joints a run's failed words miss by, over its replications (rep-NNN.json).

For every word that failed in some replication: how many of its failures had each joint more
than the success tolerance off at the last step, and in how many the two wheel sides were off
in opposite directions (the robot turned).  docs/REPRODUCTION.md reads its mechanisms from it.

    python studies/failure_joints.py runs/torque-seq-driven
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

from grounding.core.body import OUTPUT_NAMES

WHEELS = (OUTPUT_NAMES.index("left_wheels"), OUTPUT_NAMES.index("right_wheels"))


def tally(run: Path, tolerance: float) -> dict[str, tuple[int, Counter, int]]:
    """Per failed word: its failures, the joints off in them, and the wheels-opposite count."""
    out: dict[str, tuple[int, Counter, int]] = {}
    for path in sorted(run.glob("rep-*.json")):
        for word, result in json.loads(path.read_text())["words"].items():
            if result["success"]:
                continue
            errors = result["final_joint_errors"]
            n, joints, turned = out.get(word, (0, Counter(), 0))
            joints.update(OUTPUT_NAMES[i] for i, e in enumerate(errors) if abs(e) > tolerance)
            left, right = (errors[i] for i in WHEELS)
            turned += max(abs(left), abs(right)) > tolerance and left * right < 0
            out[word] = (n + 1, joints, turned)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--tolerance", type=float, default=0.1,
                        help="rad, the success tolerance (scoring.success_tolerance)")
    args = parser.parse_args(argv)
    print("| word | failures | joints off (in how many) | wheel sides off opposite ways |")
    print("|---|---|---|---|")
    for word, (n, joints, turned) in tally(args.run, args.tolerance).items():
        off = ", ".join(f"{j} {c}" for j, c in joints.most_common())
        print(f"| {word} | {n} | {off} | {turned} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
