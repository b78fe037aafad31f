"""What a log says about the world it was written in, beyond the robot: the two robots' roles
and the objects' size and colour.  Every view of a log (the rerun replay, the ROS 2 export)
reads them from here, so both show the same scene.
"""

from __future__ import annotations

import json
from collections.abc import Mapping

ROLES = ("demonstrator", "imitator")
DEFAULT_OBJECT_SIZE = (0.4, 0.24, 1.1)  # sim.object_size of the paper config, if not logged
# Not blue: the URDF paints the arms blue (0.25 0.45 0.85), and a blue box held between them
# cannot be told from them.
OBJECT_COLOR = {"demonstrator": (220, 110, 70), "imitator": (70, 175, 110)}


def object_size(metadata: Mapping[str, Mapping[str, str]]) -> tuple[float, float, float]:
    """``sim.object_size`` ([x depth, y width, z height], m) from the log's config metadata.

    The runner writes the config as TOML (record ``config``, key ``toml``); a flat key
    ``sim.object_size`` (a JSON list) in any record is read too.  The paper's size if neither.
    """
    import tomllib

    candidates: list = []
    for record in metadata.values():
        text = record.get("toml")
        if text:
            try:
                candidates.append(tomllib.loads(text).get("sim", {}).get("object_size"))
            except (tomllib.TOMLDecodeError, AttributeError):
                pass
        if "sim.object_size" in record:
            try:
                candidates.append(json.loads(record["sim.object_size"]))
            except ValueError:
                pass
    for value in candidates:
        try:
            size = tuple(float(v) for v in value)
        except (TypeError, ValueError):
            continue
        if len(size) == 3 and all(v > 0 for v in size):
            return size  # type: ignore[return-value]
    return DEFAULT_OBJECT_SIZE
