"""A logged URDF as rerun entities, once per robot, and the joints the outputs animate."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.urdf as rru

from grounding.logging.errors import LogFormatError
from grounding.logging.urdf import Joint, rpy_quat


@dataclass
class Robot:
    """One robot of the scene: its URDF chunks (entities under ``/world/<role>``, frames
    ``<role>/<link>``), the joints that stay at their rest transform, and per output the
    joints it animates (and the driven joints the URDF lacks)."""

    chunks: list
    root_frame: str
    fixed_joints: list[tuple[str, rr.Transform3D]]
    joints: list[list[Joint]]
    missing: list[str]

    @classmethod
    def load(cls, path: Path, role: str, groups: Sequence[Sequence[str]]) -> Robot:
        """The URDF at ``path`` as robot ``role``, its driven joints those of ``groups`` (one
        group of URDF joints per network output)."""
        try:
            tree = rru.UrdfTree.from_file_path(
                path,
                None,
                frame_prefix=f"{role}/",
                static_transform_entity_path=f"/world/{role}/tf_static",
            )
        except Exception as exc:  # the bindings raise plain ValueError/RuntimeError
            raise LogFormatError(f"the log's URDF cannot be loaded by rerun: {exc}") from exc
        root = f"/{tree.name}"
        prefix = f"/world/{role}"
        chunks = []
        # The joints' own static transforms are logged by ``log_static``, on one entity per
        # joint: rerun lets only one entity define a frame, and the driven ones are animated.
        for chunk in tree.stream(include_joint_transforms=False):
            path_ = chunk.entity_path
            if "/collision_geometries" in path_:
                continue  # the same boxes as the visuals: drawing both would only flicker
            if path_ == root or path_.startswith(root + "/"):
                chunk = chunk.with_entity_path(prefix + path_[len(root) :])
            chunks.append(chunk)
        driven = {n for g in groups for n in g}
        fixed = [
            (j.name, j.compute_transform(0.0, clamp=False))
            for j in tree.joints()
            if j.name not in driven or j.joint_type not in ("revolute", "continuous")
        ]
        per_output: list[list[Joint]] = []
        for group in groups:
            found = []
            for name in group:
                j = tree.get_joint_by_name(name)
                if j is None or j.joint_type not in ("revolute", "continuous"):
                    continue
                axis = np.asarray(j.axis, np.float64)
                axis = axis / (np.linalg.norm(axis) or 1.0)
                found.append(
                    Joint(
                        name=name,
                        parent_frame=f"{role}/{j.parent_link}",
                        child_frame=f"{role}/{j.child_link}",
                        translation=tuple(float(v) for v in j.origin_xyz),
                        origin_quat=rpy_quat(j.origin_rpy),
                        axis=axis,
                    )
                )
            per_output.append(found)
        missing = [n for g, f in zip(groups, per_output, strict=True) for n in g
                   if n not in {j.name for j in f}]
        return cls(chunks, f"{role}/{tree.root_link().name}", fixed, per_output, missing)
