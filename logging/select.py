"""Choosing an episode of a run: one replication of a run folder (or a log), and the steps of
a stage, an epoch or a word in it.  Anything the run does not have is refused with one line
(ReplaySelectionError) that lists what it does have.

Shared by every view of a log that picks episodes the same way: the rerun replay
(``logging/rerun/export.py``) and the ROS 2 export (``logging/ros2/export.py``).
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TypedDict, Unpack

import numpy as np

from grounding.core import runfolder
from grounding.core.names import STAGES
from grounding.logging import partial, schema
from grounding.logging.errors import IncompleteLogWarning, LogFormatError, ReplaySelectionError
from grounding.logging.reader import LogData, read_log


def stage_name(code: int) -> str:
    return STAGES[code] if code < len(STAGES) else f"stage {code}"


def word_name(words: Sequence[str], code: int) -> str:
    return words[code] if code < len(words) and words[code] else f"word {code}"


@dataclass
class Selection:
    """Rows of ``log.steps`` to replay, in log order, and a one-line description of them."""

    index: np.ndarray
    label: str


def _ranges(values: Iterable[int]) -> str:
    """``[0, 1, 2, 5, 7, 8]`` → ``'0-2, 5, 7-8'``."""
    vals = sorted(set(int(v) for v in values))
    parts: list[str] = []
    start = prev = None
    for v in vals + [None]:
        if start is not None and (v is None or v != prev + 1):
            parts.append(f"{start}" if start == prev else f"{start}-{prev}")
            start = None
        if v is not None and start is None:
            start = v
        prev = v
    return ", ".join(parts) or "none"


def trial_words(log: LogData) -> np.ndarray:
    """Per step, the word of the trial it belongs to (a recall step's own input is the defining
    word, not the trial's).  From /trial; a trial without a row (a cut log) uses its steps'."""
    steps = log.steps
    out = steps["word"].copy()
    if len(log.trials) == 0 or len(steps) == 0:
        return out

    def key(a: np.ndarray) -> np.ndarray:
        return (
            (a["stage"].astype(np.uint64) << np.uint64(32))
            | (a["epoch"].astype(np.uint64) << np.uint64(16))
            | a["trial"].astype(np.uint64)
        )

    tkeys = key(log.trials)
    order = np.argsort(tkeys, kind="stable")
    tkeys = tkeys[order]
    skeys = key(steps)
    pos = np.clip(np.searchsorted(tkeys, skeys), 0, len(tkeys) - 1)
    found = tkeys[pos] == skeys
    out[found] = log.trials["word"][order][pos[found]]
    return out


def select_steps(
    log: LogData,
    *,
    stage: str | None = None,
    epoch: int | str | None = None,
    word: str | None = None,
    where: str | None = None,
) -> Selection:
    """The steps of ``stage`` (default ``TEST``; ``all`` for every stage), ``epoch`` (a number or
    ``last``: the last the stage has) and ``word`` (the trials of that word).  Raises
    ReplaySelectionError, one line listing what the log does have, for anything it has not."""
    where = where or str(log.path)
    steps = log.steps
    if len(steps) == 0:
        raise ReplaySelectionError(
            f"{where} has no steps to replay (a log written at level 'trials'?)"
        )
    codes = [int(c) for c in np.unique(steps["stage"])]
    present = [stage_name(c) for c in codes]
    stage_text = "TEST" if stage is None else str(stage)
    if stage_text.lower() in ("all", "*"):
        mask = np.ones(len(steps), bool)
        label = "all stages"
    else:
        name = stage_text.upper()
        if name not in present:
            raise ReplaySelectionError(
                f"{where} has no stage {stage_text!r}; it has {', '.join(present)} (or 'all')"
            )
        mask = steps["stage"] == schema.STAGE_CODE[name]
        label = name
    chosen_stages = [c for c in codes if mask[steps["stage"] == c].any()]

    if epoch is not None:
        ep = steps["epoch"]
        if str(epoch).lower() == "last":
            keep = np.zeros(len(steps), bool)
            for c in chosen_stages:
                in_stage = mask & (steps["stage"] == c)
                keep |= in_stage & (ep == ep[in_stage].max())
            mask = keep
            label += " last epoch"
        else:
            listing = "; ".join(
                f"{stage_name(c)} epochs {_ranges(ep[mask & (steps['stage'] == c)])}"
                for c in chosen_stages
            )
            try:
                e = int(epoch)
            except (TypeError, ValueError):
                raise ReplaySelectionError(
                    f"epoch must be a number or 'last', not {epoch!r}; {where}: {listing}"
                ) from None
            if not (mask & (ep == e)).any():
                raise ReplaySelectionError(f"{where} has no epoch {e} in {label}; it has {listing}")
            mask &= ep == e
            label += f" epoch {e}"

    if word is not None:
        tw = trial_words(log)
        here = sorted({int(w) for w in np.unique(tw[mask])})
        here_names = [word_name(log.words, w) for w in here]
        name = str(word).upper()
        codes_for = [i for i, w in enumerate(log.words) if w.upper() == name]
        if not codes_for or not (mask & (tw == codes_for[0])).any():
            what = "no word" if not codes_for else "no trial of"
            raise ReplaySelectionError(
                f"{where} has {what} {word!r} in {label}; words there: {', '.join(here_names)}"
            )
        mask &= tw == codes_for[0]
        label += f" {log.words[codes_for[0]]}"
    return Selection(np.flatnonzero(mask), label)


def trials_ending_in(log: LogData, index: np.ndarray) -> np.ndarray:
    """Rows of ``log.trials`` whose last step is one of the steps ``index`` (rows of
    ``log.steps``) selects: the trials a selection holds to their end."""
    if len(log.trials) == 0:
        return np.zeros(0, np.int64)
    last = log.trials["first_step"].astype(np.int64) + log.trials["n_steps"] - 1
    return np.flatnonzero(np.isin(last, log.steps["step"][index].astype(np.int64)))


@dataclass
class Episode:
    """What a view of a run shows: one selection of one replication, thinned to one step in
    ``every``, and where its file goes unless told."""

    log: LogData
    where: str  # the replication, for messages
    selected: np.ndarray  # rows of ``log.steps`` the selection holds
    shown: np.ndarray  # the rows shown: one in ``every`` of them
    label: str
    folder: Path  # the run folder asked of, or the log's folder
    asked: tuple  # (replication, stage, epoch, word, every) as given, for file names

    def default_out(self, name: Callable[..., str]) -> Path:
        """``folder / name(replication, stage, epoch, word, every)``: e.g. with
        ``core.runfolder.replay_name``, ``replay-rep000-TEST.rrd`` beside the log."""
        return self.folder / name(*self.asked)


class Choice(TypedDict, total=False):
    """The episode choice every view of a run takes (``grounding replay`` and ``grounding
    export``): which replication, stage (BG, HG1, HG2, TEST or ``all``), epoch (a number or
    ``last``) and word's trials, and one step in ``every``."""

    replication: int
    stage: str | None
    epoch: int | str | None
    word: str | None
    every: int


def asked(choice: Choice) -> tuple:
    """(replication, stage, epoch, word, every) as a choice gives them, with their defaults."""
    unknown = set(choice) - set(Choice.__annotations__)
    if unknown:  # a misspelt keyword must not silently choose the default
        raise TypeError(f"unknown episode choice {', '.join(sorted(unknown))}")
    return (choice.get("replication", 0), choice.get("stage"), choice.get("epoch"),
            choice.get("word"), choice.get("every", 1))


def choose(run_or_log: str | os.PathLike | LogData, *, verify: bool = True,
           **choice: Unpack[Choice]) -> Episode:
    """The episode of ``run_or_log`` (a run folder, a log or a LogData) that ``replication``,
    ``stage``, ``epoch`` and ``word`` choose (select_steps), one step in ``every`` shown.
    Raises ReplaySelectionError, one line, for anything the run does not have.  Of a finished
    log only the chunks the episode's stage and epoch lie in are read (logging/partial.py)."""
    replication, stage, epoch, word, every = asked(choice)
    if not isinstance(every, int) or isinstance(every, bool) or every < 1:
        raise ReplaySelectionError(f"every must be a whole number >= 1, not {every!r}")
    log, where = load_replication(run_or_log, replication, verify=verify,
                                  wanted=lambda trials: episode_keys(trials, stage, epoch))
    sel = select_steps(log, stage=stage, epoch=epoch, word=word, where=where)
    given = None if isinstance(run_or_log, LogData) else Path(run_or_log)
    folder = given if given is not None and given.is_dir() else log.path.parent
    label = sel.label if every == 1 else f"{sel.label}, every {every} steps"
    return Episode(log, where, sel.index, sel.index[::every], label, folder,
                   asked(choice))


def episode_keys(trials: np.ndarray, stage: str | None, epoch: int | str | None
                 ) -> partial.KeyRanges | None:
    """The stage and epoch keys whose steps ``select_steps`` can choose from, as the log's
    trials say; None where every step is to be read (all stages), or where the log has not
    what is asked (a whole read then says what it has)."""
    name = "TEST" if stage is None else str(stage).upper()
    if name not in schema.STAGE_CODE:
        return None
    code = schema.STAGE_CODE[name]
    in_stage = trials["stage"] == code
    if not in_stage.any():
        return None
    if epoch is None:
        return partial.KeyRanges.of(code)
    if str(epoch).lower() == "last":
        return partial.KeyRanges.of(code, int(trials["epoch"][in_stage].max()))
    try:
        e = int(epoch)
    except (TypeError, ValueError):
        return None
    if not 0 <= e <= 0xFFFF or not (in_stage & (trials["epoch"] == e)).any():
        return None
    return partial.KeyRanges.of(code, e)


Wanted = Callable[[np.ndarray], "partial.KeyRanges | None"]


def load_replication(run_or_log: str | os.PathLike | LogData, replication: int = 0, *,
                     verify: bool = True, wanted: Wanted | None = None) -> tuple[LogData, str]:
    """The log of ``replication`` of a run folder (or the log file / LogData itself), and a
    name for it in messages; ``verify`` as read_log's.  ``wanted``: given a finished log's
    trials, the keys of the steps to read (None: all of them); without it, every step."""
    if isinstance(run_or_log, LogData):
        if replication not in (0, None):
            raise ReplaySelectionError(
                f"{run_or_log.path} is a single log: replication 0 only, not {replication}"
            )
        return run_or_log, str(run_or_log.path)
    path = Path(run_or_log)
    if path.is_dir():
        logs, manifest = runfolder.listed_logs(path)
        have = [i for i, p in enumerate(logs) if p.is_file()]
        if not have and logs:
            raise ReplaySelectionError(f"{path}: none of the logs its manifest lists is a file "
                                       f"({', '.join(p.name for p in logs)})")
        if not have:
            raise ReplaySelectionError(f"{path}: no replication logs (no manifest.json, no .mcap)")
        try:
            r = int(replication)
        except (TypeError, ValueError):
            r = -1
        if 0 <= r < len(logs) and r not in have:
            raise ReplaySelectionError(f"{path}: the log of replication {r}, {logs[r].name}, is "
                                       f"missing (the manifest lists it); it has {_ranges(have)}")
        if r not in have:
            raise ReplaySelectionError(
                f"{path} has no replication {replication!r}; it has {_ranges(have)}"
            )
        part = _read_part(logs[r], verify, wanted)
        if part is not None:
            return part, f"replication {r} of {path}"
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", IncompleteLogWarning)
            log = read_log(logs[r], verify=verify)
        if runfolder.claims_complete(manifest) and not log.complete and not log.damage:
            said = runfolder.unfinished_under_complete(logs[r], log.why)
            if verify:
                raise LogFormatError(said)
            caught.insert(0, warnings.WarningMessage(
                said + " (read as it is: --no-verify)", IncompleteLogWarning, __file__, 0))
        for w in caught:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        return log, f"replication {r} of {path}"
    if path.exists():  # a log (read_log refuses anything but a regular file)
        if replication not in (0, None):
            raise ReplaySelectionError(
                f"{path} is a single log: replication 0 only, not {replication}"
            )
        part = _read_part(path, verify, wanted)
        return (read_log(path, verify=verify) if part is None else part), str(path)
    raise ReplaySelectionError(f"{path}: no such run folder or log file")


def _read_part(path: Path, verify: bool, wanted: Wanted | None) -> LogData | None:
    """The log with only the steps ``wanted`` asks for, or None for a whole read: nothing is
    wanted in part, the log is unfinished or does not read in part (a damaged one: the whole
    read then says what is wrong, as it always has)."""
    if wanted is None or not path.is_file():
        return None
    try:
        opened = partial.read_trials(path, verify=verify)
        if opened is None:
            return None
        with opened.log:
            keys = wanted(opened.trials)
            return None if keys is None else partial.read_keys(opened, keys)
    except LogFormatError:
        return None
