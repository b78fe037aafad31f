"""docs/INTERFERENCE.md's figures and numbers, from the logs alone.

    python studies/interference_figures.py --sessions S --table T --training-off A \\
        --training-on B --out FIGDIR

S: studies/interference_sessions.py's folder; T: studies/interference.py's; A and B: runs of the
paper's config with curriculum.transfer_learns off ("all") and on ("word_input"), logged
(trials at least; a steps log of A's replication 0 adds the stage starts' weight changes);
``--training-start C``: the same with curriculum.new_word_start = "defining_words".
Writes interference_*.png into FIGDIR (never over an existing file) and prints the numbers
the text quotes.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from interference_logs import (  # noqa: E402,I001
    after_each_epoch,
    bg_errors,
    learning_trials,
    shared_updates,
    tests_by_epoch,
)

from grounding.core.body import OUTPUT_NAMES  # noqa: E402
from grounding.learner.checkpoint import Checkpoint  # noqa: E402
from grounding.logging.reader import read_log  # noqa: E402
from grounding.logging.schema import STAGE_CODE  # noqa: E402

TOL = 0.1
SETUPS = {"paper": ("#c44e52", "section 2.2: every weight, rehearsal, random start"),
          "random-start": ("#8c8c8c", "the new word's column alone, random start"),
          "default": ("#4c72b0", "default: the column alone, from its defining words'")}
TRAINING = {"off": ("#c44e52", "the paper's rule (default)"),
            "on": ("#4c72b0", "option curriculum.transfer_learns = word_input"),
            "start": ("#55a868", "option curriculum.new_word_start = defining_words")}
FORWARD = {"MOVE_FORWARD", "PUSH_LEFT", "PUSH_RIGHT", "CARRY", "CHEER"}
BACKWARD = {"MOVE_BACKWARD", "PULL"}
WHEELS = [OUTPUT_NAMES.index("left_wheels"), OUTPUT_NAMES.index("right_wheels")]
LATE = 40  # from this teaching epoch on, the new word's own trial hardly moves anything
DEADBAND = 0.05  # sim.deadband: a smaller command holds its joint
DRIVEN = 0.3  # a larger arm command reaches its stop within the action


def save(fig, path: Path) -> None:
    if path.exists():
        raise SystemExit(f"{path} exists; figures are never overwritten (choose another --out)")
    tmp = path.with_name(path.name + ".tmp")
    fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    tmp.replace(path)


def session_log(sessions: Path, setup: str, word: str):
    return read_log(sessions / f"{setup}-{word}" / "talk-001.mcap")


# ---------------------------------------------------------------------- the talk sessions
def kept_figure(sessions: Path, words: list[str], out: Path) -> dict:
    fig, axes = plt.subplots(1, len(words), figsize=(6 * len(words), 3.6), layout="constrained",
                             squeeze=False)
    numbers = {}
    for ax, word in zip(axes[0], words, strict=True):
        for setup, (colour, label) in SETUPS.items():
            if not (sessions / f"{setup}-{word}").exists():
                continue
            epochs = after_each_epoch(tests_by_epoch(session_log(sessions, setup, word)))
            old = [w for w in epochs[0]]
            xs = sorted(epochs)
            kept = [sum(np.all(np.abs(epochs[e][w].final_error) <= TOL) for w in old) for e in xs]
            new = [np.abs(epochs[e][word].final_error).max() if word in epochs[e] else np.nan
                   for e in xs]
            ax.plot(xs, kept, color=colour, lw=1.4, label=label)
            numbers[f"{word} {setup}"] = {
                "known": len(old), "min kept": int(min(kept[1:])), "last kept": int(kept[-1]),
                "first epoch all kept": next((e for e, k in zip(xs[1:], kept[1:], strict=True)
                                              if k == len(old)), None),
                "epochs after 20 with all kept": f"{sum(k == len(old) for k in kept[21:])}"
                                                 f"/{len(kept[21:])}",
                "new word within tolerance from epoch": next(
                    (e for e, v in zip(xs, new, strict=True)
                     if all(x <= TOL for x in new[xs.index(e):])), None)}
        ax.set_ylim(-0.5, len(old) + 0.5)
        ax.set_xlabel("teaching epochs")
        ax.set_ylabel(f"known words within {TOL} rad (of {len(old)})")
        ax.set_title(f"teaching {word}")
        ax.legend(fontsize=7, loc="lower right")
    save(fig, out / "interference_kept.png")
    return numbers


def outputs_figure(sessions: Path, word: str, out: Path) -> dict:
    epochs = after_each_epoch(tests_by_epoch(session_log(sessions, "paper", word)))
    old = list(epochs[0])
    last = max(epochs)
    fig, axes = plt.subplots(1, 2, figsize=(11, 5), layout="constrained")
    numbers = {}
    for ax, e in zip(axes, (1, last), strict=True):
        d = np.array([epochs[e][w].output - epochs[0][w].output for w in old])
        im = ax.imshow(d, cmap="RdBu_r", vmin=-0.2, vmax=0.2, aspect="auto")
        ax.set_xticks(range(8), [n.replace("_", " ") for n in OUTPUT_NAMES], rotation=60,
                      fontsize=7, ha="right")
        ax.set_yticks(range(len(old)), old, fontsize=7)
        for x in (1.5, 3.5, 5.5):
            ax.axvline(x, color="k", lw=0.8)
        for i, w in enumerate(old):
            if not np.all(np.abs(epochs[e][w].final_error) <= TOL):
                ax.text(7.6, i, "lost", fontsize=6, va="center", color="#c44e52")
        ax.set_title(f"after {e} epoch{'s' if e > 1 else ''} of {word}")
        numbers[f"after {e}"] = {"max |d output| per module": [
            round(float(np.abs(d[:, m:m + 2]).max()), 3) for m in (0, 2, 4, 6)]}
    fig.colorbar(im, ax=axes, label="output change since before the teaching")
    save(fig, out / "interference_outputs.png")
    return numbers


def _kind(joint: int, before: float) -> str:
    """How a known word uses a joint: rolls it, pushes it into a stop, or leaves it idle."""
    if abs(before) <= DEADBAND:
        return "idle"
    if abs(before) < DRIVEN:
        return "between"
    return "rolling" if joint in WHEELS else "at its stop"


def wheels_figure(sessions: Path, words: list[str], out: Path) -> dict:
    """Output change against final-error change, per joint of every known word and epoch."""
    points: dict[str, list[tuple[float, float]]] = {}
    for word in words:
        epochs = after_each_epoch(tests_by_epoch(session_log(sessions, "paper", word)))
        for e in list(epochs)[1:]:
            for w, t in epochs[e].items():
                if w not in epochs[0]:
                    continue
                t0 = epochs[0][w]
                for j in range(8):
                    points.setdefault(_kind(j, t0.output[j]), []).append(
                        (t.output[j] - t0.output[j], t.final_error[j] - t0.final_error[j]))
    pts = {k: np.array(v) for k, v in points.items()}
    roll = pts["rolling"]
    slope = float(np.polyfit(roll[:, 0], roll[:, 1], 1)[0])
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), layout="constrained")
    ax = axes[0]
    ax.scatter(roll[:, 0], roll[:, 1], s=3, alpha=0.3, color="#4c72b0")
    xs = np.array([roll[:, 0].min(), roll[:, 0].max()])
    ax.plot(xs, slope * xs, color="k", lw=1, label=f"fit: {slope:.2f} rad per unit of output")
    ax.axhspan(-TOL, TOL, color="#55a868", alpha=0.15, label=f"±{TOL} rad")
    ax.set_xlabel("wheel output change since before the teaching")
    ax.set_ylabel("wheel final error change (rad)")
    ax.set_title("words that roll: the wheel angle integrates the output")
    ax.legend(fontsize=7)
    ax = axes[1]
    colours = {"at its stop": "#dd8452", "idle": "#8172b3", "between": "#937860"}
    for kind, colour in colours.items():
        if kind in pts:
            ax.scatter(pts[kind][:, 0], pts[kind][:, 1], s=3, alpha=0.3, color=colour,
                       label=f"{kind} ({len(pts[kind])} points)")
    ax.axhspan(-TOL, TOL, color="#55a868", alpha=0.15)
    ax.set_xlabel("output change since before the teaching")
    ax.set_ylabel("final error change (rad)")
    ax.set_title("other joints: pinned at a stop, or idle in the deadband")
    ax.legend(fontsize=7, markerscale=4)
    save(fig, out / "interference_wheels.png")
    stop, idle = pts["at its stop"], pts["idle"]
    moved = np.abs(idle[:, 1]) > TOL
    return {"rolling wheels: rad per unit output": round(slope, 3),
            "output change that costs 0.1 rad": round(TOL / abs(slope), 4),
            "arms at a stop: max |d error|": round(float(np.abs(stop[:, 1]).max()), 4),
            "arms at a stop: max |d output|": round(float(np.abs(stop[:, 0]).max()), 3),
            "idle joints off by > 0.1": f"{int(moved.sum())}/{len(idle)}",
            "between": len(pts.get("between", []))}


def shared_figure(sessions: Path, word: str, out: Path) -> dict:
    log = session_log(sessions, "paper", word)
    unit = log.words.index(word)
    rows = shared_updates(log, unit)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), layout="constrained")
    epochs = sorted({r["epoch"] for r in rows})
    for new, colour, label in ((True, "#c44e52", f"{word}'s transfer trial"),
                               (False, "#4c72b0", "the rehearsal trials")):
        b = [sum(np.abs(r["b_out"]).sum() for r in rows if r["epoch"] == e and r["new"] == new)
             for e in epochs]
        w = [sum(np.abs(r["w_out"]).sum() for r in rows if r["epoch"] == e and r["new"] == new)
             for e in epochs]
        axes[0].plot(epochs, b, color=colour, label=label)
        axes[1].plot(epochs, w, color=colour, label=label)
    for ax, what in zip(axes, ("output biases", "hidden-to-output weights"), strict=True):
        ax.set_yscale("log")
        ax.set_xlabel("teaching epoch")
        ax.set_ylabel(f"sum of |change|, {what}")
        ax.legend(fontsize=7)
    fig.suptitle(f"teaching {word} under section 2.2's rule: what each epoch's trials do to "
                 "the weights every word shares (from the logged steps)", fontsize=10)
    save(fig, out / "interference_shared.png")
    late = {}
    for group in ("new", "forward words", "other words"):
        picked = [r for r, t in zip(rows, learning_trials(log), strict=True)
                  if r["epoch"] >= LATE and _group(r, log.words[t["word"]]) == group]
        late[group] = np.round(sum(r["b_out"][WHEELS] for r in picked)
                               / (len(epochs) - LATE), 4).tolist()
    first_trial = next(r for r in rows if r["new"])
    total = sum(r["b_out"] for r in rows)
    before = Checkpoint.load(sessions / f"paper-{word}" / "checkpoints" / "rep-000-TEST.npz")
    after = Checkpoint.load(sessions / f"paper-{word}" / "after.npz")
    actual = after.network.weights().b_out - before.network.weights().b_out
    return {"first transfer trial d b_out": np.round(first_trial["b_out"], 3).tolist(),
            f"wheel biases' change per epoch from epoch {LATE} on": late,
            "recomputed vs actual total d b_out, max diff":
                float(np.abs(total - actual).max()),
            "actual total |d b_out| max": float(np.abs(actual).max()),
            "d b_hidden max (checkpoints)": float(np.abs(
                after.network.weights().b_hidden - before.network.weights().b_hidden).max())}


def _group(row: dict, word: str) -> str:
    return "new" if row["new"] else "forward words" if word in FORWARD else "other words"


def untouched(sessions: Path, words: list[str]) -> dict:
    """Under the default: which parameters differ between the checkpoint and after.npz."""
    out = {}
    for word in words:
        a = Checkpoint.load(sessions / f"default-{word}" / "checkpoints" / "rep-000-TEST.npz")
        b = Checkpoint.load(sessions / f"default-{word}" / "after.npz")
        wa, wb = a.network.weights(), b.network.weights()
        unit = b.lexicon.words[word].unit
        cols = np.nonzero(np.any(wa.w_in != wb.w_in, axis=0))[0].tolist()
        same = [g for g in ("b_hidden", "w_out", "b_out")
                if np.array_equal(getattr(wa, g), getattr(wb, g))]
        out[word] = {"changed input columns": cols, "new unit": unit, "identical": same}
    return out


def lost_figure(table: Path, out: Path) -> dict:
    """Across studies/interference.py's teachings (read from their talk logs): how often each
    known word is lost, and how far off the lost ones end, per joint kind."""
    setups = [s for s in SETUPS if any((table / s).glob("rep-*/*/talk-001.mcap"))]
    lost: dict[str, dict[str, int]] = {s: {} for s in setups}
    worst_joint: dict[str, int] = {}
    teachings = {s: 0 for s in setups}
    for setup in setups:
        for path in sorted((table / setup).glob("rep-*/*/talk-001.mcap")):
            tests = tests_by_epoch(read_log(path))
            epochs = after_each_epoch(tests)
            before, after = epochs[0], epochs[max(epochs)]
            teachings[setup] += 1
            for w, t in before.items():
                if np.all(np.abs(t.final_error) <= TOL) and \
                        not np.all(np.abs(after[w].final_error) <= TOL):
                    lost[setup][w] = lost[setup].get(w, 0) + 1
                    j = OUTPUT_NAMES[int(np.argmax(np.abs(after[w].final_error)))]
                    worst_joint[j] = worst_joint.get(j, 0) + 1
    words = list(before)
    fig, ax = plt.subplots(figsize=(10, 3.8), layout="constrained")
    width = 0.8 / len(setups)
    for k, setup in enumerate(setups):
        colour, label = SETUPS[setup]
        ax.bar(np.arange(len(words)) + (k - (len(setups) - 1) / 2) * width,
               [lost[setup].get(w, 0) for w in words], width, color=colour,
               label=f"{label}: {sum(lost[setup].values())} lost in {teachings[setup]} "
                     "teachings")
    ax.set_xticks(range(len(words)),
                  [w + (" (fwd)" if w in FORWARD else " (back)" if w in BACKWARD else "")
                   for w in words], rotation=45, ha="right", fontsize=7)
    ax.set_ylabel("teachings that lose it")
    ax.set_ylim(0, 1.5 * max([max(v.values(), default=0) for v in lost.values()] + [1]))
    ax.set_title("known words lost right after teaching one new word")
    ax.legend(fontsize=7)
    save(fig, out / "interference_lost.png")
    return {"lost": lost, "worst joint of a lost word": worst_joint, "teachings": teachings}


# ---------------------------------------------------------------------- training
def training_figure(runs: dict[str, Path], out: Path) -> dict:
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), layout="constrained")
    numbers = {}
    for mode, run in runs.items():
        colour, label = TRAINING[mode]
        per_rep = [bg_errors(p) for p in sorted(run.glob("rep-*.mcap"))]
        for ax, stage in zip(axes, ("HG1", "HG2"), strict=True):
            prev = "BG" if stage == "HG1" else "HG1"
            n_prev = max(e for s, e in per_rep[0] if s == prev) + 1
            xs = list(range(-5, 20))
            ys = np.array([[r[(prev, n_prev + x)] if x < 0 else r[(stage, x)] for x in xs]
                           for r in per_rep])
            ax.plot(xs, ys.mean(axis=0), color=colour, label=f"{label}, {len(per_rep)} reps")
            ax.fill_between(xs, ys.min(axis=0), ys.max(axis=0), color=colour, alpha=0.2, lw=0)
            numbers[f"{mode} {stage}"] = {"last epochs before": round(float(ys[:, :5].mean()), 4),
                                          "max in first 5": round(float(ys[:, 5:10].max()), 4)}
    for ax, stage in zip(axes, ("HG1", "HG2"), strict=True):
        ax.set_yscale("log")
        ax.axvline(-0.5, color="#999999", ls="--", lw=0.8)
        ax.set_xlabel(f"epoch of {stage} (negative: the stage before)")
        ax.set_ylabel("basic words' final error (rad), mean")
        ax.set_title(f"the {stage} start")
        ax.legend(fontsize=7)
    save(fig, out / "interference_training.png")
    return numbers


def stage_start_updates(run: Path) -> dict:
    """From a steps log: what the first epoch of HG1 and of HG2 did to the output biases."""
    log = read_log(run / "rep-000.mcap")
    out = {}
    for stage in ("HG1", "HG2"):
        code = STAGE_CODE[stage]
        rows = [r for r in shared_updates(log, -1) if r["stage"] == code and r["epoch"] == 0]
        transfer = sum(np.abs(r["b_out"]).sum() for r in rows if r["phase"] == 2)
        imitate = sum(np.abs(r["b_out"]).sum() for r in rows if r["phase"] == 0)
        out[stage] = {"epoch 0 summed |d b_out|: transfer trials": round(float(transfer), 3),
                      "imitation trials": round(float(imitate), 3)}
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sessions", type=Path, required=True)
    p.add_argument("--table", type=Path, required=True)
    p.add_argument("--training-off", type=Path, required=True)
    p.add_argument("--training-on", type=Path, required=True,
                   help="the same with curriculum.transfer_learns = word_input")
    p.add_argument("--training-start", type=Path,
                   help="the same with curriculum.new_word_start = defining_words")
    p.add_argument("--steps-run", type=Path, help="a steps-logged run of the paper's config")
    p.add_argument("--out", type=Path, required=True)
    a = p.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    words = ["WAVE", "RETREAT"]
    numbers = {"kept": kept_figure(a.sessions, words, a.out),
               "outputs": outputs_figure(a.sessions, "WAVE", a.out),
               "wheels": wheels_figure(a.sessions, words, a.out),
               "shared": shared_figure(a.sessions, "WAVE", a.out),
               "untouched": untouched(a.sessions, words),
               "table": lost_figure(a.table, a.out),
               "training": training_figure(
                   {"off": a.training_off, "on": a.training_on, "start": a.training_start}
                   if a.training_start else {"off": a.training_off, "on": a.training_on},
                   a.out)}
    if a.steps_run:
        numbers["stage starts"] = stage_start_updates(a.steps_run)
    for key, value in numbers.items():
        print(f"{key}: {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
