"""A hidden-unit study of a run in about 20 lines: docs/ANALYSIS.md walks through it.

    python examples/hidden_units.py RUN [--out FIG.png]

RUN is a run folder of `grounding run` (or one of its .mcap logs).  Prints each word's mean
hidden activation at test (per replication) and, for each composite word, how far its hidden
pattern lies from those of its defining words, against the other words; draws both into one
figure.  The figure is written whole or not at all, and never over an existing file.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import polars as pl  # noqa: E402

from grounding.analysis import scan_run  # noqa: E402
from grounding.analysis.source import open_run  # noqa: E402
from grounding.core.errors import GroundingError  # noqa: E402

H = [f"h{u}" for u in range(8)]


def study(run: str) -> tuple[pl.DataFrame, pl.DataFrame]:
    # 1. Per replication and word: the mean of each hidden unit over the word's test action.
    means = (scan_run(run).filter(pl.col("stage_name") == "TEST")
             .group_by("replication", "word_name")
             .agg(pl.col("hidden").arr.get(u).mean().alias(h) for u, h in enumerate(H))
             .sort("replication", "word_name")  # an Enum: in the lexicon's order
             .select("replication", pl.col("word_name").cast(pl.String).alias("word"), *H)
             .collect())
    # 2. Every pair of words' patterns within a replication (units are not comparable
    #    across replications: each network labels them its own way), and their distance.
    pairs = means.join(means, on="replication", suffix="_b").with_columns(
        distance=pl.sum_horizontal((pl.col(h) - pl.col(f"{h}_b")) ** 2 for h in H).sqrt())
    # 3. A composite word against each of its defining words, and against all other words.
    parts = pl.DataFrame([(w.name, p) for w in open_run(run).meta.composite for p in w.parts],
                         schema=["word", "word_b"], orient="row")
    defining = pairs.join(parts, on=["word", "word_b"]).select(
        "replication", "word", "distance", against="word_b")
    others = (pairs.join(parts, on=["word", "word_b"], how="anti")
              .join(parts.select("word").unique(), on="word")
              .filter(pl.col("word") != pl.col("word_b"))
              .group_by("replication", "word").agg(pl.col("distance").mean())
              .with_columns(against=pl.lit("other words")))
    distances = (pl.concat([defining, others.select(defining.columns)])
                 .group_by("word", "against", maintain_order=True)
                 .agg(mean=pl.col("distance").mean(), sd=pl.col("distance").std())
                 .sort("word", "against"))
    return means, distances


def plot(means: pl.DataFrame, distances: pl.DataFrame, out: Path) -> None:
    """Left: replication 0's pattern of each word; right: the distances, mean ± sd."""
    first = means.filter(pl.col("replication") == means["replication"].min())
    fig, (left, right) = plt.subplots(1, 2, figsize=(13, 0.32 * first.height + 2.2),
                                      width_ratios=(1, 1.3))
    image = left.imshow(first.select(H).to_numpy(), cmap="RdBu_r", vmin=-1, vmax=1,
                        aspect="auto")
    left.set(yticks=range(first.height), yticklabels=first["word"], xticks=range(len(H)),
             xticklabels=H)
    left.set_title(f"mean hidden activation at test, replication {first[0, 0]}", fontsize=10)
    fig.colorbar(image, ax=left, shrink=0.8)
    labels = [f"{w} vs {a}" for w, a in distances.select("word", "against").iter_rows()]
    colours = ["grey" if a == "other words" else "tab:blue" for a in distances["against"]]
    right.barh(labels, distances["mean"], xerr=distances["sd"].fill_null(0), color=colours)
    right.invert_yaxis()
    n = means["replication"].n_unique()
    over = f"{n} replication{'s' if n != 1 else ''}"
    right.set_xlabel(f"distance between hidden patterns (mean ± sd over {over})")
    right.set_title("a composite word against its defining words (blue)\nand against the "
                    "other words (grey)", fontsize=10)
    fig.tight_layout()
    _save(fig, out)


def _save(fig, out: Path) -> None:
    """Write to a temporary file beside ``out``, then link it into place: whole or absent,
    and an existing file is never replaced (``os.link`` fails if the name exists)."""
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    with open(tmp, "xb") as f:
        try:
            fig.savefig(f, dpi=110, format="png")
            f.close()
            os.link(tmp, out)
        finally:
            os.unlink(tmp)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", help="a run folder (or one .mcap log)")
    ap.add_argument("--out", type=Path, default=Path("hidden_units.png"),
                    help="the figure to write (default: hidden_units.png); never overwritten")
    args = ap.parse_args(argv)
    if args.out.exists():
        print(f"error: {args.out} exists; choose another --out (a file is never overwritten)",
              file=sys.stderr)
        return 2
    try:
        means, distances = study(args.run)
        with pl.Config(tbl_rows=-1, tbl_cols=-1, float_precision=3, tbl_hide_dataframe_shape=True):
            print(means.filter(pl.col("replication") == means["replication"].min()))
            print(distances)
        plot(means, distances, args.out)
    except GroundingError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except FileExistsError:
        print(f"error: {args.out} appeared meanwhile; it was left alone", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"error: cannot write {args.out}: {e.strerror}", file=sys.stderr)
        return 2
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
