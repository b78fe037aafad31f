"""Helpers of the replay tests: a small fake run with the real robot, and reading an .rrd back
with rerun's own reader (``rerun.chunk.RrdReader``)."""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

import numpy as np
from fake_logs import block_times, trial_block, trial_row
from rerun.chunk import RrdReader

from grounding.core import runfolder
from grounding.core.body import BODY_RECORD, body_record
from grounding.logging import schema
from grounding.logging.writer import McapLogWriter
from grounding.sim.urdf import robot_urdf

WORDS = ["CLOSE_LEFT_ARM", "CLOSE_RIGHT_ARM", "OPEN_LEFT_ARM", "OPEN_RIGHT_ARM", "LIFT_LEFT_ARM",
         "LIFT_RIGHT_ARM", "MOVE_FORWARD", "MOVE_BACKWARD", "GRAB", "PUSH_LEFT"]
STEPS = 20  # per action
OBJECT_SIZE = [0.5, 0.3, 1.0]
CONFIG_TOML = f"seed = 0\n\n[sim]\nobject_size = {json.dumps(OBJECT_SIZE)}\n"

# (stage, epoch, trial, trial word, [(phase, cycle, input word), ...])
PLAN = (
    [("BG", e, t, w, [("imitate", 0, w)]) for e in range(2) for t, w in enumerate((0, 1, 2))]
    + [("HG1", e, 0, 1, [("imitate", 0, 1)]) for e in range(2)]
    + [("HG1", e, 1, 8, [("recall", 0, 0), ("recall", 1, 1), ("transfer", 0, 8)])
       for e in range(2)]
    + [("TEST", 0, t, w, [("test", 0, w)]) for t, w in enumerate((0, 6, 8, 9))]
)


def write_run(folder: Path, replications: int = 1, body: bool = True) -> Path:
    """A run folder (manifest + logs) following PLAN, with the real URDF and a config (and
    the output map, unless ``body`` is false: a log written before logs carried it)."""
    folder.mkdir(parents=True, exist_ok=True)
    for r in range(replications):
        rng = np.random.default_rng(r)
        name = runfolder.log_name(r)
        step = 0
        metadata = {"config": {"toml": CONFIG_TOML}}
        if body:
            metadata[BODY_RECORD] = body_record()
        with McapLogWriter(folder / name, urdf=robot_urdf(), words=WORDS,
                           metadata=metadata) as w:
            for stage, epoch, trial, word, parts in PLAN:
                first = step
                blocks = []
                for phase, cycle, unit in parts:
                    b = trial_block(rng, step, n=STEPS, stage=schema.STAGE_CODE[stage],
                                    epoch=epoch, trial=trial, word=unit,
                                    phase=schema.PHASE_CODE[phase])
                    b["cycle"] = cycle
                    b["demonstrator_base_pose"][:, 1] += 2.5  # where the world puts them
                    b["imitator_base_pose"][:, 1] -= 2.5
                    w.write_steps(b, block_times(b))
                    blocks.append(b)
                    step += STEPS
                row = trial_row(np.concatenate(blocks))
                row["word"] = word
                row["phase"] = schema.PHASE_CODE[parts[-1][0]]
                row["first_step"] = first
                row["n_steps"] = step - first
                w.write_trial(row, int(block_times(blocks[-1])[-1]))
    runfolder.write_json(folder / runfolder.MANIFEST, runfolder.manifest(
        replications=replications, seed=0, log_level="steps", status="complete", command=""))
    return folder


class Rrd:
    """An .rrd read back with rerun's RrdReader: its chunks' Arrow record batches by entity."""

    def __init__(self, path: Path):
        reader = RrdReader(path)
        self.recordings = reader.recordings()
        self.blueprints = reader.blueprints()
        self.static: dict[str, list] = defaultdict(list)
        self.temporal: dict[str, list] = defaultdict(list)
        for chunk in reader.stream():
            (self.static if chunk.is_static else self.temporal)[chunk.entity_path].append(
                chunk.to_record_batch())

    @property
    def entities(self) -> set[str]:
        return set(self.static) | set(self.temporal)

    def column(self, entity: str, component: str, index: str = "step"
               ) -> tuple[np.ndarray, list]:
        """(index values, per-row values) of a temporal component, sorted by the index."""
        idx, vals = [], []
        for rb in self.temporal.get(entity, []):
            if component in rb.schema.names:
                idx.extend(rb.column(index).cast("int64").to_pylist())
                vals.extend(rb.column(component).to_pylist())
        order = np.argsort(np.asarray(idx, dtype=np.int64), kind="stable")
        return np.asarray(idx, dtype=np.int64)[order], [vals[i] for i in order]

    def static_values(self, entity: str, component: str) -> list:
        out = []
        for rb in self.static.get(entity, []):
            if component in rb.schema.names:
                out.extend(rb.column(component).to_pylist())
        return out

    def all_values(self, component: str) -> set:
        """Every value of a string component anywhere (frame names, say), flattened."""
        found = set()
        for batches in (*self.static.values(), *self.temporal.values()):
            for rb in batches:
                if component in rb.schema.names:
                    for row in rb.column(component).to_pylist():
                        found.update(row or [])
        return found
