"""The simulator's choices where the paper (section 2.1) is silent, as one dataclass.

Each field is a reading of a silence (or, for ``motor = "servo"``, a departure), named so that a
config file can change it and a log records it, and carries its own check (``Annotated``, the
mechanism of grounding.core.config).  The experiment config carries it as its ``[sim]`` table.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Literal

from grounding.core.config import Range

Positive = Range(gt=0)
NonNegative = Range(ge=0)
# pybullet takes these as C ints, and a settling loop this long is a hang, not a setting
Iterations = Range(gt=0, le=10_000)
Command = Range(ge=0, le=1)  # a motor command's size
Share = Range(gt=0, le=1)  # a fraction of the action
Length = Annotated[float, Positive]
Size = tuple[Length, Length, Length]


@dataclass(frozen=True)
class SimConfig:
    # One control step = one physics step.  The paper gives 100 steps an action but no duration;
    # 0.01 s makes an action 1 s long, slow enough for contacts to stay stable and quick enough
    # for an arm to reach its limit inside the action.
    time_step: Annotated[float, Positive] = 0.01
    # Section 2.1: the demonstrator performs "with prespecified forces", so a word's
    # performance should be the same every time; live beside a learning imitator it is not:
    # the imitator's rolling reorders the solver's contacts and shifts the demonstrator's
    # trajectory by up to 0.03 rad.  With this on, the demonstrator performs each word once
    # per replication alone (the imitator asleep; sim/perform.py) and every trial replays that
    # recording while the demonstrator's body sleeps, which also halves the physics.  false:
    # it performs live in every trial.
    demonstrator_replay: bool = True
    # Sequential-impulse iterations a step (the paper's ODE world gives none).  Every word's
    # demonstration meets tests/test_sim_demo.py's criteria at 3, 4, 5, 6, 8 and 10 (measured
    # with `grounding demo --json --config`); each iteration costs a share of a step, and 4 is
    # the fewest that meets them (bench/bench_sim.py measures 10 beside it).  Under the servo.
    solver_iterations: Annotated[int, Iterations] = 4
    # Under torque nothing holds a joint but the solver: at 4 iterations the dry-friction
    # motors do not converge and a held posture creeps by up to 0.061 rad an action, at 10 by
    # 0.009, at 15 by 0.006 (tests/test_sim_torque.py).
    torque_solver_iterations: Annotated[int, Iterations] = 10
    # Physics steps the world takes once, at build, to let the bodies come to rest on the
    # floor before the start state is saved.
    settle_steps: Annotated[int, Range(ge=0, le=10_000)] = 100
    gravity: Annotated[float, Range(le=0)] = -9.81
    # Wheel contact shape.  "cylinder" is the paper's wheel (section 2.1 gives its width and
    # radius); "sphere", a sphere of the wheel's radius, is a DEPARTURE, cheaper to collide
    # (bench/bench_sim.py measures both; docs/REPRODUCTION.md the default model on both).
    wheel_collision: Literal["sphere", "cylinder"] = "sphere"

    # What an output does to its joint.  Section 2.2: "the output value of each motor neuron
    # corresponds to the force applied to the corresponding motorized joint".
    # "torque" is that, as printed: output * the joint's *_max_torque, applied as a torque at
    # every physics step (the engine's default velocity motors off), gravity and the joint
    # stops left to the engine, no position hold (sim/motor.py TorqueMotor).
    # "servo" is a DEPARTURE: an output sets a target speed, tracked whatever the load, with a
    # position hold inside the deadband and a stop at the end of the range (sim/motor.py Motor).
    motor: Literal["servo", "torque"] = "servo"

    # --- the servo (motor = "servo"; a departure, see above) ---
    # An output in [-1, 1] sets the joint's target speed to output * max speed, pushed by at most
    # max_force.  So an output of zero holds the joint where it is against gravity.
    arm_max_speed: Annotated[float, Positive] = 3.0  # rad/s, both arm joints
    lift_max_speed: Annotated[float, Positive] = 4.0  # rad/s, torso-shoulder
    wheel_max_speed: Annotated[float, Positive] = 4.0  # rad/s
    arm_max_force: Annotated[float, Positive] = 10.0  # N m
    lift_max_force: Annotated[float, Positive] = 25.0  # N m
    wheel_max_force: Annotated[float, Positive] = 40.0  # N m
    hold_force: Annotated[float, NonNegative] = 80.0  # N m holding the undriven neck and head
    # Commands smaller than this in magnitude are exactly zero (hold), and speed grows from 0
    # at the band's edge, so a network's residue of a few hundredths on an idle joint does not
    # drift it (README, "Readings of silences": the posture error residue).
    deadband: Annotated[float, Range(ge=0, lt=1)] = 0.05
    # Position gains (pybullet's positionGain) of the servo: holding a joint whose command is
    # zero, and tracking the reference of a moving one (0 = a plain velocity motor).
    hold_gain: Annotated[float, NonNegative] = 1.0
    track_gain: Annotated[float, NonNegative] = 0.2

    # --- forces (motor = "torque"; the paper as printed) ---
    # Torque at output +-1, N m.  The lifts carry the whole arm in the vertical plane: holding
    # it level takes ~4.1 N m (0.16 of 25), so gravity is a load the network must learn to
    # carry.  A wheel side's 10 N m rolls the 16.6 kg robot 0.5 m in one action at ~0.3.
    arm_max_torque: Annotated[float, Positive] = 10.0  # shoulder-upper-arm and upper-arm-forearm
    lift_max_torque: Annotated[float, Positive] = 25.0  # torso-shoulder
    wheel_max_torque: Annotated[float, Positive] = 10.0  # each wheel
    # Viscous joint damping (N m s/rad; pybullet jointDamping) and dry joint friction (a
    # zero-speed velocity motor that can push with joint_friction times the joint's max torque,
    # pybullet's idiom for joint friction): the paper's ODE joints give neither, and a geared
    # joint has both.  At 10 % an unpowered lift still falls (gravity is 4.1 N m against
    # 2.5), a held arm does not creep, and an idle wheel is not rolled by the arms' reaction.
    # (2 % and 5 % were measured too: docs/REPRODUCTION.md, "The torque world".)
    arm_joint_damping: Annotated[float, NonNegative] = 0.5
    lift_joint_damping: Annotated[float, NonNegative] = 0.5
    wheel_joint_damping: Annotated[float, NonNegative] = 0.1
    joint_friction: Annotated[float, Range(ge=0, lt=1)] = 0.1  # of each joint's max torque
    # (Under torque the world turns off pybullet's split-impulse position correction, which
    # skips the multibody joint limits: with it a stop pressed by a torque gives by up to
    # 0.13 rad and creeps on; without it the stop holds to 0.01 rad once the joint has arrived,
    # after giving by up to 0.1 rad for a few steps on impact (tests/test_sim_torque.py).
    # The servo never presses into a stop and keeps the engine's default.)

    # The demonstrator's force programs (motor = "torque"; sim/programs.py): each word's
    # reference trajectory is its basic words' joint movements (arm and lift words over the
    # first push_length_arm of the action, into their stops by press_depth; wheel words
    # roll_distance over push_length_wheel of it; every other joint held where it started),
    # tracked once, offline: arms and lifts by computed torque from the body model at
    # program_bandwidth (critically damped), the wheels by a PD law of wheel_program_gain and
    # wheel_program_damping per side.  The torques it applied are the program: an open-loop
    # sequence per word, performed without feedback.
    roll_distance: Annotated[float, NonNegative] = 0.5  # m
    press_depth: Annotated[float, NonNegative] = 0.02  # rad past the stop the reference presses to
    program_bandwidth: Annotated[float, Positive] = 5.0  # Hz
    wheel_program_gain: Annotated[float, NonNegative] = 50.0  # N m per rad of wheel angle
    wheel_program_damping: Annotated[float, NonNegative] = 2.5  # N m s per rad
    # A side's two wheels are linked by a chain (pybullet JOINT_GEAR, 1:1), as a skid-steer's
    # are.  Under torque a wheel that lifts off the floor would otherwise spin freely, and the
    # side's angle (the mean of its two wheels) would stop measuring how far it rolled; the
    # servo's velocity motors keep a side's wheels together without it.
    wheel_chain: bool = True
    # Under torque with wheel_chain: the two sides geared together as well, so that all four
    # wheels turn as one, a READING of section 2.2's wheel pair of outputs, "wheels (same for
    # all four)".  Each side's angle depends on both sides' forces (the base carries one side
    # along with the other), so the imitation rule, which corrects each output by its own
    # side's angle, never corrects how the wheel pair splits its force between the sides; a
    # split that rolls straight alone turns the robot when an arm pushes the box or a lift
    # jolts the base (docs/REPRODUCTION.md).  false: each side its own chain (skid steering).
    wheel_axle: bool = False
    # "push": a wheel word's wheels get one constant torque for the whole action, sized (by
    # bisection, in the world) to roll roll_distance: the one family of programs a network
    # that hears only the word, and so answers with a steady force, can reproduce.  "stroke":
    # its reference rolls along a half-cosine from rest to rest, which a steady force cannot
    # end where it ends (the imitation rule zeroes the mean error, not the final one: the
    # wheels overshoot by ~0.8 rad; docs/REPRODUCTION.md).
    wheel_program: Literal["push", "stroke"] = "push"
    # A READING of section 2.1's "prespecified forces to apply to the motor joints at every
    # time step", which says neither how a word's forces vary over its action nor that they
    # do.  "computed": the tracker's forces above, which change from step to step (the wheels
    # as wheel_program says).  "steady": one constant force per joint per word, the one shape
    # that a network that hears only the word, and so answers with a steady force, can copy
    # (sim/programs.py steady_program): a moved joint's constant is the least that brings it
    # where its reference ends (found by bisection in the world, as the wheels' push is), a
    # held joint's the mean of the forces the tracker held it with.  Every column is
    # constant, wheels included, so wheel_program is not read.
    force_program: Literal["computed", "steady"] = "computed"
    # Under "steady": the share of the action by which a moved arm or lift joint is at its
    # stop (and stays).  A constant force does not slow a joint down before its stop, so the
    # earlier it arrives the harder it hits: at 0.78 or less CHEER's lifts tilt the robot
    # past 10 degrees, from 0.84 to 0.92 GRAB's forearms tip the box away from themselves,
    # and at 1.0 the right forearm ends off it; every criterion of `grounding demo` holds at
    # 0.8-0.82 and at 0.94-0.98 (measured in steps of 0.02).
    steady_arrival: Annotated[float, Share] = 0.96

    # The demonstrator's servo programs (section 2.1 "prespecified forces"; see demonstrator.py):
    # each basic word is one half-sine push of its joints.  Arm and lift words push over the
    # first 70 % of the action, hard enough to reach the joint limit, then hold; wheel words
    # roll one stroke of ~0.5 m over the whole action.
    push_peak_arm: Annotated[float, Command] = 0.8
    push_peak_lift: Annotated[float, Command] = 1.0
    push_peak_wheel: Annotated[float, Command] = 0.8
    push_length_arm: Annotated[float, Share] = 0.7
    push_length_wheel: Annotated[float, Share] = 1.0

    # Friction: rubbery wheels on the floor; a smooth object, so the robot slides it rather
    # than tipping it over when it pushes or drags it.
    wheel_friction: Annotated[float, NonNegative] = 1.0
    ground_friction: Annotated[float, NonNegative] = 1.0
    object_friction: Annotated[float, NonNegative] = 0.15

    # Layout: the two robots side by side along y, far enough apart never to touch (an arm
    # swung fully out reaches ~1.9 m from the centre line).
    robot_spacing: Annotated[float, Range(ge=4)] = 5.0
    # The graspable object: a box on the floor in front of the robot, between its forearms.
    object_size: Size = (0.4, 0.24, 1.1)  # x (depth), y (width), z
    object_mass: Annotated[float, Positive] = 0.5
    # from the robot's centre to the object's centre, along x
    object_distance: Annotated[float, Positive] = 0.595

