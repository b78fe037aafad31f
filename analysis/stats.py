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
    """``<v>_mean``, ``<v>_sd``, ``<v>_min``, ``<v>_max`` and ``n_replications`` per ``by`` key,
    from a frame with one row per key and replication."""
    aggs: list[pl.Expr] = []
    for v in values:
        x = pl.col(v).cast(pl.Float64)
        aggs += [x.mean().alias(f"{v}_mean"), x.std(ddof=1).alias(f"{v}_sd"),
                 x.min().alias(f"{v}_min"), x.max().alias(f"{v}_max")]
    aggs.append(pl.col(REP).n_unique().cast(pl.Int32).alias("n_replications"))
    # each key's rows in replication order: a sum's last bits depend on the order of its terms,
    # and ``per_rep`` often comes from a group_by, whose rows come in any order
    return per_rep.sort([*by, REP]).group_by(list(by)).agg(aggs).sort(list(by))


def fmt(mean: float | None, sd: float | None, digits: int = 3, style: str = "auto") -> str:
    """``0.081 ± 0.012`` (or just the mean when there is no spread).  ``style``: "f" fixed
    decimals, "g" significant digits (ratios spanning decades), "auto" fixed unless the
    value is below 0.01, then 2 significant digits (0.0042 ± 0.0011, not 0.004 ± 0.001)."""
    if mean is None or mean != mean:
        return "–"
    one = (lambda x: num(x, digits)) if style == "auto" else (lambda x: f"{x:.{digits}{style}}")
    if sd is None or sd != sd:
        return one(mean)
    return f"{one(mean)} ± {one(sd)}"


def num(x: float | None, digits: int = 3) -> str:
    """A value such as an error in rad: ``digits`` decimals, or 2 significant digits below
    0.01 (0.0042, not 0.004)."""
    if x is None or x != x:
        return "–"
    return f"{x:.{digits}f}" if abs(x) >= 0.01 or x == 0 else f"{x:.2g}"


def plural(n: int, word: str) -> str:
    return f"{n} {word}{'' if n == 1 else 's'}"
