"""The logged sessions behind docs/INTERFERENCE.md's figures: a word taught one epoch at a time.

    python studies/interference_sessions.py RUN --out DIR [--replication 0]
                                          [--setups default,paper]

For each word of SESSIONS and each setup (studies/interference.py SETUPS: the prompt's default
and the paper's rule), a fresh copy of the replication's TEST checkpoint learns the word by
``describe`` with one epoch, then ``teach(word, 1)`` for every further epoch up to the
config's number.  Each call performs every other taught word before and after it (no
learning), so the talk log holds a test of every word after every epoch; the tests draw
nothing from the random generator and change no weight, so the epochs learn exactly what one
uninterrupted teaching would.  The imitator is saved at
the end (DIR/<setup>-<WORD>/after.npz), so that the weights the log's gradients imply can be
checked against the weights themselves (studies/interference_figures.py).
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

from interference import SETUPS, copy_replication

from grounding.talk.operator import Operator

SESSIONS = [
    ("WAVE", "LIFT_LEFT_ARM and MOVE_BACKWARD"),  # README's, first order
    ("RETREAT", "OPEN_ARMS and MOVE_BACKWARD"),  # the issue's, second order
]


def session(run: Path, replication: int, word: str, definition: str, setup: str,
            folder: Path) -> None:
    with Operator.open(copy_replication(run, replication, folder), replication,
                       talk=SETUPS[setup]) as op:
        t = op.describe(op.parse(f"{word} is {definition}"), epochs=1)
        epochs = op.default_epochs(t.word)
        for _ in range(epochs - 1):
            t = op.teach(word, 1)
        op.save(folder / "after.npz")
    print(f"{setup:12s} {word:8s} {epochs} epochs: success {t.result.success}, "
          f"{sum(p.success for p in t.retained)}/{len(t.retained)} others kept", flush=True)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", type=Path)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--replication", type=int, default=0)
    p.add_argument("--setups", default="default,paper", help=f"of {', '.join(SETUPS)}")
    a = p.parse_args(argv)
    for word, definition in SESSIONS:
        for setup in a.setups.split(","):
            folder = a.out / f"{setup}-{word}"
            if (folder / "after.npz").exists():
                continue
            if folder.exists():  # an interrupted session: start it again
                shutil.rmtree(folder)
            session(a.run, a.replication, word, definition, setup, folder)
    return 0


if __name__ == "__main__":
    sys.exit(main())
