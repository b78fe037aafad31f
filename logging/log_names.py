"""What a grounding log calls its channels and its own metadata, and how its ``schema`` record
names the words: one owner for the writer, which writes them, and every reader.

A module of its own because the readers (the analysis, the replay, the export) need these and
nothing else of the writer, whose fast record packing compiles with numba: importing it would
cost every report the compiler's start-up.
"""

from __future__ import annotations

import re
from collections.abc import Mapping

STEP_TOPIC = "/step"
TRIAL_TOPIC = "/trial"
ROBOT_TOPIC = "/robot_description"
SCHEMA_RECORD = "schema"  # the metadata record the writer writes itself
STRING_SCHEMA = "std_msgs/msg/String"

_COUNT = re.compile(r"[0-9]{1,3}")


def schema_words(record: Mapping[str, str]) -> list[str]:
    """The words a ``schema`` record names, by input unit ("" for a free unit), checked before
    a reader uses them: ValueError saying what is wrong (a count that is not a number up to
    256, a word named for two units)."""
    count = record.get("n_words", "0")
    if not isinstance(count, str) or not _COUNT.fullmatch(count) or int(count) > 256:
        raise ValueError(f"says n_words = {count!r}, not a whole number up to 256")
    words = [record.get(f"word.{i}", "") for i in range(int(count))]
    named = [w for w in words if w]
    twice = sorted({w for w in named if named.count(w) > 1})
    if twice:
        raise ValueError(f"names {', '.join(twice)} for more than one input unit")
    return words
