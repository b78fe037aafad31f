"""Offline analysis of a run's logs.  The documented entry points are the lazy scans
(``docs/ANALYSIS.md``): ``scan_run`` over every step of a run, ``scan_trials`` over its trials."""

from .scan import ScanStats, scan_run, scan_trials

__all__ = ["ScanStats", "scan_run", "scan_trials"]
