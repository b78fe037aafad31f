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
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from grounding.core import files
from grounding.core.errors import GroundingError
from grounding.core.shapes import shape_error

from .lexicon import Lexicon
from .network import Network, Weights


class CheckpointError(GroundingError):
    """A file that is not a checkpoint this version reads, or one that does not fit."""


FIELDS = ("w_in", "b_hidden", "w_out", "b_out", "mask", "lexicon", "config", "meta")
META = {"rng_state": dict, "stage": str, "replication": int, "replication_seed": int,
        "step?": (int, type(None)), "taught?": ([str], type(None))}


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
        """Write the checkpoint at ``path``, which must not exist: whole or absent, never over
        another file (grounding.core.files; a WriteError names the path)."""
        path = files.make_parents(Path(path))
        w = self.network.weights()
        arrays = dict(w_in=w.w_in, b_hidden=w.b_hidden, w_out=w.w_out, b_out=w.b_out,
                      mask=w.mask, lexicon=np.array(self.lexicon.to_toml()),
                      config=np.array(self.config_toml),
                      meta=np.array(json.dumps({"rng_state": self.rng_state,
                                                "stage": self.stage,
                                                "replication": self.replication,
                                                "replication_seed": self.replication_seed,
                                                "step": self.step,
                                                "taught": self.taught})))
        return files.write_with(path, lambda f: np.savez(f, **arrays))

    @classmethod
    def load(cls, path: str | Path) -> Checkpoint:
        """A checkpoint written by ``save``; CheckpointError (one line naming the file) for
        anything else: a missing file, a file that is not a zip archive, a damaged archive,
        one without a checkpoint's arrays."""
        try:
            z = np.load(path, allow_pickle=False)
            if not isinstance(z, np.lib.npyio.NpzFile):
                raise CheckpointError(f"{path} is not a grounding checkpoint (a bare numpy "
                                      "array, not an .npz archive)")
            with z:
                missing = [k for k in FIELDS if k not in z.files]
                if missing:
                    raise CheckpointError(f"{path} is not a grounding checkpoint (no "
                                          f"{', '.join(missing)} in the archive)")
                weights = Weights(z["w_in"], z["b_hidden"], z["w_out"], z["b_out"], z["mask"])
                lexicon = Lexicon.from_toml(str(z["lexicon"]))
                config = str(z["config"])
                meta_text = str(z["meta"])
        except OSError as e:
            raise CheckpointError(f"cannot read checkpoint {path}: {files.why(e)}") from None
        except (zipfile.BadZipFile, zlib.error, EOFError) as e:
            raise CheckpointError(f"{path}: damaged checkpoint ({e})") from None
        except ValueError:  # numpy on a file that is neither .npy nor .npz, and the like
            raise CheckpointError(f"{path} is not a grounding checkpoint (not an .npz "
                                  "archive)") from None
        try:
            meta = json.loads(meta_text)
        except ValueError:
            raise CheckpointError(f"{path} is not a grounding checkpoint: its meta is not "
                                  "JSON") from None
        wrong = shape_error(meta, META)
        if wrong is not None:
            raise CheckpointError(f"{path} is not a grounding checkpoint: its meta {wrong}")
        return cls(Network(weights), lexicon, config, meta["rng_state"], meta["stage"],
                   meta["replication"], meta["replication_seed"], meta.get("step"),
                   meta.get("taught"))

    def rng(self) -> np.random.Generator:
        g = np.random.default_rng()
        g.bit_generator.state = self.rng_state
        return g
