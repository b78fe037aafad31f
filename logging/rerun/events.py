"""The replay's text events: where a stage, a trial or a cycle of a grounding transfer begins."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from grounding.core.names import PHASES
from grounding.logging.select import stage_name, word_name


def describe_changes(
    steps: np.ndarray,
    words: Sequence[str],
    trial_word: np.ndarray | None = None,
    previous: np.ndarray | None = None,
    detail: str = "trial",
) -> tuple[np.ndarray, list[str], list[str]]:
    """Rows of ``steps`` where a stage, a trial or a phase/cycle begins, with their text events
    (levels STAGE, TRIAL, PHASE); ``detail="epoch"`` (the live view) gives one EPOCH event per
    epoch instead of the trials and phases.  ``previous`` is the row before ``steps[0]`` (the
    live view's last row), so a block that continues a trial starts no new one.
    Returns (row positions, texts, levels)."""
    n = len(steps)
    if n == 0:
        return np.zeros(0, np.int64), [], []
    tw = steps["word"] if trial_word is None else trial_word
    before = steps[0] if previous is None else previous

    def changed(f: str) -> np.ndarray:  # row differs from the row before it in field f
        a = steps[f]
        out = np.empty(n, bool)
        out[0] = a[0] != before[f]
        np.not_equal(a[1:], a[:-1], out=out[1:])
        return out

    new_stage = changed("stage")
    new_epoch = new_stage | changed("epoch")
    new_trial = new_epoch | changed("trial")
    new_phase = new_trial | changed("phase") | changed("cycle")
    if previous is None:
        new_trial[0] = new_stage[0] = new_epoch[0] = new_phase[0] = True
    if detail == "epoch":
        at = np.flatnonzero(new_epoch)
        st, ep = steps["stage"][at].tolist(), steps["epoch"][at].tolist()
        rows, texts, levels = [], [], []
        for k, r in enumerate(at.tolist()):
            if new_stage[r]:
                rows.append(r)
                texts.append(f"stage {stage_name(st[k])} begins")
                levels.append("STAGE")
            rows.append(r)
            texts.append(f"{stage_name(st[k])} epoch {ep[k]}")
            levels.append("EPOCH")
        return np.asarray(rows, np.int64), texts, levels
    at = np.flatnonzero(new_phase)
    cols = {f: steps[f][at].tolist() for f in ("stage", "epoch", "trial", "phase", "cycle", "word")}
    trial_of = tw[at].tolist()
    rows: list[int] = []
    texts: list[str] = []
    levels: list[str] = []
    for k, r in enumerate(at.tolist()):
        stage = stage_name(cols["stage"][k])
        code = cols["phase"][k]
        phase = PHASES[code] if code < len(PHASES) else f"phase {code}"
        if new_stage[r]:
            rows.append(r)
            texts.append(f"stage {stage} begins")
            levels.append("STAGE")
        if new_trial[r]:
            # a recall happens only inside a grounding transfer, whose word it does not show
            kind = "transfer" if phase in ("recall", "transfer") else phase
            known = trial_word is not None or phase != "recall"
            word = word_name(words, trial_of[k]) if known else "a new word"
            rows.append(r)
            texts.append(
                f"{stage} epoch {cols['epoch'][k]} trial {cols['trial'][k]}: {word} ({kind})"
            )
            levels.append("TRIAL")
        if phase in ("recall", "transfer"):  # the cycles of a grounding transfer
            rows.append(r)
            texts.append(
                f"{phase} cycle {cols['cycle'][k]}: input {word_name(words, cols['word'][k])}"
            )
            levels.append("PHASE")
    return np.asarray(rows, np.int64), texts, levels
