"""Helpers for the sweep tests: a tiny config, and task functions for the engine tests.

The task functions live here (not in a test module) so that the spawn workers of the local pool
can import them cheaply by name.
"""

from __future__ import annotations

import os

TINY_TOML = """\
# a replication in about a second: 10 steps an action, 1 epoch a stage
[curriculum]
steps_per_action = 10
bg_epochs = 1
hg1_epochs = 1
hg2_epochs = 1
"""


def echo_or_die(job) -> dict:
    """A stand-in task: replication 1 kills its worker process, the others return at once."""
    if job.index == 1:
        os._exit(3)
    return {"index": job.index, "seed": 0, "completed": True, "steps": 1, "words": {},
            "levels": {}, "stopped_at": "", "error": ""}
