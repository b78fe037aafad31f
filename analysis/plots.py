"""What every figure of the report shares: the headless backend, colours, stage marks, saving.

The backend is Agg (files only), chosen before pyplot is imported, so a report can be written on
a machine with no display and no GUI toolkit.  Each figure is closed after saving: a report
makes a dozen and pyplot would otherwise keep them all alive.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .meta import RunMeta  # noqa: E402
from .stats import plural  # noqa: E402

LEVEL_COLOURS = {0: "#1f77b4", 1: "#ff7f0e", 2: "#2ca02c", 3: "#9467bd"}
MODULE_COLOURS = ("#4c72b0", "#dd8452", "#55a868", "#c44e52", "#8172b3", "#937860")
PAPER_COLOUR = "#7f7f7f"
DPI = 110


def figure(ncols: int = 1, nrows: int = 1, width: float = 6.0, height: float = 4.0, **kw):
    """A figure of ``nrows`` x ``ncols`` panels, each ``width`` x ``height`` inches."""
    return plt.subplots(nrows, ncols, figsize=(width * ncols, height * nrows),
                        layout="constrained", squeeze=False, **kw)


def over(table) -> str:
    """"3 replications": how many replications a table's spread is over (for titles)."""
    return plural(int(table["n_replications"].max() or 0), "replication")


def level_colour(level: int) -> str:
    return LEVEL_COLOURS.get(level, "#333333")


def mark_stages(ax, meta: RunMeta, label: bool = True) -> None:
    """Dashed lines at the stage boundaries, the stage names along the top (call it after
    plotting the data, so that names of stages outside the panel's x range are left out)."""
    lo, hi = ax.get_xlim()
    for stage, start, end in meta.boundaries:
        if start > 0:
            ax.axvline(start - 0.5, color="#999999", lw=0.8, ls="--", zorder=0)
        if label and end > start and lo <= (start + end - 1) / 2 <= hi:
            ax.text((start + end - 1) / 2, 1.0, stage, transform=ax.get_xaxis_transform(),
                    ha="center", va="bottom", fontsize=8, color="#555555")


def band(ax, frame, x: str, key: str, colour: str, label: str | None = None,
         lw: float = 1.4, alpha: float = 0.2) -> None:
    """The mean over replications of ``key`` as a line, and the range over replications
    (lowest to highest, ``<key>_min`` .. ``<key>_max``) as a band.  A range, not ±sd,
    because these axes are logarithmic: mean − sd is often below zero."""
    xs = np.asarray(frame[x], float)
    ax.plot(xs, np.asarray(frame[f"{key}_mean"], float), color=colour, lw=lw, label=label)
    lo, hi = np.asarray(frame[f"{key}_min"], float), np.asarray(frame[f"{key}_max"], float)
    if np.nanmax(hi - lo, initial=0.0) > 0:
        ax.fill_between(xs, lo, hi, color=colour, alpha=alpha, lw=0)


def nan_to_zero(values) -> np.ndarray:
    return np.nan_to_num(np.asarray(values, float), nan=0.0)


def save(fig, path: Path) -> Path:
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def patch(colour: str, label: str):
    """A legend entry for bars whose drawn colours vary (pale, per level)."""
    from matplotlib.patches import Patch

    return Patch(color=colour, label=label)
