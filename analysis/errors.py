"""The analysis's own error, a GroundingError, so `grounding analyze` prints one line, never a
traceback.

Every message is complete on its own (the path and what is wrong with it): the CLI prints
``str(exc)`` and exits with status 2.  What the run folder's format or the log's reader find
wrong raises their own GroundingErrors (``RunFolderError``, ``LogFormatError``), as one line too.
"""

from __future__ import annotations

from grounding.core.errors import GroundingError


class AnalysisError(GroundingError):
    """The input is not something the analysis can read: not a run folder, not a log, a log of
    another schema version, or a run with nothing logged in it."""
