"""An action's steps, run below whoever asked for them: what every step backend offers.

A step backend runs one action of the imitator (robot 1) beside the demonstrator (robot 0),
for a controller it knows nothing about.  Per control step, ``between`` (compiled): the
imitator's 8 angles from its joints as last read (sim/kernels.py's readout), the controller's
observation of both robots' angles, its command for the step, the motor's arithmetic for that
command (a command that is not a number in [-1, 1] is refused, and the action stops there),
and the controller's learning from the step once its command is out (section 2.2's order).
Then the step's I/O: the command to the motors, one physics step, the joints read back and,
when they are kept, the poses.  After the last step, ``finish``: the observation of where it
ended.

A controller is a typed record (sim/compiled.py) with three compiled methods:

- ``observe(t, x, y)``: the demonstrator's (``x``) and the imitator's (``y``) 8 angles after
  ``t`` steps of the action (``t`` = 0: before the first);
- ``act(t)``: the 8 commands of step ``t`` (an array the controller owns);
- ``learn(t)``: whatever it learns from step ``t``.

Whatever changes within an action (a network's weights, a recurrent net's context) lives in
the controller's own arrays; a backend only passes the record along.  The demonstrator either
replays a recording (``Replay``: its body sleeps, and the solver has the imitator to itself)
or performs its program live beside the imitator (``Live``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numba
import numpy as np

from .. import kernels

jit = numba.njit(cache=True, nogil=True)

POSE = 7  # x y z qx qy qz qw (pybullet's quaternion order)


@dataclass(frozen=True)
class Replay:
    """The demonstrator's recorded performance of a word, replayed while its body sleeps."""

    angles: np.ndarray  # (steps + 1, 8): before the first step, then after each
    base: np.ndarray  # (steps, 7): its base pose after each step
    object: np.ndarray  # (steps, 7): its object's

    @property
    def steps(self) -> int:
        return len(self.angles) - 1


@dataclass(frozen=True)
class Live:
    """The demonstrator performing its program beside the imitator, its commands sent as they
    change."""

    program: np.ndarray  # (steps, 8)

    @property
    def steps(self) -> int:
        return len(self.program)


Demonstration = Replay | Live


@dataclass
class Poses:
    """Where an action's poses go, one row a step: both robots' bases and objects after it.
    A replayed demonstrator's rows are its recording's."""

    imitator_base: np.ndarray
    imitator_object: np.ndarray
    demonstrator_base: np.ndarray
    demonstrator_object: np.ndarray

    @classmethod
    def rows(cls, demonstration: Demonstration) -> Poses:
        n = demonstration.steps
        if isinstance(demonstration, Replay):
            return cls(np.empty((n, POSE)), np.empty((n, POSE)), demonstration.base,
                       demonstration.object)
        return cls(*(np.empty((n, POSE)) for _ in range(4)))


@dataclass
class ActionRun:
    """What an action's run did: ``steps`` whose physics ran and whose outcome the controller
    observed, and why it stopped short, if it did: step ``steps``'s command was ``refused``,
    or pybullet raised ``error`` (in its own words).  ``start`` and ``touching``: both robots'
    poses before the first step (demonstrator, imitator, their objects) and which forearms
    touch each robot's object at the end, when asked for (``keep``)."""

    steps: int
    refused: bool = False
    error: Exception | None = None
    start: list[tuple[float, ...]] = field(default_factory=list)
    touching: dict[int, dict[str, bool]] = field(default_factory=dict)


class Controller(Protocol):
    """A controller's record as a backend sees it (see the module's text)."""

    def observe(self, t: int, x: np.ndarray, y: np.ndarray) -> None: ...

    def act(self, t: int) -> np.ndarray: ...

    def learn(self, t: int) -> None: ...


@jit
def between(t, controller, readout, motor, state, x, y) -> bool:
    """Everything between physics steps ``t - 1`` and ``t`` but the I/O (the module's text);
    ``readout``: the imitator's (sim/world.py Readout), ``y`` scratch for its angles.  False,
    with the motor state unchanged and nothing learned, if the command is refused."""
    kernels.readout(state[kernels.CURRENT], readout.first, readout.second, readout.start, y)
    controller.observe(t, x, y)
    if not motor.command(controller.act(t), state):
        return False
    controller.learn(t)
    return True


@jit
def finish(t, controller, readout, state, x, y) -> None:
    """The controller's observation of where step ``t - 1`` left both robots."""
    kernels.readout(state[kernels.CURRENT], readout.first, readout.second, readout.start, y)
    controller.observe(t, x, y)


class StepIO:
    """One world's way of running an action's steps (``name`` says which, for the records of
    a run); a backend says how its steps go (``_steps``)."""

    name = ""

    def __init__(self, world):
        self.world = world
        self.closed = False
        self.note = ""  # why this backend and not the default one, if it was not the choice

    def run_action(self, controller, demonstration: Demonstration, poses: Poses | None = None,
                   keep: bool = False) -> ActionRun:
        """One action from the world's exact reset: ``controller`` (a record as above) acts
        for the imitator while the demonstrator performs ``demonstration``; ``poses``: the
        rows its poses go to, if they are kept; ``keep``: the poses at the start and the
        contacts at the end too (ActionRun)."""
        if self.closed:
            raise RuntimeError(f"{type(self).__name__} of a closed world: a world's step I/O "
                               "dies with it")
        world = self.world
        world.reset()
        if isinstance(demonstration, Replay):
            world.pause(0)  # the solver skips the demonstrator; its recording stands in
        world.read_joints(1)
        start = world.poses() if keep else []
        run = self._steps(controller, demonstration, poses)
        run.start = start
        if keep:
            run.touching = {role: {side: world.contact(role, f"forearm_{side}")
                                   for side in ("left", "right")} for role in (0, 1)}
        return run

    def _steps(self, controller, demonstration: Demonstration,
               poses: Poses | None) -> ActionRun:
        raise NotImplementedError

    def close(self) -> None:
        """The world is closing: nothing may step through it any more."""
        self.closed = True
