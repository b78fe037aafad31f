"""Spread over replications: the one aggregation every table and plot of the report ends with.

Each study first reduces a replication to one value per key (per epoch, per word, per level...),
because replications are the independent samples (section 3: ten networks with different
initial weights); only then are they averaged.  ``sd`` is the sample standard deviation
(ddof = 1), null for a single replication.
"""

from __future__ import annotations

from collections.abc import Sequence

import polars as pl

REP = "replication"


def spread(per_rep: pl.DataFrame, by: Sequence[str], values: Sequence[str]) -> pl.DataFrame:
    """``<v>_mean``, ``<v>_sd`` and ``n_replications`` per ``by`` key, from a frame with one row
    per key and replication."""
    aggs: list[pl.Expr] = []
    for v in values:
        aggs += [pl.col(v).cast(pl.Float64).mean().alias(f"{v}_mean"),
                 pl.col(v).cast(pl.Float64).std(ddof=1).alias(f"{v}_sd")]
    aggs.append(pl.col(REP).n_unique().cast(pl.Int32).alias("n_replications"))
    return per_rep.group_by(list(by)).agg(aggs).sort(list(by))


def fmt(mean: float | None, sd: float | None, digits: int = 3, style: str = "f") -> str:
    """``0.081 ± 0.012`` (or just the mean when there is no spread).  ``style="g"`` for
    quantities spanning decades (ratios): ``2.3e-05 ± 1e-05``."""
    if mean is None or mean != mean:
        return "–"
    if sd is None or sd != sd:
        return f"{mean:.{digits}{style}}"
    return f"{mean:.{digits}{style}} ± {sd:.{digits}{style}}"
