"""Checkpoints: the imitator as it stood at the end of a stage, restorable bit for bit.

A checkpoint holds everything needed to go on from it without the run folder: the weights
(float64, exactly as trained), the lexicon (with any words taught since), the config and the
replication's random-generator state.  ``step`` (the global control step the network had
reached, so a later session's log goes on counting from there) and ``taught`` (the words it has
been taught, which may be fewer than its lexicon holds) are left unset by the runner's stage-end
checkpoints, where they follow from the curriculum; `grounding talk`'s ``:save`` sets them.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from grounding.core.errors import GroundingError

from .lexicon import Lexicon
from .network import Network, Weights


class CheckpointError(GroundingError):
    """A file that is not a checkpoint this version reads, or one that does not fit."""


@dataclass
class Checkpoint:
    network: Network
    lexicon: Lexicon
    config_toml: str
    rng_state: dict
    stage: str
    replication: int
    replication_seed: int
    step: int | None = None
    taught: list[str] | None = None

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        w = self.network.weights()
        tmp = path.with_name(path.name + ".tmp")
        with open(tmp, "wb") as f:
            np.savez(f, w_in=w.w_in, b_hidden=w.b_hidden, w_out=w.w_out, b_out=w.b_out,
                     mask=w.mask, lexicon=np.array(self.lexicon.to_toml()),
                     config=np.array(self.config_toml),
                     meta=np.array(json.dumps({"rng_state": self.rng_state,
                                               "stage": self.stage,
                                               "replication": self.replication,
                                               "replication_seed": self.replication_seed,
                                               "step": self.step,
                                               "taught": self.taught})))
        tmp.replace(path)  # a checkpoint is either whole or absent
        return path

    @classmethod
    def load(cls, path: str | Path) -> Checkpoint:
        try:
            with np.load(path, allow_pickle=False) as z:
                weights = Weights(z["w_in"], z["b_hidden"], z["w_out"], z["b_out"], z["mask"])
                lexicon = Lexicon.from_toml(str(z["lexicon"]))
                config = str(z["config"])
                meta = json.loads(str(z["meta"]))
        except (OSError, KeyError, ValueError) as e:
            raise CheckpointError(f"{path} is not a grounding checkpoint: {e}") from None
        return cls(Network(weights), lexicon, config, meta["rng_state"], meta["stage"],
                   meta["replication"], meta["replication_seed"], meta.get("step"),
                   meta.get("taught"))

    def rng(self) -> np.random.Generator:
        g = np.random.default_rng()
        g.bit_generator.state = self.rng_state
        return g
