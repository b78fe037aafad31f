"""The root of every error a user can cause, so the command line can catch exactly those.

Each part raises its own subclass (``ConfigError``, ``LexiconError``, ``LogFormatError``...),
defined where the mistake is found, with a message that is complete on its own: the command
line prints ``str(error)`` as one line and exits with status 2.  Anything else that escapes is
a bug and is shown as one (a traceback).
"""

from __future__ import annotations


class GroundingError(Exception):
    """Bad input, or a run that cannot go on for a reason the user can act on."""


class UsageError(GroundingError):
    """A command-line option or argument that cannot be used."""


class MissingExtraError(GroundingError):
    """An optional part of the project that this installation lacks."""

    def __init__(self, what: str, extra: str):
        super().__init__(f"{what} needs the optional extra [{extra}]: "
                         f"pip install -e '.[{extra}]' (from a checkout) or "
                         f"pip install 'grounding-transfer[{extra}]'")
        self.extra = extra
