"""Running experiments: one run, the process pool and Ray engines, grids and sweeps.

``grounding.experiment.run(config)`` runs an experiment as `grounding run` does: the run
folder, then its report and its replay.
"""

from .runner import RunOutcome, run

__all__ = ["RunOutcome", "run"]
