"""What a log says about itself: the run's config, its lexicon and what follows from them.

Analysis never imports the learner (a log is read without re-running anything), so
the few facts it needs from the learner's world are read back from the metadata records every
log carries: ``config`` (the resolved experiment TOML), ``lexicon`` (the pidgin-English
descriptions), ``schema`` (input unit -> word) and ``body`` (what the outputs drive: the
module names).  A word's level follows from its
description exactly as the lexicon defines it: 1 + the highest level among its defining words.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from typing import Any

import polars as pl

from grounding.core.body import OutputMap
from grounding.core.names import SEQUENCE, STAGES, TRAINING_STAGES, Word, level_name, segments
from grounding.core.shapes import shape_error
from grounding.logging import schema
from grounding.logging.log_names import schema_words

from .errors import AnalysisError


def level_names(levels: pl.Expr) -> pl.Expr:
    """A level code column as names (BG, HG1, HG2, HG3...)."""
    return levels.replace_strict({i: level_name(i) for i in range(16)}, return_dtype=pl.String,
                                 default=None)


@dataclass(frozen=True)
class RunMeta:
    """The facts of one run that every study needs, read from a log's metadata."""

    config: dict[str, Any]
    config_toml: str
    lexicon_toml: str
    words: tuple[Word, ...]  # in input-unit order
    epochs: dict[str, int]  # BG HG1 HG2 TEST -> epochs in the stage
    steps_per_action: int
    transfer: str
    architecture: str
    module_size: int
    n_hidden: int
    success_tolerance: float
    run: dict[str, str]
    outputs: OutputMap  # the log's map of outputs to joints, and of output pairs to names
    # a `grounding talk` session's log (it carries a "talk" record, talk/log.py): no
    # curriculum, and its tests are the words the operator asked for, not every word
    session: bool = False

    @property
    def offsets(self) -> dict[int, int]:
        """Stage code -> global epoch of the stage's first epoch (BG 0, HG1 50, ... TEST 300)."""
        out, start = {}, 0
        for code, stage in enumerate(STAGES):
            out[code] = start
            start += self.epochs[stage]
        return out

    @property
    def boundaries(self) -> list[tuple[str, int, int]]:
        """(stage, first global epoch, one past its last) for the training stages."""
        off = self.offsets
        return [(s, off[i], off[i] + self.epochs[s]) for i, s in enumerate(TRAINING_STAGES)]

    @property
    def training_epochs(self) -> int:
        return sum(self.epochs[s] for s in TRAINING_STAGES)

    @property
    def modules(self) -> list[tuple[str, list[int]]]:
        """(name, hidden units) per module; hidden pair i drives output pair i."""
        n = self.n_hidden // self.module_size
        pairs = self.outputs.pairs
        names = pairs if n == len(pairs) else [f"module {i}" for i in range(n)]
        size = self.module_size
        return [(names[i], list(range(i * size, (i + 1) * size))) for i in range(n)]

    def word(self, name: str) -> Word:
        return next(w for w in self.words if w.name == name)

    @property
    def by_unit(self) -> dict[int, Word]:
        return {w.unit: w for w in self.words}

    @property
    def composite(self) -> list[Word]:
        return [w for w in self.words if w.parts]

    @property
    def action_steps(self) -> dict[int, int]:
        """Input unit -> how many steps its word's action lasts (a sequence's are more)."""
        by_name = {w.name: w for w in self.words}
        return {w.unit: self.steps_per_action * segments(w, by_name) for w in self.words}


def _toml(metadata: dict[str, dict[str, str]], record: str, where: str) -> tuple[str, dict]:
    text = metadata.get(record, {}).get("toml")
    if text is None:
        raise AnalysisError(f"{where}: the log has no {record!r} metadata record (not written "
                            "by `grounding run`?), so its words and stages cannot be read")
    try:
        return text, tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise AnalysisError(f"{where}: the log's {record!r} metadata is not TOML: {e}") from None


def parse_lexicon(data: dict[str, Any], where: str
                  ) -> dict[str, tuple[int, tuple[str, ...], bool]]:
    """Word -> (level, defining words, a sequence?), from the lexicon TOML (``basic``,
    ``descriptions``).

    A description is ``NEW [is] KNOWN [and] KNOWN``, or ``NEW [is] KNOWN [then] KNOWN`` for a
    sequence; filler words (bracketed or not) are dropped as the paper's parser does (note 2).
    """
    wrong = shape_error(data, LEXICON_SHAPE)
    if wrong is not None:
        raise AnalysisError(f"{where}: the log's lexicon metadata is damaged: {wrong}")
    fillers = {f.lower() for f in data.get("filler_words", ["is", "and"])}
    words: dict[str, tuple[int, tuple[str, ...], bool]] = {
        b.upper(): (0, (), False) for b in data.get("basic", [])}
    for text in data.get("descriptions", []):
        tokens = [t.strip("[]") for t in text.replace("[", " [").replace("]", "] ").split()]
        content = [t.upper() for t in tokens if t and t.lower() not in (*fillers, SEQUENCE)]
        if len(content) != 3 or any(p not in words for p in content[1:]):
            raise AnalysisError(f"{where}: the log's lexicon has a description it cannot "
                                f"read: {text!r}")
        new, *parts = content
        words[new] = (1 + max(words[p][0] for p in parts), tuple(parts),
                      SEQUENCE in (t.lower() for t in tokens))
    return words


LEXICON_SHAPE = {"basic?": [str], "descriptions?": [str], "filler_words?": [str]}
# what the analysis reads of a log's config: its type and range (the config's own bounds,
# config/experiment.py)
_CONFIG_VALUES = {"curriculum.bg_epochs": (int, 0, 2**16 - 1),
                  "curriculum.hg1_epochs": (int, 0, 2**16 - 1),
                  "curriculum.hg2_epochs": (int, 0, 2**16 - 1),
                  "curriculum.steps_per_action": (int, 1, 2**16 - 1),
                  "curriculum.transfer": (str, None, None),
                  "network.architecture": (str, None, None),
                  "network.module_size": (int, 1, 4096),
                  "scoring.success_tolerance": (float, 0, math.inf)}


def _get(config: dict, key: str, where: str) -> Any:
    """A value of the log's config, of the type and in the range ``_CONFIG_VALUES`` says."""
    node: Any = config
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            raise AnalysisError(f"{where}: the log's config has no {key}")
        node = node[part]
    typ, low, high = _CONFIG_VALUES[key]
    wrong = shape_error(node, typ, key)
    if wrong is None and typ is not str and not (low <= node <= high):
        wrong = f"{key} must be in [{low}, {high}], got {node!r}"
    if wrong is not None:
        raise AnalysisError(f"{where}: the log's config metadata is damaged: {wrong}")
    return node


def run_meta(metadata: dict[str, dict[str, str]], where: str) -> RunMeta:
    """RunMeta from one log's metadata records (``where`` names the log in error messages)."""
    try:
        units = schema_words(metadata.get("schema", {}))
    except ValueError as e:
        raise AnalysisError(f"{where}: damaged log: its 'schema' metadata {e}") from None
    config_toml, config = _toml(metadata, "config", where)
    lexicon_toml, lexicon = _toml(metadata, "lexicon", where)
    levels = parse_lexicon(lexicon, where)
    missing = [w for w in units if w and w not in levels]
    if missing:
        raise AnalysisError(f"{where}: words {', '.join(missing)} of the log are not in its "
                            "lexicon")
    # units with no name are free (kept for words taught later)
    words = tuple(Word(w, i, *levels[w]) for i, w in enumerate(units) if w)
    cur = "curriculum."
    epochs = {s: int(_get(config, f"{cur}{s.lower()}_epochs", where)) for s in TRAINING_STAGES}
    epochs["TEST"] = 1
    return RunMeta(
        config=config,
        config_toml=config_toml,
        lexicon_toml=lexicon_toml,
        words=words,
        epochs=epochs,
        steps_per_action=int(_get(config, f"{cur}steps_per_action", where)),
        transfer=str(_get(config, f"{cur}transfer", where)),
        architecture=str(_get(config, "network.architecture", where)),
        module_size=int(_get(config, "network.module_size", where)),
        n_hidden=schema.N_HIDDEN,
        success_tolerance=float(_get(config, "scoring.success_tolerance", where)),
        run=dict(metadata.get("run", {})),
        outputs=OutputMap.from_metadata(metadata),
        session="talk" in metadata,
    )
