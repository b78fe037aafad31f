"""Offline analysis of a run's logs.  The documented entry points (``docs/ANALYSIS.md``):

- ``scan_run`` and ``scan_trials``: every step and every trial of a run, as lazy polars frames;
- ``open_run``: a run folder or a log, checked, with what its logs say about it (``Run.meta``:
  the config, the lexicon, the words and their levels, the output map; ``Run.manifest`` and
  ``Run.summary``);
- ``joint_names`` and ``by_joint``: the joints of the 8-vector columns, by name;
- ``export_parquet``: a run's steps and trials as parquet files, for DuckDB or pandas.
"""

from .columns import by_joint, joint_names
from .export import export_parquet
from .meta import RunMeta
from .scan import ScanStats, scan_run, scan_trials
from .source import Run, open_run

__all__ = ["Run", "RunMeta", "ScanStats", "by_joint", "export_parquet", "joint_names",
           "open_run", "scan_run", "scan_trials"]
