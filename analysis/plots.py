"""What every figure of the report shares: the headless backend, sizes, fonts, colours, stage
marks, log axes, labels that keep apart, saving.

The backend is Agg (files only), chosen before pyplot is imported, so a report can be written on
a machine with no display and no GUI toolkit.  Each figure is closed after saving: a report
makes a dozen and pyplot would otherwise keep them all alive.

Sizes are for reading at 100 %: a figure is at most ``PAGE_WIDTH`` inches wide at ``DPI``, the
width the report's page shows it at without scaling, and its smallest text is
``SMALL`` points (11 px).  The layout is fixed margins in inches (``figure``), not matplotlib's
constrained layout: that measures every tick label of every panel once more before the figure
is drawn, and the report's figures were mostly layout and ticks.  For the same reason log axes
label their decades in plain numbers (``log_axis``; the default's mathtext is parsed per
label) and carry no minor labels.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import ticker  # noqa: E402

from .meta import RunMeta  # noqa: E402
from .stats import plural  # noqa: E402

LEVEL_COLOURS = {0: "#1f77b4", 1: "#ff7f0e", 2: "#2ca02c", 3: "#9467bd"}
MODULE_COLOURS = ("#4c72b0", "#dd8452", "#55a868", "#c44e52", "#8172b3", "#937860")
PAPER_COLOUR = "#7f7f7f"
DPI = 100
PAGE_WIDTH = 10.4  # inches: 1040 px, the report page's width for a figure
SMALL = 8  # points: the smallest text of a figure (legends, cell values)

plt.rcParams.update({
    "font.size": 10, "axes.titlesize": 10, "axes.labelsize": 10, "xtick.labelsize": 9,
    "ytick.labelsize": 9, "legend.fontsize": SMALL + 0.5, "legend.title_fontsize": SMALL + 0.5,
    "figure.titlesize": 11, "axes.formatter.use_mathtext": False, "savefig.dpi": DPI,
})


@dataclass(frozen=True)
class Margins:
    """Room around and between the panels, in inches."""

    left: float = 0.75
    right: float = 0.2
    bottom: float = 0.6
    top: float = 0.55  # a suptitle and the panels' titles
    wgap: float = 0.55
    hgap: float = 0.6


def figure(ncols: int = 1, nrows: int = 1, *, width: float = PAGE_WIDTH, height: float = 4.0,
           margins: Margins = Margins(), width_ratios=None, height_ratios=None, **kw):
    """A ``width`` x ``height`` inch figure of ``nrows`` x ``ncols`` panels, placed by
    ``margins`` (inches); ``axes`` always 2-D."""
    m = margins
    inner_w = width - m.left - m.right
    inner_h = height - m.top - m.bottom
    panel_w = (inner_w - m.wgap * (ncols - 1)) / ncols
    panel_h = (inner_h - m.hgap * (nrows - 1)) / nrows
    grid = {"left": m.left / width, "right": 1 - m.right / width,
            "bottom": m.bottom / height, "top": 1 - m.top / height,
            "wspace": m.wgap / panel_w if ncols > 1 else 0,
            "hspace": m.hgap / panel_h if nrows > 1 else 0}
    if width_ratios is not None:
        grid["width_ratios"] = width_ratios
    if height_ratios is not None:
        grid["height_ratios"] = height_ratios
    return plt.subplots(nrows, ncols, figsize=(width, height), squeeze=False,
                        gridspec_kw=grid, **kw)


def title(fig, text: str) -> None:
    """The figure's title, in the top margin."""
    fig.suptitle(text, y=1 - 0.12 / fig.get_figheight(), va="top")


def over(table) -> str:
    """"3 replications": how many replications a table's spread is over (for titles)."""
    return plural(int(table["n_replications"].max() or 0), "replication")


def level_colour(level: int) -> str:
    return LEVEL_COLOURS.get(level, "#333333")


def log_axis(ax, axis: str = "y") -> None:
    """A log scale labelled in plain numbers (0.001, 0.01, 0.1, not mathtext's powers)."""
    (ax.set_yscale if axis == "y" else ax.set_xscale)("log")
    target = ax.yaxis if axis == "y" else ax.xaxis
    target.set_major_locator(ticker.LogLocator(base=10, numticks=8))
    target.set_major_formatter(ticker.FuncFormatter(lambda v, _: f"{v:g}"))
    target.set_minor_locator(ticker.LogLocator(base=10, subs=(2, 5), numticks=8))

    def minor(v: float, _) -> str:  # 2 and 5 labelled too where the axis spans < 2 decades
        lo, hi = sorted(target.get_view_interval())
        return f"{v:g}" if lo > 0 and hi / lo < 100 else ""

    target.set_minor_formatter(ticker.FuncFormatter(minor))


def mark_stages(ax, meta: RunMeta, label: bool = True) -> None:
    """Dashed lines at the stage boundaries, the stage names along the top (call it after
    plotting the data, so that names of stages outside the panel's x range are left out)."""
    lo, hi = ax.get_xlim()
    for stage, start, end in meta.boundaries:
        if start > 0:
            ax.axvline(start - 0.5, color="#999999", lw=0.8, ls="--", zorder=0)
        if label and end > start and lo <= (start + end - 1) / 2 <= hi:
            ax.text((start + end - 1) / 2, 1.0, stage, transform=ax.get_xaxis_transform(),
                    ha="center", va="bottom", fontsize=SMALL, color="#555555")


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


def colorbar(fig, ax, image, label: str | None = None):
    """A colour bar 0.12 in to the right of ``ax``, 0.16 in wide, as tall as the panel: in
    the room the figure's margins leave (about 0.9 in with its labels)."""
    box = ax.get_position()
    width, height = fig.get_size_inches()
    cax = fig.add_axes((box.x1 + 0.12 / width, box.y0 + 0.1 * box.height, 0.16 / width,
                        0.8 * box.height))
    return fig.colorbar(image, cax=cax, label=label)


def nan_to_zero(values) -> np.ndarray:
    return np.nan_to_num(np.asarray(values, float), nan=0.0)


def spread_labels(ax, xs, ys, texts, fontsize: float = SMALL, colours=None) -> None:
    """Text labels at (x, y) data points, pushed apart where they would overlap, each joined
    to its point by a thin line when it had to move.

    A label's box is estimated from its length (the font's average advance), not measured:
    measuring every label's extent is what a layout engine costs.  The boxes are then
    separated by a few rounds of pairwise pushes, in display units."""
    xs, ys = np.asarray(xs, float), np.asarray(ys, float)
    if not len(xs):
        return
    ax.get_xlim(), ax.get_ylim()  # settle the autoscaled limits the transform uses
    to_px = ax.transData.transform
    points = to_px(np.column_stack([xs, ys]))
    px_per_pt = ax.figure.dpi / 72
    w = np.array([0.6 * fontsize * px_per_pt * len(t) for t in texts])
    h = np.full(len(texts), 1.25 * fontsize * px_per_pt)
    pos = points + np.column_stack([np.zeros(len(xs)), h * 0.8])  # just above each point
    box = ax.get_window_extent()  # every label stays inside its panel
    low = np.column_stack([box.x0 + w / 2 + 2, box.y0 + h / 2 + 2])
    high = np.column_stack([box.x1 - w / 2 - 2, box.y1 - h / 2 - 2])
    for _ in range(80):
        pos = np.clip(pos, low, high)
        moved = False
        for i in range(len(pos)):
            for j in range(i + 1, len(pos)):
                dx, dy = pos[j] - pos[i]
                ox = (w[i] + w[j]) / 2 - abs(dx)
                oy = (h[i] + h[j]) / 2 - abs(dy)
                if ox > 0 and oy > 0:  # overlap: push apart along the smaller overlap
                    moved = True
                    if oy <= ox:
                        step = (oy / 2 + 0.5) * (1 if dy >= 0 else -1)
                        pos[i, 1] -= step
                        pos[j, 1] += step
                    else:
                        step = (ox / 2 + 0.5) * (1 if dx >= 0 else -1)
                        pos[i, 0] -= step
                        pos[j, 0] += step
        if not moved:
            break
    inverse = ax.transData.inverted()
    placed = inverse.transform(pos)
    for k, text in enumerate(texts):
        colour = colours[k] if colours is not None else "black"
        far = np.hypot(*(pos[k] - points[k])) > 1.6 * h[k]
        ax.annotate(text, (xs[k], ys[k]), xytext=tuple(placed[k]), textcoords="data",
                    ha="center", va="center", fontsize=fontsize, color="black",
                    arrowprops={"arrowstyle": "-", "color": colour, "lw": 0.6,
                                "shrinkA": 0, "shrinkB": 2} if far else None)


# zlib level 3 instead of PIL's 6: somewhat larger files for about half the encoding
PNG = {"compress_level": 3}


def save(fig, path: Path) -> Path:
    fig.savefig(path, dpi=DPI, pil_kwargs=PNG)
    plt.close(fig)
    return path


# ``save`` as this module defines it: a process whose ``save`` was replaced (the tests' undrawn
# reports) keeps its figures to itself (analysis/parallel.py draws only with this one)
DRAWING_SAVE = save


def warm() -> None:
    """Draw a small figure with text, and throw it away: the renderer and the fonts are loaded
    before the first figure anyone waits for."""
    import io

    fig, ax = plt.subplots(figsize=(1, 1))
    ax.set_title("warm")
    ax.plot([0, 1])
    fig.savefig(io.BytesIO(), format="png", dpi=DPI)
    plt.close(fig)


def patch(colour: str, label: str):
    """A legend entry for bars whose drawn colours vary (pale, per level)."""
    from matplotlib.patches import Patch

    return Patch(color=colour, label=label)
