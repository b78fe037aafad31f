"""The run folder's format, owned here: its file names, its manifest and its summary.

A run folder (``grounding run``, and every combination of a sweep) holds::

    config.toml         the resolved config (``grounding run --config`` takes it back)
    manifest.json       format and version, the replications, the logs, the status
    rep-000.mcap        the log of replication 0 (and so on)
    rep-000.json        replication 0's test results (``ReplicationResult.to_json()``)
    summary.json        test errors per level and per word over the completed replications
    checkpoints/        rep-000-BG.npz ... the imitator at the end of each stage
    report/             figures, tables, report.md and report.html
    replay.rrd          the test phase of replication 0, for rerun
    talk-000.mcap ...   the logs of `grounding talk` sessions, and talk-history
    .grounding.lock     while a run (or a sweep, in a sweep folder) writes it (core/lock.py)

A sweep folder holds ``sweep.json``, one run folder per combination, ``results.parquet`` and
``report.md``.  Everything is written to a temporary name and renamed into place, and nothing
that exists is overwritten.
"""

from __future__ import annotations

import json
import platform
import re
import statistics
import time
import uuid
from dataclasses import dataclass
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import Any

from . import files, inputs, shapes
from .errors import GroundingError
from .names import LEVELS, STAGES, TEST
from .provenance import provenance

RUN_FORMAT = "grounding-run"
RUN_FORMAT_VERSION = 1
SWEEP_FORMAT = "grounding-sweep"
SWEEP_FORMAT_VERSION = 1

CONFIG = "config.toml"
MANIFEST = "manifest.json"
SUMMARY = "summary.json"
CHECKPOINTS = "checkpoints"
REPORT = "report"
REPLAY = "replay.rrd"
TALK_HISTORY = "talk-history"
SWEEP = "sweep.json"
SWEEP_RESULTS = "results.parquet"
SWEEP_REPORT = "report.md"
SWEEP_REPORT_HTML = "report.html"
SWEEP_FIGURE = "errors.png"
PARQUET = "parquet"  # `grounding export --to parquet`: a folder of the two files below
STEPS_PARQUET = "steps.parquet"
TRIALS_PARQUET = "trials.parquet"

_REPLICATION_LOG = re.compile(r"rep-(\d+)\.mcap$")
# what summary.json keeps of each replication's rep-XXX.json
REPLICATION_FIELDS = ("index", "seed", "completed", "steps", "stopped_at", "error",
                      "physics_steps")


class RunFolderError(GroundingError):
    """A run folder that cannot be used: it exists (a run is never overwritten), it cannot be
    created, or a file of it (manifest, summary, results) is not one this version reads."""


def log_name(replication: int) -> str:
    return f"rep-{replication:03d}.mcap"


def result_name(replication: int) -> str:
    return f"rep-{replication:03d}.json"


def checkpoint_name(replication: int, stage: str) -> str:
    return f"rep-{replication:03d}-{stage}.npz"


def talk_log_name(index: int) -> str:
    return f"talk-{index:03d}.mcap"


def _selection_name(kind: str, suffix: str, replication: int, stage: str | None,
                    epoch: int | str | None, word: str | None, every: int) -> str:
    parts = [f"rep{replication:03d}", (stage or TEST).upper()]
    if epoch is not None:
        parts.append(f"e{epoch}")
    if word:
        parts.append(word.upper())
    if every != 1:
        parts.append(f"every{every}")
    return f"{kind}-" + re.sub(r"[^A-Za-z0-9_.-]+", "_", "-".join(parts)) + suffix


def replay_name(replication: int = 0, stage: str | None = None, epoch: int | str | None = None,
                word: str | None = None, every: int = 1) -> str:
    """The default name of a replay of a selection: ``replay-rep000-TEST.rrd`` and so on."""
    return _selection_name("replay", ".rrd", replication, stage, epoch, word, every)


def ros2_name(replication: int = 0, stage: str | None = None, epoch: int | str | None = None,
              word: str | None = None, every: int = 1) -> str:
    """The default name of a ROS 2 export of a selection: ``ros2-rep000-TEST.mcap`` and so on
    (not ``rep-*.mcap``, which names a replication's log)."""
    return _selection_name("ros2", ".mcap", replication, stage, epoch, word, every)


def replication_of(log: Path) -> int | None:
    """The replication a ``rep-NNN.mcap`` file name says, or None."""
    m = _REPLICATION_LOG.search(Path(log).name)
    return int(m.group(1)) if m else None


@dataclass(frozen=True)
class RunFolder:
    """Where each file of one run folder is."""

    path: Path

    @property
    def config(self) -> Path:
        return self.path / CONFIG

    @property
    def manifest(self) -> Path:
        return self.path / MANIFEST

    @property
    def summary(self) -> Path:
        return self.path / SUMMARY

    @property
    def report(self) -> Path:
        return self.path / REPORT

    @property
    def replay(self) -> Path:
        return self.path / REPLAY

    @property
    def talk_history(self) -> Path:
        return self.path / TALK_HISTORY

    def log(self, replication: int) -> Path:
        return self.path / log_name(replication)

    def result(self, replication: int) -> Path:
        return self.path / result_name(replication)

    def checkpoint(self, replication: int, stage: str) -> Path:
        return self.path / CHECKPOINTS / checkpoint_name(replication, stage)

    def talk_log(self, index: int) -> Path:
        return self.path / talk_log_name(index)

    def saved_stages(self, replication: int) -> list[str]:
        """The stages whose checkpoint of ``replication`` is here, in the order a run reaches
        them."""
        return [s for s in STAGES if self.checkpoint(replication, s).exists()]

    @classmethod
    def of_checkpoint(cls, checkpoint: Path) -> RunFolder:
        """The run folder a checkpoint belongs to (its own folder for a loose one)."""
        folder = Path(checkpoint).resolve().parent
        return cls(folder.parent if folder.name == CHECKPOINTS else folder)


def new_run_folder(out: str | Path | None) -> RunFolder:
    """A fresh folder, ``out`` (whose parent must exist) or runs/<time stamp>, created with one
    ``mkdir`` that fails if the folder exists: two runs started into one ``--out`` cannot both
    write there."""
    if out is not None:
        try:
            return RunFolder(files.make_folder(out, "run"))
        except files.WriteError as e:
            raise RunFolderError(str(e)) from None
    base = Path("runs") / time.strftime("%Y%m%d-%H%M%S")
    try:
        files.make_folder(base.parent, "runs folder", exist_ok=True)  # the default's own place
    except files.WriteError as e:
        raise RunFolderError(str(e)) from None
    for k in range(1, 1000):
        path = base if k == 1 else base.with_name(f"{base.name}-{k}")
        try:
            return RunFolder(files.make_folder(path, "run"))
        except files.FileExistsWriteError:
            continue
        except files.WriteError as e:
            raise RunFolderError(str(e)) from None
    raise RunFolderError(f"cannot find a free run folder name beside {base}")


def new_run_id() -> str:
    """A run folder's identity: random, written in its manifest and in every checkpoint of
    it, so that a checkpoint copied into another run's folder is told from the folder's own."""
    return uuid.uuid4().hex


def versions() -> dict[str, str]:
    """The versions a manifest and every log record."""
    out = {"python": platform.python_version()}
    for dist in ("grounding-transfer", "numpy", "pybullet", "mcap", "rerun-sdk", "polars"):
        try:
            out[dist] = importlib_metadata.version(dist)
        except importlib_metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


# ---------------------------------------------------------------------- files
def write_text(path: Path, text: str, *, replace: bool = False) -> Path:
    """Whole or absent (grounding.core.files); ``replace`` only for the folder's own state."""
    return files.write_text(path, text, replace=replace)


def write_json(path: Path, data: dict, *, replace: bool = False) -> Path:
    return write_text(path, json.dumps(data, indent=2), replace=replace)


def read_json(path: Path, shape: Any = dict) -> dict:
    """A JSON object of ``shape`` (grounding.core.shapes), or a RunFolderError naming the
    file and what is wrong."""
    try:
        data = json.loads(inputs.read_bytes(path, "").decode("utf-8"))
    except inputs.InputError as e:
        raise RunFolderError(str(e)) from None
    except ValueError as e:  # not UTF-8, or not JSON
        raise RunFolderError(f"{path} is not JSON: {e}") from None
    if not isinstance(data, dict):
        raise RunFolderError(f"{path} is not a JSON object")
    wrong = shapes.shape_error(data, shape)
    if wrong is not None:
        raise RunFolderError(f"{path}: {wrong}")
    return data


# What a replication's result carries that is a measurement of this run, not a result of its
# seed and config: summary.json adds it up, rep-XXX.json leaves it out, so that the same seed
# and config give the same file.
MEASURED = ("physics_s", "step_io")


def seeded(result: dict) -> dict:
    """A replication's result without what ``MEASURED`` names: what its seed and config fix,
    equal on every engine and in every run."""
    return {k: v for k, v in result.items() if k not in MEASURED}


def write_result(path: Path, result: dict, *, replace: bool = False) -> None:
    """A replication's rep-XXX.json: its ``seeded`` result."""
    write_json(path, seeded(result), replace=replace)


def read_result(path: Path) -> dict | None:
    """A replication's rep-XXX.json, or None where it is missing, cut short or of the wrong
    shape (the replication is then treated as not run)."""
    try:
        return read_json(path, shapes.RESULT)
    except RunFolderError:
        return None


def read_summary(folder: Path) -> dict | None:
    """The folder's summary.json (None if it has none), checked for shape."""
    path = Path(folder) / SUMMARY
    return read_json(path, shapes.SUMMARY) if path.exists() else None


# ---------------------------------------------------------------------- the manifest
def manifest(*, replications: int, seed: int, log_level: str, status: str, command: str,
             created: str | None = None, **extra: Any) -> dict:
    return {
        "format": RUN_FORMAT, "format_version": RUN_FORMAT_VERSION,
        "replications": replications, "seed": seed, "log_level": log_level,
        "logs": [log_name(i) for i in range(replications)] if log_level != "off" else [],
        "status": status, "created": created or time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "command": command, "versions": versions(), **provenance(), **extra,
    }


def read_manifest(folder: Path) -> dict | None:
    """The folder's manifest (None if it has none), refused unless it is a run manifest of
    this format version."""
    path = Path(folder) / MANIFEST
    if not path.exists():
        return None
    data = read_json(path)
    if data.get("format") != RUN_FORMAT:
        raise RunFolderError(f"{path}: not a grounding run manifest (format "
                             f"{data.get('format')!r}, expected {RUN_FORMAT!r})")
    if data.get("format_version") != RUN_FORMAT_VERSION:
        raise RunFolderError(f"{path}: run format version {data.get('format_version')}, this "
                             f"version reads version {RUN_FORMAT_VERSION}")
    wrong = shapes.shape_error(data, shapes.MANIFEST)
    if wrong is not None:
        raise RunFolderError(f"{path}: {wrong}")
    return data


def inside(folder: Path, name: str, where: str) -> Path:
    """``folder / name`` for a path that a run's own file names (``where``: which file and
    key), which must stay inside the run folder: a relative path without ``..`` that, with
    every symbolic link followed, still lies in it.  RunFolderError (one line) otherwise, so
    that no edited or copied file makes a reader present another run's file, or any file on
    the machine, as this run's."""
    folder = Path(folder)
    relative = Path(name)
    if not name or relative.is_absolute() or ".." in relative.parts:
        raise RunFolderError(f"{where} names {name!r}, which is not a file of the run folder "
                             f"{folder} (a path in a run's own files must stay inside it)")
    path = folder / relative
    if not path.resolve().is_relative_to(folder.resolve()):
        raise RunFolderError(f"{where} names {name!r}, a symbolic link to "
                             f"{path.resolve()}, outside the run folder {folder} (a path in "
                             "a run's own files must stay inside it)")
    return path


def listed_logs(folder: Path) -> tuple[list[Path], dict | None]:
    """The replication logs of a run folder: those its manifest lists, or (no manifest: a run
    killed before it wrote one) the rep-*.mcap files in it.  Listed logs may be missing;
    every one lies inside the folder (``inside``)."""
    folder = Path(folder)
    data = read_manifest(folder)
    if data is None:
        found = sorted(folder.glob("rep-*.mcap"))
        return [inside(folder, p.name, f"{folder} (no manifest): its log") for p in found], None
    where = f"{folder / MANIFEST}: logs"
    return [inside(folder, str(name), where) for name in data.get("logs", [])], data


def claims_complete(manifest: dict | None) -> bool:
    """Whether a run's manifest says the run completed: then each of its logs must be a
    finished one (a log cut short since, or swapped for an unfinished one, is damage)."""
    return manifest is not None and manifest.get("status") == "complete"


def unfinished_under_complete(log: Path, why: str) -> str:
    """What to say of an unfinished log in a run whose manifest says it is complete."""
    return (f"{log}: damaged run folder: its manifest says the run is complete, but this log "
            f"was never finished ({why}): it was cut short or replaced since the run ended")


# ---------------------------------------------------------------------- the summary
def _mean_sd(values: list[float]) -> dict[str, float]:
    if not values:
        return {"mean": float("nan"), "sd": float("nan")}
    sd = statistics.stdev(values) if len(values) > 1 else 0.0
    return {"mean": statistics.fmean(values), "sd": sd}


def summary(results: list[dict], words: list[str], *, asked: int, status: str,
            **extra: Any) -> dict:
    """summary.json from the replications' results (rep-XXX.json): per level the mean and sd
    over the completed replications of the test errors, per word the means and the success
    rate; then the status and each replication's counters, then ``extra``."""
    done = [r for r in results if r.get("completed") and not r.get("error")]
    levels = {}
    for level in LEVELS:
        per_rep = [r["levels"][level] for r in done if level in r["levels"]]
        if per_rep:
            levels[level] = {m: _mean_sd([x[m] for x in per_rep])
                             for m in ("final_rms", "average_rms")}
    by_word = {}
    for name in words:
        rs = [r["words"][name] for r in done if name in r["words"]]
        if rs:
            by_word[name] = {
                "level": rs[0]["level"],
                "final_rms": statistics.fmean(w["final_rms"] for w in rs),
                "average_rms": statistics.fmean(w["average_rms"] for w in rs),
                "success_rate": sum(w["success"] for w in rs) / len(rs),
            }
    return {"levels": levels, "words": by_word, "status": status,
            "replications_completed": len(done), "replications_asked": asked,
            "replications": [{k: r.get(k, "") for k in REPLICATION_FIELDS} for r in results],
            **extra}
