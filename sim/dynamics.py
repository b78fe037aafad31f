"""The robot's rigid-body model: gravity and inertia at a posture, for deriving force programs.

pybullet's inverse dynamics returns NaN for a floating base, so the model is a fixed-base copy of
the same URDF in a pybullet client of its own.  The base stays within a degree of level in every
demonstration (tests/test_sim_demo.py), so a fixed base is what the arms and lifts feel.  The
wheels are left out: what they move is the whole robot on the floor, which the copy has not.
"""

from __future__ import annotations

import os
import tempfile

import pybullet as p

from .body import JOINTS, OUTPUT_JOINTS


class BodyModel:
    def __init__(self, urdf: str, gravity: float):
        self.client = p.connect(p.DIRECT)
        p.setGravity(0, 0, gravity, physicsClientId=self.client)
        with tempfile.NamedTemporaryFile("w", suffix=".urdf", delete=False) as f:
            f.write(urdf)
            path = f.name
        try:
            self.body = p.loadURDF(path, useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE,
                                   physicsClientId=self.client)
        finally:
            os.unlink(path)
        c = self.client
        names, dof = {}, 0
        for j in range(p.getNumJoints(self.body, physicsClientId=c)):
            info = p.getJointInfo(self.body, j, physicsClientId=c)
            if info[2] != p.JOINT_FIXED:
                names[info[1].decode()] = dof
                dof += 1
        self.dofs = dof
        # The model's coordinate of each URDF joint (JOINTS order), and of each output's joint.
        self.joint_dof = [names[info.name] for info in JOINTS]
        self.output_dof = [names[group[0]] for group in OUTPUT_JOINTS]

    def gravity_and_inertia(self, angles: dict[str, float]):
        """(gravity torque per coordinate, mass matrix) at the posture ``angles`` (by URDF
        joint name), at rest."""
        q = [0.0] * self.dofs
        for info, d in zip(JOINTS, self.joint_dof, strict=True):
            q[d] = angles[info.name]
        zero = [0.0] * self.dofs
        gravity = p.calculateInverseDynamics(self.body, q, zero, zero,
                                             physicsClientId=self.client)
        inertia = p.calculateMassMatrix(self.body, q, physicsClientId=self.client)
        return gravity, inertia

    def close(self) -> None:
        if p.isConnected(self.client):
            p.disconnect(self.client)
