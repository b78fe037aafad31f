"""The MCAP logs of an operator session (`grounding talk`): names, metadata, one per lexicon.

A session logs every action exactly as training does, through the same kind of sink, into the
run folder beside the training logs: ``talk-000.mcap``, ``talk-001.mcap``, ... (the first free
number; a log is never overwritten).  A log names its words in its head metadata, which is
what `grounding analyze` reads before decoding, so a log must never hold a word its head does
not name: when a description adds a word, the session closes its log and goes on in the next
one.  The global step and the sim time go on counting across the files of a session, and the
``talk`` metadata record ties them together (``session``: the first file's name, ``part``).

The session sees one sink throughout (``TalkLog.sink``); only the file behind it changes.  A
live rerun view (``live``: spawn, connect[=URL] or save=FILE.rrd) wraps that one sink, so the
whole session is one recording in the viewer.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from grounding.core.body import BODY_RECORD, body_record
from grounding.core.runfolder import RunFolder, versions
from grounding.learner.lexicon import Lexicon
from grounding.logging.errors import LogExistsError
from grounding.logging.schema import N_HIDDEN
from grounding.logging.sink import NullSink, StepSink
from grounding.logging.writer import open_sink

MAX_LOGS = 1000


class _Current:
    """A StepSink that forwards to whichever log file is current."""

    def __init__(self, target: StepSink):
        self.target = target

    def write_steps(self, steps: np.ndarray, log_time_ns: np.ndarray) -> None:
        self.target.write_steps(steps, log_time_ns)

    def write_trial(self, trial: np.ndarray, log_time_ns: int) -> None:
        self.target.write_trial(trial, log_time_ns)

    def close(self) -> None:
        self.target.close()


class TalkLog:
    """The session's sink: the current ``talk-NNN.mcap`` in ``folder`` (None: no file), and
    optionally a live view around it."""

    def __init__(self, folder: Path | None, *, urdf: str, config_toml: str,
                 run: dict[str, str], talk: dict[str, str], live: str | None = None,
                 replication: int = 0, hidden_units: int = N_HIDDEN):
        if live is not None:  # a bad or unreachable target is refused before any file is made
            from grounding.logging.rerun.viewer import check_target

            check_target(live)
        self.folder = Path(folder) if folder is not None else None
        self.urdf = urdf
        self.config_toml = config_toml
        self.run = dict(run)
        self.talk = dict(talk)
        self.live_target = live
        self.replication = replication
        self.hidden_units = hidden_units  # the network's, which its steps' records hold
        self.paths: list[Path] = []
        self._current = _Current(NullSink())
        self._live = None
        self.sink: StepSink = self._current

    @staticmethod
    def _words(lexicon: Lexicon) -> list[str]:
        return lexicon.by_unit() + [""] * (lexicon.input_units - len(lexicon.words))

    def _metadata(self, lexicon: Lexicon, talk: dict[str, str]) -> dict[str, dict[str, str]]:
        return {"config": {"toml": self.config_toml},
                "lexicon": {"toml": lexicon.to_toml()},
                "run": {**self.run, **versions()},
                "talk": talk,
                BODY_RECORD: body_record()}

    def open(self, lexicon: Lexicon, first_step: int) -> StepSink:
        """Go on in the next free ``talk-NNN.mcap`` (closing the current one), whose head names
        every word of ``lexicon``; returns the session's sink (always the same object)."""
        words = self._words(lexicon)
        if self.folder is not None:
            self._current.target.close()
            self._current.target = self._next_file(lexicon, words, first_step)
        if self.live_target is not None:
            if self._live is None:
                from grounding.logging.rerun.live import LiveSink

                talk = {**self.talk, "session": self.paths[0].name if self.paths else "",
                        "part": "0", "first_step": str(first_step)}
                name = f"talk: {self.paths[0].stem}" if self.paths else "talk"
                self._live = LiveSink(self._current, self.live_target, urdf=self.urdf,
                                      words=words, metadata=self._metadata(lexicon, talk),
                                      replication=self.replication, recording_name=name)
                self.sink = self._live
            else:
                self._live.words = list(words)  # new words are named in the live view too
        return self.sink

    def _next_file(self, lexicon: Lexicon, words: list[str], first_step: int) -> StepSink:
        part = len(self.paths)
        for index in range(MAX_LOGS):
            path = RunFolder(self.folder).talk_log(index)
            if path.exists():
                continue
            talk = {**self.talk, "session": (self.paths[0] if self.paths else path).name,
                    "part": str(part), "first_step": str(first_step)}
            try:
                sink = open_sink(path, "steps", urdf=self.urdf, words=words,
                                 metadata=self._metadata(lexicon, talk),
                                 hidden_units=self.hidden_units)
            except LogExistsError:  # another session took it since exists() looked
                continue
            self.paths.append(path)
            return sink
        raise LogExistsError(f"{self.folder} already holds {MAX_LOGS} talk logs")

    @property
    def path(self) -> Path | None:
        return self.paths[-1] if self.paths else None

    def close(self) -> None:
        """Finish the current file and the live view; safe to call twice."""
        self.sink.close()
