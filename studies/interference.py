"""Issue 15's table: new words taught at the prompt, and the known words each one costs.

    python studies/interference.py RUN --out DIR [--replications 0,1,2] [--stage TEST]
                                 [--setups default,paper]
    python studies/interference.py --table DIR        # only print the table of DIR's rows

Each word of WORDS is taught alone, by its description, to the checkpoint of ``--stage``
(default TEST; at BG only the words made of basic words can be taught) of each replication
of the trained run RUN, once per setup of SETUPS: ``default`` (`grounding talk` as it
stands: the remedy), ``paper`` (section 2.2's rule, each epoch rehearsing every taught word,
from the new word's random column) and, asked for, ``random-start`` (the remedy's learning
rule from a random column) or ``start-only`` (the paper's rule from the remedy's start).
Every teaching gets its own copy of the replication's checkpoints and config
(DIR/<setup>/rep-III/<WORD>/), so its talk-NNN.mcap logs are its own.
The operator's epochs are the config's (hg1_epochs for a first-order word, hg2_epochs above).

Each teaching writes one row, DIR/rows/<setup>-rep-III-<WORD>.json, whole or not at all; a
row already there is kept, so an interrupted measurement goes on where it stopped.  The table
(DIR/table.md, written once; docs/INTERFERENCE.md) is made from the rows alone.  One process,
one teaching at a time (the machine is shared).
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

from grounding.core.runfolder import RunFolder, write_json, write_text
from grounding.talk.operator import Operator

# (name, description, what it exercises).  First order: two basic words; second order: one
# of the run's HG1 words and one more word.  Five roll backwards, against the five
# forward-rolling words the robot knows (MOVE_FORWARD, PUSH_LEFT/RIGHT, CARRY, CHEER); four
# roll forwards, against MOVE_BACKWARD and PULL; five move the arms only.
WORDS = [
    ("WAVE", "LIFT_LEFT_ARM and MOVE_BACKWARD", "arm + wheels back (README)"),
    ("BACK_LEFT", "CLOSE_LEFT_ARM and MOVE_BACKWARD", "arm + wheels back"),
    ("BACK_RIGHT", "OPEN_RIGHT_ARM and MOVE_BACKWARD", "arm + wheels back"),
    ("REACH", "LIFT_RIGHT_ARM and MOVE_FORWARD", "arm + wheels forward"),
    ("SWEEP", "OPEN_LEFT_ARM and MOVE_FORWARD", "arm + wheels forward"),
    ("SALUTE", "LIFT_RIGHT_ARM and OPEN_LEFT_ARM", "arms, two modules"),
    ("HANDS_UP", "LIFT_LEFT_ARM and LIFT_RIGHT_ARM", "arms, one module fed by both"),
    ("CROSS", "OPEN_LEFT_ARM and CLOSE_RIGHT_ARM", "arms, two modules"),
    ("RETREAT", "OPEN_ARMS and MOVE_BACKWARD", "arms + wheels back (the issue's)"),
    ("SURRENDER", "ARMS_UP and MOVE_BACKWARD", "arms + wheels back"),
    ("HOIST", "GRAB and LIFT_LEFT_ARM", "arms only"),
    ("BOW", "ARMS_UP and OPEN_ARMS", "arms only, two HG1 words"),
    ("SHOVE", "PUSH_LEFT and LIFT_RIGHT_ARM", "wheel word + arm, forward"),
    ("NUDGE", "PUSH_RIGHT and OPEN_LEFT_ARM", "wheel word + arm, forward"),
]
# the [talk] values of each setup (config/experiment.py TalkConfig)
SETUPS = {
    "default": {},
    "paper": {"transfer_learns": "all", "new_word_start": "random"},
    "random-start": {"transfer_learns": "word_input", "new_word_start": "random"},
    "start-only": {"transfer_learns": "all", "new_word_start": "defining_words"},
}


def copy_replication(run: Path, replication: int, into: Path) -> Path:
    """The replication's checkpoints, config and result, to talk to and log into."""
    (into / "checkpoints").mkdir(parents=True)
    folder = RunFolder(run)
    for stage in folder.saved_stages(replication):
        shutil.copy(folder.checkpoint(replication, stage), into / "checkpoints")
    shutil.copy(folder.config, into)
    shutil.copy(folder.result(replication), into)
    return into


def teachable(run: Path, replication: int, stage: str, definition: str) -> bool:
    """Whether the checkpoint of ``stage`` was taught both defining words."""
    with Operator.open(run, replication, stage, log=False) as op:
        return all(op.is_taught(part) for part in definition.split(" and "))


def teach_one(run: Path, replication: int, stage: str, word: str, definition: str,
              setup: str, folder: Path, log: bool) -> dict:
    """Teach ``word`` alone to a fresh copy of ``replication``; the row of the table."""
    with Operator.open(copy_replication(run, replication, folder), replication, stage, log=log,
                       talk=SETUPS[setup]) as op:
        t = op.describe(op.parse(f"{word} is {definition}"))
        tolerance = op.tolerance
    worst = max(t.result.final_joint_errors.items(), key=lambda kv: abs(kv[1]))
    return {
        "word": word, "definition": definition, "level": t.word.level_name,
        "replication": replication, "stage": stage, "setup": setup, "tolerance": tolerance,
        "success": t.result.success, "final_rms": t.result.final_rms,
        "worst_joint": worst[0], "worst_error": worst[1],
        "epochs": t.epochs_done, "trials": t.trials, "seconds": t.seconds,
        "cpu_seconds": t.cpu_seconds,
        "kept_before": sum(p.success for p in t.before),
        "kept_after": sum(p.success for p in t.retained), "known": len(t.before),
        "lost": t.forgotten, "moved": t.moved, "off_before": t.off_before,
        "old_worst_after": {p.word: max(abs(e) for e in p.final_joint_errors.values())
                            for p in t.retained},
        "old_joint_errors_after": {p.word: p.final_joint_errors for p in t.retained},
        "old_joint_errors_before": {p.word: p.final_joint_errors for p in t.before},
    }


def measure(run: Path, out: Path, replications: list[int], setups: list[str], stage: str,
            log: bool) -> None:
    rows = out / "rows"
    rows.mkdir(parents=True, exist_ok=True)
    for setup in setups:
        for rep in replications:
            for word, definition, _ in WORDS:
                path = rows / f"{setup}-rep-{rep:03d}-{word}.json"
                if path.exists() or not teachable(run, rep, stage, definition):
                    continue
                folder = out / setup / f"rep-{rep:03d}" / word
                if folder.exists():  # an interrupted teaching: start it again
                    shutil.rmtree(folder)
                row = teach_one(run, rep, stage, word, definition, setup, folder, log)
                write_json(path, row)
                print(f"{setup:12s} rep {rep} {word:11s} success {row['success']!s:5s} "
                      f"lost {len(row['lost']):2d} {row['cpu_seconds']:6.1f} CPU s", flush=True)


# ---------------------------------------------------------------------- the table
def load_rows(out: Path) -> list[dict]:
    return [json.loads(p.read_text()) for p in sorted((out / "rows").glob("*.json"))]


def _cell(rows: list[dict]) -> list[str]:
    """success, old words lost, epochs, CPU seconds over one word's replications in one
    setup."""
    if not rows:
        return ["–"] * 4
    ok = sum(r["success"] for r in rows)
    lost = [len(r["lost"]) for r in rows]
    secs = sum(r["cpu_seconds"] for r in rows) / len(rows)
    epochs = sorted({r["epochs"] for r in rows})
    return [f"{ok}/{len(rows)}", ", ".join(map(str, lost)),
            "/".join(map(str, epochs)), f"{secs:.1f}"]


def table(rows: list[dict]) -> str:
    by = {}
    for r in rows:
        by.setdefault((r["word"], r["setup"]), []).append(r)
    head = ("| new word | level | defined as | success | lost | epochs | CPU s | "
            "success (paper) | lost (paper) | epochs (paper) | CPU s (paper) |")
    lines = [head, "|" + " --- |" * 11]
    for word, definition, _ in WORDS:
        if not any(r["word"] == word for r in rows):
            continue
        level = next(r["level"] for r in rows if r["word"] == word)
        cells = _cell(by.get((word, "default"), [])) + _cell(by.get((word, "paper"), []))
        lines.append(f"| {word} | {level} | {definition} | " + " | ".join(cells) + " |")
    lines += ["", summary(rows)]
    return "\n".join(lines) + "\n"


def summary(rows: list[dict]) -> str:
    out = []
    for setup in SETUPS:
        rs = [r for r in rows if r["setup"] == setup]
        if not rs:
            continue
        lost = sum(len(r["lost"]) for r in rs)
        moved = sum(len(r["moved"]) for r in rs)
        worst = max(abs(r["worst_error"]) for r in rs)
        old = max(max(r["old_worst_after"].values()) for r in rs)
        out.append(
            f"- `{setup}`: {sum(r['success'] for r in rs)}/{len(rs)} teachings succeed; "
            f"{lost} old words lost in all ({sum(bool(r['lost']) for r in rs)} teachings lose "
            f"any), {moved} moved at all; mean {sum(r['epochs'] for r in rs) / len(rs):.0f} "
            f"epochs, {sum(r['trials'] for r in rs) / len(rs):.0f} trials, "
            f"{sum(r['cpu_seconds'] for r in rs) / len(rs):.1f} CPU s "
            f"({sum(r['seconds'] for r in rs) / len(rs):.1f} s wall) a word; the new word's worst "
            f"joint {worst:.3f} rad, an old word's worst joint after {old:.3f} rad.")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", nargs="?", type=Path, help="a trained run folder (grounding run)")
    p.add_argument("--out", type=Path, help="where the copies, logs and rows go")
    p.add_argument("--replications", default="0,1,2")
    p.add_argument("--setups", default="default,paper", help=f"of {', '.join(SETUPS)}")
    p.add_argument("--stage", default="TEST", help="the checkpoint taught (default: TEST)")
    p.add_argument("--no-log", action="store_true", help="no talk logs (the rows only)")
    p.add_argument("--table", type=Path, metavar="DIR", help="only print DIR's table")
    a = p.parse_args(argv)
    out = a.table or a.out
    if out is None or (a.table is None and a.run is None):
        p.error("give RUN and --out DIR, or --table DIR")
    if a.table is None:
        setups = a.setups.split(",")
        if set(setups) - set(SETUPS):
            p.error(f"--setups: {', '.join(SETUPS)}")
        reps = [int(x) for x in a.replications.split(",")]
        measure(a.run, out, reps, setups, a.stage.upper(), log=not a.no_log)
    text = table(load_rows(out))
    path = out / "table.md"
    if not path.exists():
        write_text(path, text)
    elif path.read_text() != text:  # an older table: kept, never overwritten
        print(f"({path} is from fewer rows and is kept; the table from all of them:)")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
