"""The log's exception types, all GroundingErrors, so the CLI prints them as one line.

Each message is complete on its own (path and cause), because ``grounding`` prints
``str(exc)`` and exits non-zero rather than showing a traceback for an ordinary failure such as a
full disk or a file that is not a log.
"""

from __future__ import annotations

from grounding.core.errors import GroundingError


class LogError(GroundingError):
    """Base of every error the logging layer raises on purpose."""


class LogWriteError(LogError):
    """The log could not be written: unwritable folder, full disk, file too large, …"""


class LogExistsError(LogWriteError):
    """The log file already exists; logs are never overwritten."""


class LogFormatError(LogError):
    """The file is not a log this version of the project can read."""


class IncompleteLogWarning(UserWarning):
    """The log was never finished (a killed run): only its complete chunks were read."""


class ReplaySelectionError(LogFormatError):
    """A replay asked for a replication, stage, epoch or word the run does not have.

    A ``LogFormatError`` so that every caller that prints the log's errors as one line already
    prints this one; the message lists what the run does have.
    """


class ViewerError(LogWriteError):
    """The rerun viewer could not be reached: no display to spawn one on, or a bad URL."""
