"""Checkpoints: the imitator as it stood at the end of a stage, restorable bit for bit.

A checkpoint holds everything needed to go on from it without the run folder: the weights
(float64, exactly as trained), the lexicon (with any words taught since), the config and the
replication's random-generator state.  ``step`` (the global control step the network had
reached, so a later session's log goes on counting from there) and ``taught`` (the words it has
been taught, which may be fewer than its lexicon holds) are left unset by the runner's stage-end
checkpoints, where they follow from the curriculum; `grounding talk`'s ``:save`` sets them.
"""

from __future__ import annotations

import io
import json
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from grounding.config.experiment import config_from_toml
from grounding.core import files, inputs
from grounding.core.body import OUTPUT_NAMES
from grounding.core.errors import GroundingError
from grounding.core.names import STAGES
from grounding.core.shapes import shape_error

from .lexicon import Lexicon
from .network import Network, Weights


class CheckpointError(GroundingError):
    """A file that is not a checkpoint this version reads, or one that does not fit."""


FIELDS = ("w_in", "b_hidden", "w_out", "b_out", "mask", "lexicon", "config", "meta")
RECURRENT_FIELDS = ("w_context", "w_proprio")  # a recurrent network's, both or neither
META = {"rng_state": dict, "stage": str, "replication": int, "replication_seed": int,
        "step?": (int, type(None)), "taught?": ([str], type(None)), "run_id?": str}
TALK_STAGE = "TALK"  # the stage a checkpoint written by `grounding talk`'s `:save` is taken at
MAX_HIDDEN = 4096  # the most hidden units a checkpoint may hold (NetworkConfig's bound)
# What the values of a checkpoint's meta must lie in: the log's and the scans' column types
# (replication: Int16; step: the /step record's uint32)
META_RANGES = {"replication": (0, 2**15 - 1), "replication_seed": (0, 2**128 - 1),
               "step": (0, 2**32 - 1)}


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
    run_id: str = ""  # the run folder's identity (its manifest's run_id); "" if unknown

    def save(self, path: str | Path) -> Path:
        """Write the checkpoint at ``path``, which must not exist and whose folder must:
        whole or absent, never over another file (grounding.core.files; a WriteError names
        the path)."""
        path = Path(path)
        w = self.network.weights()
        recurrent = dict(w_context=w.w_context, w_proprio=w.w_proprio) if w.recurrent else {}
        arrays = dict(w_in=w.w_in, b_hidden=w.b_hidden, w_out=w.w_out, b_out=w.b_out,
                      mask=w.mask, **recurrent, lexicon=np.array(self.lexicon.to_toml()),
                      config=np.array(self.config_toml),
                      meta=np.array(json.dumps({"rng_state": self.rng_state,
                                                "stage": self.stage,
                                                "replication": self.replication,
                                                "replication_seed": self.replication_seed,
                                                "step": self.step,
                                                "taught": self.taught,
                                                "run_id": self.run_id})))
        return files.write_with(path, lambda f: np.savez(f, **arrays))

    @classmethod
    def load(cls, path: str | Path) -> Checkpoint:
        """A checkpoint written by ``save``; CheckpointError (one line naming the file) for
        anything else: a missing file or one that is not a regular file, a file that is not a
        zip archive, a damaged archive, one without a checkpoint's arrays, or arrays, meta or
        texts of the wrong type, shape or range (every field is checked before it is used)."""
        try:
            data = inputs.read_bytes(path, "checkpoint", MAX_CHECKPOINT_BYTES)
        except inputs.InputError as e:
            raise CheckpointError(str(e)) from None
        try:
            z = np.load(io.BytesIO(data), allow_pickle=False)
            if not isinstance(z, np.lib.npyio.NpzFile):
                raise CheckpointError(f"{path} is not a grounding checkpoint (a bare numpy "
                                      "array, not an .npz archive)")
            with z:
                missing = [k for k in FIELDS if k not in z.files]
                if missing:
                    raise CheckpointError(f"{path} is not a grounding checkpoint (no "
                                          f"{', '.join(missing)} in the archive)")
                arrays = {k: z[k] for k in FIELDS + RECURRENT_FIELDS if k in z.files}
        except OSError as e:
            raise CheckpointError(f"cannot read checkpoint {path}: {files.why(e)}") from None
        except (zipfile.BadZipFile, zlib.error, EOFError) as e:
            raise CheckpointError(f"{path}: damaged checkpoint ({e})") from None
        except (ValueError, MemoryError):  # numpy on a file that is neither .npy nor .npz
            raise CheckpointError(f"{path} is not a grounding checkpoint (not an .npz "
                                  "archive)") from None
        return _checked(path, arrays)

    def rng(self) -> np.random.Generator:
        g = np.random.default_rng()
        g.bit_generator.state = self.rng_state
        return g


MAX_CHECKPOINT_BYTES = 256 << 20  # far above any network this project builds


def _text(path, arrays: dict, name: str) -> str:
    a = arrays[name]
    if a.dtype.kind != "U" or a.ndim != 0:
        raise CheckpointError(f"{path} is not a grounding checkpoint: its {name} is not a "
                              f"text (dtype {a.dtype}, shape {a.shape})")
    return str(a)


def _weights(path, arrays: dict) -> Weights:
    """The five arrays (seven, a recurrent network's), checked: floating point, finite, of one
    network's shapes, the mask 0 or 1 and every masked weight exactly 0 (as the network keeps
    them)."""
    recurrent = [k for k in RECURRENT_FIELDS if k in arrays]
    if recurrent and len(recurrent) != len(RECURRENT_FIELDS):
        raise CheckpointError(f"{path}: damaged checkpoint: a recurrent network's "
                              f"{' and '.join(RECURRENT_FIELDS)} come together, it has "
                              f"{recurrent[0]} alone")
    for name in (*FIELDS[:5], *recurrent):
        a = arrays[name]
        if a.dtype.kind != "f" or not np.isfinite(a).all():
            raise CheckpointError(f"{path}: damaged checkpoint: {name} is not finite floating "
                                  f"point (dtype {a.dtype})")
    w_in, b_h, w_out, b_o, mask = (arrays[k] for k in FIELDS[:5])
    if w_in.ndim != 2 or not (1 <= w_in.shape[0] <= MAX_HIDDEN and 1 <= w_in.shape[1] <= 256):
        raise CheckpointError(f"{path}: damaged checkpoint: w_in has shape {w_in.shape}, not "
                              f"(hidden units up to {MAX_HIDDEN}, input units up to 256)")
    hidden = w_in.shape[0]
    want = {"b_hidden": (hidden,), "w_out": (len(OUTPUT_NAMES), hidden),
            "b_out": (len(OUTPUT_NAMES),), "mask": (len(OUTPUT_NAMES), hidden)}
    if recurrent:
        want["w_context"] = (hidden, hidden)
        want["w_proprio"] = (hidden, arrays["w_proprio"].shape[-1])
        if want["w_proprio"][1] not in (0, len(OUTPUT_NAMES)):
            want["w_proprio"] = (hidden, len(OUTPUT_NAMES))
    for name, shape in want.items():
        if arrays[name].shape != shape:
            raise CheckpointError(f"{path}: damaged checkpoint: {name} has shape "
                                  f"{arrays[name].shape}, expected {shape}")
    if not np.isin(mask, (0.0, 1.0)).all() or (w_out[mask == 0] != 0).any():
        raise CheckpointError(f"{path}: damaged checkpoint: its connection mask is not 0/1, "
                              "or a weight it masks out is not 0")
    return Weights(w_in, b_h, w_out, b_o, mask, *(arrays[k] for k in recurrent))


def _meta(path, text: str) -> dict:
    try:
        meta = json.loads(text)
    except ValueError:
        raise CheckpointError(f"{path} is not a grounding checkpoint: its meta is not "
                              "JSON") from None
    wrong = shape_error(meta, META)
    if wrong is not None:
        raise CheckpointError(f"{path} is not a grounding checkpoint: its meta {wrong}")
    for key, (low, high) in META_RANGES.items():
        value = meta.get(key)
        if value is not None and not low <= value <= high:
            raise CheckpointError(f"{path}: damaged checkpoint: its {key} {value} is not in "
                                  f"[{low}, {high}]")
    if meta["stage"] not in (*STAGES, TALK_STAGE):
        raise CheckpointError(f"{path}: damaged checkpoint: unknown stage {meta['stage']!r}")
    try:
        np.random.default_rng().bit_generator.state = meta["rng_state"]
    except (ValueError, TypeError, KeyError, OverflowError) as e:
        raise CheckpointError(f"{path}: damaged checkpoint: its generator state is not one "
                              f"numpy can restore ({type(e).__name__}: {e})") from None
    return meta


def _checked(path, arrays: dict) -> Checkpoint:
    weights = _weights(path, arrays)
    meta = _meta(path, _text(path, arrays, "meta"))
    config = _text(path, arrays, "config")
    try:
        lexicon = Lexicon.from_toml(_text(path, arrays, "lexicon"))
        config_from_toml(config)
    except GroundingError as e:
        if isinstance(e, CheckpointError):
            raise
        raise CheckpointError(f"{path}: damaged checkpoint: {e}") from None
    if lexicon.input_units != weights.w_in.shape[1]:
        raise CheckpointError(f"{path}: damaged checkpoint: the network has "
                              f"{weights.w_in.shape[1]} input units but its lexicon "
                              f"{lexicon.input_units}")
    unknown = [w for w in meta.get("taught") or [] if w not in lexicon.words]
    if unknown:
        raise CheckpointError(f"{path}: damaged checkpoint: it says it was taught "
                              f"{', '.join(unknown)}, which its lexicon does not hold")
    return Checkpoint(Network(weights), lexicon, config, meta["rng_state"], meta["stage"],
                      meta["replication"], meta["replication_seed"], meta.get("step"),
                      meta.get("taught"), meta.get("run_id", ""))
