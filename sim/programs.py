"""The demonstrator's program for a word, under either motor.

Section 2.1: the demonstrator "is manually programmed to perform actions on objects, that is,
with prespecified forces to apply to the motor joints at every time step".  Under the servo
(a departure) a program is the half-sine speed commands of `demonstrator.py`.  Under torque (the
paper as printed) it is a force per joint per step, and forces that make a word look like its
name cannot be written down by hand: holding a lift level takes a torque that changes as the
arm on it moves, and rolling a 16.6 kg robot takes a push and a brake.  So each force program
is *derived* once, offline, from the word's reference trajectory:

- the reference moves the joints the word's basic words name (`BASIC_PROGRAMS`): an arm or
  lift joint to its stop (pressing ``press_depth`` past it) over the first ``push_length_arm``
  of the action, a wheel side ``roll_distance`` over ``push_length_wheel`` of it, each along a
  half-cosine; every other joint is held where it started;
- a tracking law (computed torque for the arms and lifts, PD for the wheels; `force_program`)
  follows that reference in the world, with the other robot asleep, and the torques it applied
  (as outputs in [-1, 1]) are the program.

The program is then performed open-loop, like any other (`perform.record`): no feedback reaches
it, and since every action starts from the same exact reset, the performance is the tracking
run itself, bit for bit.  Under ``force_program = "steady"`` the tracker's forces only seed a
program of one constant per joint (`steady_program`), which a network that hears only the word
can copy.  A composite word's reference combines its basic words' movements
(the lexicon alone says what CARRY is), and its forces are derived the same way, so the
demonstrator carries the box it grips and holds up the arms it lifts.
"""

from __future__ import annotations

import math

import numpy as np

from .body import OUTPUT_KINDS, OUTPUT_NAMES, per_kind
from .demonstrator import basic_spec

# Every function here takes the world (sim/world.py) it derives a program in; the world's motor
# asks this module for its programs, so the world's module is not imported here.

# Derived force programs by (world config, body, words, steps): deriving one takes ~20
# performances of the word (the wheel push's bisection), and every replication a process runs
# needs the same ones.  A program is a function of these alone: every derivation starts from the
# world's exact reset.
_DERIVED: dict[tuple, np.ndarray] = {}


def program_for(world, basic_words: list[str], steps: int) -> np.ndarray:
    """The demonstrator's (steps, 8) program for a word made of ``basic_words``, as the
    world's motor has it (sim/motor.py: the servo's pushes, or forces derived here)."""
    return world.motor.program(world, basic_words, steps)


def derived_program(world, basic_words: list[str], steps: int) -> np.ndarray:
    """The force program of a word, derived the first time it is asked for (``_DERIVED``)."""
    key = (world.config, world.body, tuple(basic_words), steps)
    if key not in _DERIVED:
        _DERIVED[key] = force_program(world, basic_words, steps)
    return _DERIVED[key].copy()


BISECTIONS = 30  # halvings of the push's [0, 1] bracket: to 1e-9 of full torque


def _ease(steps: int, fraction: float) -> np.ndarray:
    """0 -> 1 along a half-cosine over the first ``fraction`` of the steps, then 1; sampled
    after each step (the state a step's command leads to)."""
    length = max(1, int(round(steps * fraction)))
    t = np.minimum(np.arange(1, steps + 1) / length, 1.0)
    return 0.5 * (1.0 - np.cos(math.pi * t))


def reference(world, basic_words: list[str], start: list[float],
              steps: int) -> np.ndarray:
    """The (steps, 8) angles a word should follow from the ``start`` angles."""
    cfg = world.config
    ref = np.tile(np.asarray(start, dtype=float), (steps, 1))
    for word in basic_words:
        for name, sign in basic_spec(word).items():
            i = OUTPUT_NAMES.index(name)
            if OUTPUT_KINDS[i] == "wheel":
                stroke = sign * cfg.roll_distance / world.body.wheel_radius
                ref[:, i] += stroke * _ease(steps, cfg.push_length_wheel)
            else:
                lo, hi = world.output_limits[i]
                end = hi + cfg.press_depth if sign > 0 else lo - cfg.press_depth
                ref[:, i] += (end - start[i]) * _ease(steps, cfg.push_length_arm)
    for i, kind in enumerate(OUTPUT_KINDS):  # two words that move one joint add, within reach
        if kind != "wheel":
            lo, hi = world.output_limits[i]
            ref[:, i] = np.clip(ref[:, i], lo - cfg.press_depth, hi + cfg.press_depth)
    return ref


def force_program(world, basic_words: list[str], steps: int,
                  role: int = 0) -> np.ndarray:
    """The derived program; under ``wheel_program = "push"`` its wheel columns are replaced by
    the one constant torque that rolls the same distance (found by bisection in the world);
    under ``force_program = "steady"`` every column is one constant (`steady_program`)."""
    program = _tracked_program(world, basic_words, steps, role)
    if world.config.force_program == "steady":
        return steady_program(world, basic_words, program, role)
    if world.config.wheel_program != "push":
        return program
    wheels = [i for i, k in enumerate(OUTPUT_KINDS) if k == "wheel"]
    ref = reference(world, basic_words, [0.0] * len(OUTPUT_KINDS), steps)
    goal = ref[-1, wheels]
    if not np.any(goal):
        return program
    sign = np.sign(goal)
    lo, hi = 0.0, 1.0
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        trial = program.copy()
        trial[:, wheels] = sign * mid
        rolled = _perform_angles(world, trial, role)[-1][wheels]
        if np.mean(np.abs(rolled)) < np.mean(np.abs(goal)):
            lo = mid
        else:
            hi = mid
    program[:, wheels] = sign * 0.5 * (lo + hi)
    return program


ARRIVED = 0.01  # rad short of its stop at which an arm or lift joint counts as there


def steady_program(world, basic_words: list[str], computed: np.ndarray,
                   role: int = 0) -> np.ndarray:
    """One constant force per joint for the whole action (``force_program = "steady"``).

    A joint the word moves gets the least constant that brings it where its reference ends:
    an arm or lift joint to its stop by the ``steady_arrival`` share of the action, and keeps
    it there, a wheel side
    ``roll_distance`` on at the last step, each found by bisection in the world: the arms and
    lifts first (all at once, one performance per halving), then the wheels with the limbs'
    constants fixed (a lift that reaches its stop late in the action jolts the base, and the
    wheels' bisection must see the jolt it will get).  A joint the word holds gets the mean
    of the forces the tracker (``computed``) held it with, and its dry friction covers the
    rest (a lift whose arm opens needs 4.1 N m at the start and none at the end; the mean
    leaves less than the lift's 2.5 N m of friction either way).  A composite is derived the
    same way from its own reference, so its holds are those of its own posture (OPEN_ARMS
    holds both opened arms with the opened arm's small hold)."""
    cfg = world.config
    steps = len(computed)
    program = np.tile(computed.mean(axis=0), (steps, 1))
    world.reset()
    ref = reference(world, basic_words, world.angles_list(role), steps)
    moved = {OUTPUT_NAMES.index(name): sign for word in basic_words
             for name, sign in basic_spec(word).items()}
    arrive = max(1, int(round(steps * cfg.steady_arrival))) - 1
    goals = {}  # output -> (the step it must be there by, where)
    for i, sign in moved.items():
        if OUTPUT_KINDS[i] == "wheel":
            goals[i] = (steps - 1, ref[-1, i])
        else:
            lo, hi = world.output_limits[i]
            goals[i] = (arrive, (hi if sign > 0 else lo) - sign * ARRIVED)
    limbs = {i: s for i, s in moved.items() if OUTPUT_KINDS[i] != "wheel"}
    wheels = {i: s for i, s in moved.items() if OUTPUT_KINDS[i] == "wheel"}
    for group in (wheels, limbs, wheels):
        if group:
            _bisect(world, program, group, goals, role)
    return program


def _bisect(world, program: np.ndarray, signs: dict[int, float],
            goals: dict[int, tuple[int, float]], role: int) -> None:
    """Size the constant columns ``signs`` of ``program`` in place, each in [0, 1] of full
    force in its sign's direction, so that its joint is at its goal from its goal's step to
    the end (an arm that reaches its stop and is then pushed off it, as a dragged box pushes
    PULL's forearms, has not arrived)."""
    low, high = dict.fromkeys(signs, 0.0), dict.fromkeys(signs, 1.0)
    for _ in range(BISECTIONS):
        for i, sign in signs.items():
            program[:, i] = sign * 0.5 * (low[i] + high[i])
        angles = _perform_angles(world, program, role)
        for i, sign in signs.items():
            step, goal = goals[i]
            mid = 0.5 * (low[i] + high[i])
            if np.all(sign * (angles[step:, i] - goal) >= 0):
                high[i] = mid
            else:
                low[i] = mid
    for i, sign in signs.items():  # the least constant seen to get there, not an untried one
        program[:, i] = sign * high[i]


def _perform_angles(world, program: np.ndarray, role: int) -> np.ndarray:
    world.reset()
    world.pause(1 - role)
    out = []
    for command in program.tolist():
        world.command(role, command)
        world.step()
        out.append(world.angles_list(role))
    return np.array(out)


def _tracked_program(world, basic_words: list[str], steps: int,
                     role: int = 0) -> np.ndarray:
    """Derive a word's force program by tracking its reference once, the other robot asleep.

    Arms and lifts by computed torque from the body model (gravity plus inertia times a
    critically damped correction at ``program_bandwidth``), because a lift's inertia falls
    twenty-fold as its arm opens along the lift's axis, and one PD gain cannot be both stiff
    enough to hold the arm level and stable then.  The wheels by a plain PD law: what they
    move is the whole robot, whose mass does not change.
    """
    cfg = world.config
    max_torque = per_kind(cfg, "max_torque")
    scale = [1.0 / max_torque[k] for k in OUTPUT_KINDS]
    model = world.body_model()
    w = 2.0 * math.pi * cfg.program_bandwidth
    kp, kd = w * w, 2.0 * w
    limbs = [i for i, k in enumerate(OUTPUT_KINDS) if k != "wheel"]
    wheels = [i for i, k in enumerate(OUTPUT_KINDS) if k == "wheel"]
    dof = model.output_dof
    dt = cfg.time_step
    world.reset()
    world.pause(1 - role)
    q = world.angles_list(role)
    ref = reference(world, basic_words, q, steps).tolist()
    previous_q, previous_ref = q, q
    program = []
    for target in ref:
        error = [a - b for a, b in zip(target, q, strict=True)]
        speed_error = [((a - b) - (c - d)) / dt for a, b, c, d
                       in zip(target, previous_ref, q, previous_q, strict=True)]
        gravity, inertia = model.gravity_and_inertia(world.all_angles(role))
        torque = [0.0] * len(OUTPUT_KINDS)
        for i in limbs:
            row = inertia[dof[i]]
            torque[i] = gravity[dof[i]] + sum(row[dof[k]] * (kp * error[k] + kd * speed_error[k])
                                              for k in limbs)
        for i in wheels:
            torque[i] = cfg.wheel_program_gain * error[i] + \
                cfg.wheel_program_damping * speed_error[i]
        command = [min(1.0, max(-1.0, t * s)) for t, s in zip(torque, scale, strict=True)]
        program.append(command)
        world.command(role, command)
        world.step()
        previous_q, previous_ref = q, target
        q = world.angles_list(role)
    return np.array(program)
