"""The analysis's one exception type, so `grounding analyze` prints one line, never a traceback.

Every message is complete on its own (the path and what is wrong with it): the CLI prints
``str(exc)`` and exits with status 2.  Damage the logging layer detects (``LogFormatError``) is
re-raised as an AnalysisError too, so a caller of ``write_report`` needs to catch one type.
"""

from __future__ import annotations


class AnalysisError(Exception):
    """The input is not something the analysis can read: not a run folder, not a log, a log of
    another schema version, or a run with nothing logged in it."""
