"""Opening what the user points at: a run folder (manifest + one log per replication) or a log.

Everything that can be wrong with the input is found here, before any log is decoded: a path
that does not exist, a folder that is not a run, a file that is not MCAP, a log of another
schema version or without the metadata the analysis needs.  Each is one line of error (an
AnalysisError, or the run folder's or the log's own).  That check is cheap because the writer
puts every metadata record in the data section before the first chunk (logging/container.py,
for crash safety), so ``log_head`` reads a few kilobytes of each file instead of
decompressing it.

A killed run is not an error: a missing log, an unfinished log or a manifest that says
"interrupted" each add a note that the report shows.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Iterable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

from grounding.core import runfolder
from grounding.core.runfolder import MANIFEST
from grounding.logging import schema
from grounding.logging.errors import IncompleteLogWarning
from grounding.logging.integrity import Head, log_head
from grounding.logging.log_names import schema_words
from grounding.logging.reader import LogData, read_log

from .errors import AnalysisError
from .meta import RunMeta, run_meta


@dataclass(frozen=True)
class LogRef:
    replication: int
    path: Path


@dataclass
class Run:
    """A run to analyse: its logs (one per replication), its metadata and what is odd about it."""

    path: Path
    is_folder: bool
    logs: list[LogRef]
    meta: RunMeta
    manifest: dict | None = None
    summary: dict | None = None
    notes: list[str] = field(default_factory=list)
    verify: bool = True  # check the logs' CRCs as they are read (grounding.logging.reader)

    @property
    def name(self) -> str:
        return self.path.name

    @property
    def status(self) -> str:
        return str((self.manifest or {}).get("status", "unknown"))

    def read(self, ref: LogRef, fields: Iterable[str] | None = None) -> LogData:
        """Decode one replication's log (``fields``: only these /step fields, as
        ``read_log``); an unfinished file is not warned about (``LogData`` says so, and
        ``unfinished_note`` words it for the report)."""
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", IncompleteLogWarning)
            log = read_log(ref.path, verify=self.verify, fields=fields)
        for w in caught:
            if not issubclass(w.category, IncompleteLogWarning):
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        return log


def unfinished_note(log: LogData) -> str | None:
    if log.complete:
        return None
    read = f"{len(log.steps)} steps and {len(log.trials)} trials were read"
    if log.damage:
        return f"{log.path.name} is damaged ({log.damage}), and was read unchecked: {read}."
    return f"{log.path.name} was never finished (a killed run?): {read} from its complete chunks."


def check_log(path: Path, verify: bool = True) -> Head:
    """The head of a grounding log of this schema version (its metadata, how it ends), or
    an AnalysisError (``verify``: its end and its CRCs are checked, so changed metadata is
    caught here)."""
    head = log_head(path, verify=verify)
    record = head.metadata.get("schema")
    if record is None:
        raise AnalysisError(f"{path}: an MCAP file but not a grounding log (no 'schema' "
                            "metadata)")
    if record.get("version") != str(schema.SCHEMA_VERSION):
        raise AnalysisError(f"{path}: log schema version {record.get('version')}, this "
                            f"analysis reads version {schema.SCHEMA_VERSION}")
    try:
        schema_words(record)
    except ValueError as e:
        raise AnalysisError(f"{path}: damaged log: its 'schema' metadata {e}") from None
    return head


def _folder_logs(folder: Path, notes: list[str]) -> tuple[list[Path], dict | None]:
    listed, manifest = runfolder.listed_logs(folder)
    if manifest is None:
        if not listed:
            raise AnalysisError(f"{folder} is not a run folder: no {MANIFEST} and no "
                                "rep-*.mcap logs in it")
        notes.append(f"The folder has no {MANIFEST} (killed before the runner wrote it?); "
                     f"analysed the {len(listed)} rep-*.mcap logs found in it.")
        return listed, None
    missing = [p.name for p in listed if not p.exists()]
    if missing and len(missing) == len(listed):
        raise AnalysisError(f"{folder}: the run has no logs to analyse (its manifest lists "
                            f"{', '.join(missing)}, and none is there)")
    if missing:
        notes.append(f"Logs listed in the manifest are missing: {', '.join(missing)}.")
    status = manifest.get("status")
    if status not in (None, "complete"):
        notes.append(f"The manifest says the run is {status!r}: it did not finish, so later "
                     "stages and the test may be missing from some replications.")
    return [p for p in listed if p.exists()], manifest


MAX_REPLICATION = 2**15 - 1  # the scans' replication column is an Int16


def _replication(metadata: dict, path: Path, default: int) -> int:
    value = metadata.get("run", {}).get("replication")
    if isinstance(value, str) and value.isascii() and value.isdigit() \
            and int(value) <= MAX_REPLICATION:
        return int(value)
    named = runfolder.replication_of(path)
    return default if named is None or named > MAX_REPLICATION else named


def open_run(path: str | Path, *, verify: bool = True) -> Run:
    """A run folder or a single ``.mcap`` log, checked and ready to be read replication by
    replication.  Raises AnalysisError for anything that is not a readable run; ``verify``:
    check the logs' CRCs (on by default)."""
    path = Path(path)
    notes: list[str] = []
    if path.is_dir():
        paths, manifest = _folder_logs(path, notes)
        if not paths:
            raise AnalysisError(f"{path}: the run has no logs to analyse")
    elif path.exists():  # a log (check_log refuses anything but a regular file)
        paths, manifest = [path], None
    else:
        raise AnalysisError(f"{path}: no such file or folder")
    # each finished log's CRCs are checked over all its bytes, a cost that grows with the
    # log: in threads (zlib releases the GIL), the first bad log in order raising as it
    # would in a loop
    with ThreadPoolExecutor(min(len(paths), os.cpu_count() or 1)) as pool:
        checked = list(pool.map(check_log, paths, [verify] * len(paths)))
    if runfolder.claims_complete(manifest):
        for p, head in zip(paths, checked, strict=True):
            if not head.ending.complete and not head.ending.damage:
                said = runfolder.unfinished_under_complete(p, head.ending.why)
                if verify:
                    raise AnalysisError(said)
                notes.append(said + " (read as it is: --no-verify)")
    heads = [h.metadata for h in checked]
    logs = sorted((LogRef(_replication(h, p, i), p) for i, (p, h) in
                   enumerate(zip(paths, heads, strict=True))), key=lambda r: r.replication)
    if len({r.replication for r in logs}) != len(logs):
        logs = [LogRef(i, p) for i, p in enumerate(paths)]
        notes.append("Logs disagree on their replication numbers; numbered them in file order.")
    meta = run_meta(heads[0], str(paths[0]))
    if meta.outputs.note:
        notes.append(f"{paths[0].name}: {meta.outputs.note}.")
    for p, h in zip(paths[1:], heads[1:], strict=True):
        other = run_meta(h, str(p))
        if other.words != meta.words or other.epochs != meta.epochs:
            raise AnalysisError(f"{p}: its lexicon or curriculum differs from {paths[0].name}'s; "
                                "the logs are not replications of one run")
        if other.config_toml != meta.config_toml:
            notes.append(f"{p.name}'s config differs from {paths[0].name}'s (beyond the "
                         "lexicon and curriculum); the report shows the first.")
    summary = runfolder.read_summary(path) if path.is_dir() else None
    return Run(path=path, is_folder=path.is_dir(), logs=logs, meta=meta, manifest=manifest,
               summary=summary, notes=notes, verify=verify)
