"""Where Fig. 3's two cycles leave a composite word's outputs between its defining words'.

For each composite word W = A + B (A the first defining word, B the second, whose cycle runs
last) and each replication, the test checkpoint's recalled outputs are fitted as

    o_W = (1 - lam) * o_A + lam * o_B

by least squares over the outputs on which A and B disagree (|o_B - o_A| > ``--min-gap``):
lam = 0 is W's outputs all A's, 1 all B's, 0.5 the even compromise.  Under
``cycle_teaches = "all"`` every output is pulled toward both words' values; under "driven" a
composite should copy each output from its driver, so the fit is printed per output too
(``--outputs``: per output, the share of B, over the words and replications where A and B
disagree on it).  docs/REPRODUCTION.md quotes it.

    python studies/transfer_split.py runs/torque-seq-all
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from grounding.core.body import OUTPUT_NAMES
from grounding.learner.checkpoint import Checkpoint


def recalls(checkpoint: Checkpoint, word: str) -> tuple[np.ndarray, ...]:
    """The recalled outputs of ``word`` and of its defining words, from a checkpoint."""
    lexicon, net = checkpoint.lexicon, checkpoint.network
    parts = lexicon.words[word].parts
    return tuple(np.array(net.forward(lexicon.words[w].unit)[1]) for w in (word, *parts))


def share(c: np.ndarray, a: np.ndarray, b: np.ndarray, min_gap: float) -> float:
    """The least-squares lam of c = (1 - lam) a + lam b over the outputs where a and b differ
    by more than ``min_gap`` (NaN if they differ nowhere)."""
    gap = b - a
    use = np.abs(gap) > min_gap
    if not use.any():
        return float("nan")
    return float(((c - a)[use] * gap[use]).sum() / (gap[use] ** 2).sum())


def split(run: Path, min_gap: float) -> dict[str, list[float]]:
    """Per composite word, lam per replication (NaN if A and B agree on every output)."""
    out: dict[str, list[float]] = {}
    for path in sorted((run / "checkpoints").glob("rep-*-TEST.npz")):
        checkpoint = Checkpoint.load(path)
        for name, word in checkpoint.lexicon.words.items():
            if len(word.parts) == 2:
                out.setdefault(name, []).append(share(*recalls(checkpoint, name), min_gap))
    return out


def per_output(run: Path, min_gap: float) -> list[list[float]]:
    """Per output, the share of B, (o_W - o_A) / (o_B - o_A), wherever A and B disagree."""
    shares: list[list[float]] = [[] for _ in OUTPUT_NAMES]
    for path in sorted((run / "checkpoints").glob("rep-*-TEST.npz")):
        checkpoint = Checkpoint.load(path)
        for name, word in checkpoint.lexicon.words.items():
            if len(word.parts) != 2:
                continue
            c, a, b = recalls(checkpoint, name)
            for i in np.flatnonzero(np.abs(b - a) > min_gap):
                shares[i].append(float((c[i] - a[i]) / (b[i] - a[i])))
    return shares


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a run folder with test checkpoints")
    parser.add_argument("--min-gap", type=float, default=0.05,
                        help="outputs on which the defining words differ by more than this")
    parser.add_argument("--outputs", action="store_true", help="the share of B per output")
    args = parser.parse_args(argv)
    if args.outputs:
        print("| output | share of the second defining word: mean ± sd (n) |")
        print("|---|---|")
        for name, values in zip(OUTPUT_NAMES, per_output(args.run, args.min_gap), strict=True):
            v = np.array(values)
            cell = f"{v.mean():.2f} ± {v.std():.2f} ({v.size})" if v.size else "—"
            print(f"| {name} | {cell} |")
        return 0
    print("| word | lam: mean ± sd over replications | range |")
    print("|---|---|---|")
    for word, values in split(args.run, args.min_gap).items():
        v = np.array(values)
        v = v[np.isfinite(v)]
        print(f"| {word} | {v.mean():.2f} ± {v.std():.2f} | {v.min():.2f}–{v.max():.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
