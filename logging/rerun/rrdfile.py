"""An ``.rrd`` file that appears whole or not at all, and whose full disk is an error.

rerun's own file sink (``RecordingStream.save``) writes from a thread of its own: on a full
disk it logs to stderr, and then ``flush`` either raises a bare RuntimeError or hangs for good
(at no CPU); an interrupted replay leaves a partial file under its
final name, which ``rerun rrd verify`` accepts.  So rerun encodes into memory instead (a
binary stream), and the bytes go through grounding.core.files when the recording is done: a
temporary name beside the target, fsync, and a move into place that never replaces a file.
The cost is that the encoded recording is held in memory until then (~1.5 KB a step).

A binary stream's every read is a complete rrd stream of its own (header and footer), and two
of them end to end do not make a valid file, so it is read once, at the end.
"""

from __future__ import annotations

import os
from pathlib import Path

import rerun as rr

from grounding.core import files
from grounding.logging.errors import LogWriteError


class RrdFile:
    """A recording bound for ``path``, which is checked now (it must not exist, its folder
    must) and written by ``finish``; leaving the ``with`` block without it writes nothing."""

    def __init__(self, path: str | os.PathLike, application_id: str, recording_id=None):
        try:
            self.path = files.check_new_file(path)
        except files.WriteError as e:
            raise LogWriteError(str(e)) from None
        self.rec = rr.RecordingStream(application_id, recording_id=recording_id)
        self._stream = self.rec.binary_stream()
        self._done = False

    def send_blueprint(self, blueprint) -> None:
        """The layout the file opens with: its default blueprint, as ``rec.save(path,
        default_blueprint=...)`` would store it."""
        self.rec.send_blueprint(blueprint, make_active=False, make_default=True)

    def finish(self) -> Path:
        """Encode what is left and write the file; LogWriteError (naming it) if it cannot."""
        self._done = True
        self.rec.flush()
        data = self._stream.read(flush=True) or b""
        try:
            return files.write_bytes(self.path, data)
        except files.WriteError as e:
            raise LogWriteError(str(e)) from None

    def close(self) -> None:
        """Disconnect; a recording never finished is dropped (read out of the stream, so that
        rerun does not warn about the data it drops)."""
        if not self._done:
            self._done = True
            self._stream.read(flush=False)
        self.rec.disconnect()

    def __enter__(self) -> RrdFile:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
