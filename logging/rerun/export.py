"""Replay of a logged episode in rerun: both robots in 3D and the signals that drove them.

``write_replay`` turns a selection of one replication's MCAP log (a stage, an epoch, a word;
logging/select.py) into an ``.rrd`` file that opens ready to read: the blueprint saved in it
(blueprint.py) puts the 3D scene (scene.py) beside the plots, and the events (events.py) say
where each stage, trial and transfer cycle begins.  Nothing is re-simulated; everything comes
from the log, the robot and its map of outputs to joints included.  A whole replication
(~750k steps) takes seconds: every entity is sent in bulk, one ``send_columns`` per block.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Unpack

import numpy as np
import rerun as rr

from grounding.core import runfolder
from grounding.logging.errors import ReplaySelectionError
from grounding.logging.reader import LogData
from grounding.logging.select import Choice, choose, trial_words, trials_ending_in
from grounding.logging.select import asked as _asked

from .blueprint import blueprint
from .events import describe_changes
from .rrdfile import RrdFile
from .scene import APPLICATION_ID, Scene

SEND_ROWS = 1 << 16  # rows per send_columns call: chunks the viewer handles comfortably


def write_replay(
    run_or_log: str | os.PathLike | LogData,
    out_path: str | os.PathLike | None = None,
    *,
    verify: bool = True,
    progress: Callable[[int, int], None] | None = None,
    **choice: Unpack[Choice],
) -> Path:
    """Write the ``.rrd`` replay of a selection of one replication (default: its TEST stage).

    ``run_or_log`` is a run folder (its ``manifest.json`` lists the logs), one MCAP log, or a
    LogData already read; ``out_path`` defaults to ``replay-<selection>.rrd`` beside the log
    (grounding.core.runfolder.replay_name).  ``stage`` is BG, HG1, HG2, TEST or ``all``;
    ``epoch`` a number or ``last``; ``word`` a word of the lexicon (its trials).  ``every``
    keeps one step in ``every`` (a whole replication is ~1.5 KB a step in the file).
    ``verify``: check the log's CRCs (grounding.logging.reader.read_log).  Raises
    ReplaySelectionError (one line listing what exists) for a selection the run does not have,
    LogWriteError if the file exists (a replay is never overwritten) or cannot be written
    (checked before the log is read).  ``progress(steps sent, steps in all)`` is called
    as each block is sent.  Returns the path written.
    """
    if out_path is None:  # beside the log, or in the run folder
        name = runfolder.replay_name(*_asked(choice))
        given = run_or_log.path if isinstance(run_or_log, LogData) else Path(run_or_log)
        if not given.exists():
            raise ReplaySelectionError(f"{given}: no such run folder or log file")
        out_path = (given if given.is_dir() else given.parent) / name
    with RrdFile(out_path, APPLICATION_ID, uuid.uuid4()) as file:  # checked before reading
        rec = file.rec
        episode = choose(run_or_log, verify=verify, **choice)
        log, where, index, label = episode.log, episode.where, episode.shown, episode.label
        scene = Scene.from_log(log)
        file.send_blueprint(blueprint(scene))
        rec.send_recording_name(f"{where}: {label}")
        scene.log_static(rec)
        steps, times = log.steps, log.step_log_time_ns
        for a in range(0, len(index), SEND_ROWS):
            rows = index[a : a + SEND_ROWS]
            scene.send_steps(rec, steps[rows], times[rows])
            if progress is not None:
                progress(a + len(rows), len(index))
        _send_replay_events(rec, log, episode.selected, index, label, scene)
        return file.finish()


def _send_replay_events(
    rec: rr.RecordingStream,
    log: LogData,
    selected: np.ndarray,
    shown: np.ndarray,
    label: str,
    scene: Scene,
) -> None:
    """Text events (notes, stage/trial/phase changes) and the per-trial errors."""
    steps, times = log.steps[shown], log.step_log_time_ns[shown]
    rows, texts, levels = describe_changes(steps, log.words, trial_words(log)[shown])
    notes = [f"replay of {label}: {len(shown)} steps"] + scene.notes + log.notes
    first = np.zeros(len(notes), np.int64)
    Scene.send_events(
        rec,
        np.concatenate([steps[first], steps[rows]]),
        np.concatenate([times[first], times[rows]]),
        notes + texts,
        ["INFO"] * len(notes) + levels,
    )
    inside = trials_ending_in(log, selected)
    if len(inside):
        trials = log.trials[inside]
        last = trials["first_step"].astype(np.int64) + trials["n_steps"] - 1
        Scene.send_trials(rec, trials, last, log.trial_log_time_ns[inside])
