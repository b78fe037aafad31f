"""How the analysis hands its tables to a file: as bytes, which the caller writes.

polars writing a parquet file itself turns the OS's "No space left on device" into a
``ComputeError`` that names no file; encoded to bytes first, the write is an ordinary one, so
a full disk is an OSError (a WriteError through grounding.core.files) that names the path.
"""

from __future__ import annotations

import io

import polars as pl


def parquet_bytes(frame: pl.DataFrame) -> bytes:
    buf = io.BytesIO()
    frame.write_parquet(buf)
    return buf.getvalue()


def png_bytes(fig) -> bytes:
    """A matplotlib figure as PNG bytes (closed after), for a file written whole by
    grounding.core.files."""
    from . import plots

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=plots.DPI, pil_kwargs=plots.PNG)
    plots.plt.close(fig)
    return buf.getvalue()
