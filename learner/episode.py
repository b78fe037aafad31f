"""Acting and learning in the world, one action at a time: the hot loop.

A `Session` joins the world, the imitator's network, the lexicon and a step sink.  Training,
testing and the operator's prompt all act through it, so an action means the same thing (and
is logged the same way) whoever asked for it.

The order inside a control step follows section 2.2: the network computes its output for the
word heard; the imitation algorithm (or the recorded teaching input of a transfer) gives the
target from the angles the robots have now; the output goes to the motors; backprop corrects
the weights; then physics advances.  A step's record holds the angles *after* its physics
step, so the record of step 100 is the final posture the paper scores.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from grounding.core.errors import GroundingError
from grounding.logging.schema import PHASE_CODE, STAGE_CODE, empty_steps, empty_trials
from grounding.logging.sink import StepSink
from grounding.sim.motor import MotorCommandError
from grounding.sim.perform import ActionSummary, Recording, record, summarise
from grounding.sim.programs import program_for
from grounding.sim.world import World

from .config import ExperimentConfig
from .curriculum import Trial
from .imitation import imitation_target
from .lexicon import Lexicon
from .network import Network

NAN8 = [math.nan] * 8


class TrainingError(GroundingError):
    """Training cannot go on, e.g. a weight became NaN; the message says where."""


@dataclass
class ActionScore:
    """What the paper measures of one action (section 3)."""

    final: float  # RMS posture error at the last step, rad
    average: float  # RMS posture error averaged over the steps
    final_joint_errors: list[float]  # demonstrator - imitator per joint at the last step

    def success(self, tolerance: float) -> bool:
        """Executed successfully: every joint within ``tolerance`` rad of the demonstrator's
        at the action's last step (the paper does not define success; README)."""
        return all(abs(e) <= tolerance for e in self.final_joint_errors)


@dataclass
class TrialContext:
    stage: str
    epoch: int
    trial: int
    word: str


class _Recorder:
    """Per-step values of one action, kept as Python lists and turned into one STEP_DTYPE
    block at the end (a structured-row write per step would cost more than the network)."""

    def __init__(self, poses: bool):
        self.poses = poses
        self.x, self.y, self.o, self.t, self.h, self.pe, self.pose = [], [], [], [], [], [], []

    def add(self, x, y, o, target, h, pe, pose) -> None:
        self.x.append(x)
        self.y.append(y)
        self.o.append(o)
        self.t.append(target)
        self.h.append(h)
        self.pe.append(pe)
        if self.poses:
            self.pose.append(pose)

    def block(self, first_step: int, ctx: TrialContext, phase: str, unit: int, cycle: int,
              lr: float) -> np.ndarray:
        n = len(self.x)
        b = empty_steps(n)
        b["step"] = np.arange(first_step, first_step + n)
        b["stage"] = STAGE_CODE[ctx.stage]
        b["epoch"] = ctx.epoch
        b["trial"] = ctx.trial
        b["trial_step"] = np.arange(n)
        b["phase"] = PHASE_CODE[phase]
        b["word"] = unit
        b["cycle"] = cycle
        b["demonstrator_angles"] = self.x
        b["imitator_angles"] = self.y
        out = np.array(self.o, dtype=np.float64)
        target = np.array(self.t, dtype=np.float64)
        b["output"] = out
        b["target"] = target
        b["hidden"] = self.h
        b["error"] = target - out
        b["posture_error"] = self.pe
        b["learning_rate"] = lr
        if self.poses:
            pose = np.array(self.pose)
            b["demonstrator_base_pose"] = pose[:, 0]
            b["imitator_base_pose"] = pose[:, 1]
            b["demonstrator_object_pose"] = pose[:, 2]
            b["imitator_object_pose"] = pose[:, 3]
        return b


def _rms(x: list[float], y: list[float]) -> float:
    return math.sqrt(sum([(a - b) * (a - b) for a, b in zip(x, y, strict=True)]) / len(x))


class Session:
    """``keep_actions``: keep both robots' last action as Recordings (``last_demonstration``,
    ``last_imitation``), for whoever reports what they did (the operator)."""

    def __init__(self, world: World, network: Network, lexicon: Lexicon,
                 config: ExperimentConfig, sink: StepSink, log_steps: bool = True,
                 first_step: int = 0, keep_actions: bool = False):
        self.world = world
        self.net = network
        self.lexicon = lexicon
        self.config = config
        self.sink = sink
        self.log_steps = log_steps
        self.step = first_step
        self.steps_per_action = config.curriculum.steps_per_action
        self._dt_ns = int(round(config.sim.time_step * 1e9))
        self._programs: dict[str, np.ndarray] = {}
        self._replay = config.sim.demonstrator_replay
        self._recordings: dict[str, Recording] = {}
        # The recording the last action replayed (None: the demonstrator acted live), for
        # whoever reports what it did: the world itself holds it asleep at its start.
        self.last_demonstration: Recording | None = None
        self.keep_actions = keep_actions
        self.last_imitation: Recording | None = None

    # ------------------------------------------------------------ helpers
    def program(self, word: str) -> np.ndarray:
        """The demonstrator's program for any word of the lexicon (composites combine)."""
        if word not in self._programs:
            self._programs[word] = program_for(self.world, self.lexicon.basic_parts(word),
                                               self.steps_per_action)
        return self._programs[word]

    def _recording(self, word: str, program: np.ndarray) -> Recording | None:
        """The demonstrator's recorded performance of ``word`` (made alone, the first time
        the word is needed), or None when it performs live (``sim.demonstrator_replay``)."""
        if not self._replay:
            return None
        if word not in self._recordings:
            self._recordings[word] = record(self.world, 0, program)
        return self._recordings[word]

    def _emit(self, rec: _Recorder, ctx: TrialContext, phase: str, unit: int, cycle: int,
              lr: float) -> None:
        n = len(rec.x)
        if self.log_steps:
            block = rec.block(self.step, ctx, phase, unit, cycle, lr)
            times = (np.arange(self.step, self.step + n, dtype=np.int64) + 1) * self._dt_ns
            self.sink.write_steps(block, times)
        self.step += n

    def _trial_record(self, ctx: TrialContext, phase: str, first_step: int,
                      score: ActionScore) -> None:
        row = empty_trials(1)
        row["stage"] = STAGE_CODE[ctx.stage]
        row["epoch"] = ctx.epoch
        row["trial"] = ctx.trial
        row["word"] = self.lexicon.words[ctx.word].unit
        row["phase"] = PHASE_CODE[phase]
        row["first_step"] = first_step
        row["n_steps"] = self.step - first_step
        row["final_posture_error"] = score.final
        row["average_posture_error"] = score.average
        self.sink.write_trial(row[0], self.step * self._dt_ns)

    @staticmethod
    def _check_physics(ctx: TrialContext, rec: _Recorder) -> None:
        """A NaN angle comes from the physics, never from a weight (the motors refuse a NaN
        command), so it is named as such, not blamed on the network."""
        if math.isfinite(sum(rec.pe)):
            return
        t = next(i for i, v in enumerate(rec.pe) if not math.isfinite(v))
        raise TrainingError(f"the physics gave a non-finite joint angle at step {t} of the "
                            f"action in stage {ctx.stage}, epoch {ctx.epoch}, while performing "
                            f"{ctx.word}: the simulation became unstable (check the [sim] "
                            "values), not the network; the log up to there is kept")

    def _check_finite(self, ctx: TrialContext) -> None:
        if not self.net.finite():
            raise TrainingError(f"a weight became NaN in stage {ctx.stage}, epoch {ctx.epoch}, "
                                f"while learning {ctx.word}; the log up to there is kept")

    # ------------------------------------------------------------ the action loop
    def _act(self, ctx: TrialContext, unit: int, demo_word: str, phase: str, lr: float,
             teacher) -> ActionScore:
        """One action of the imitator on input ``unit`` beside the demonstrator performing
        ``demo_word``.  ``teacher``: None (no learning), "imitate", or a recorded target per
        step (grounding transfer)."""
        world, net = self.world, self.net
        alpha, beta = self.config.imitation.alpha, self.config.imitation.beta
        clamp = self.config.imitation.clamp_target
        program = self.program(demo_word)
        replay = self._recording(demo_word, program)
        self.last_demonstration = replay
        if replay is None:  # the demonstrator's commands, sent only when they change
            changed = np.ones(len(program), dtype=bool)
            changed[1:] = np.any(program[1:] != program[:-1], axis=1)
            changed, rows = changed.tolist(), program.tolist()  # Python values, hot path
        rec = _Recorder(poses=self.log_steps or self.keep_actions)
        imitator_base, imitator_object = world.robots[1], world.objects[1]
        world.reset()
        if replay is not None:
            world.pause(0)  # the solver skips the demonstrator; its recording stands in
            x = replay.start
        else:
            x = world.angles_list(0)
        y = world.angles_list(1)
        start = (world.poses(), x, y) if self.keep_actions else None
        learn = teacher is not None and lr > 0
        try:
            for t in range(len(program)):
                h, o = net.forward(unit)
                if teacher is None:
                    target = NAN8
                elif teacher == "imitate":
                    target = imitation_target(o, x, y, alpha, beta, clamp)
                else:
                    target = teacher[t]
                try:
                    world.command(1, o)
                except MotorCommandError:
                    self._check_physics(ctx, rec)  # NaN angles made NaN targets, then weights
                    self._check_finite(ctx)  # else a NaN weight is the only way to get here
                    raise
                if replay is None and changed[t]:
                    world.command(0, rows[t])
                if learn:
                    net.backward(unit, h, o, target, lr)
                world.step()
                y = world.angles_list(1)
                pose = None
                if replay is not None:
                    x = replay.angles[t]
                    if rec.poses:  # the sleeping demonstrator's own poses are stale
                        pose = [replay.base[t], world.pose_tuple(imitator_base),
                                replay.object[t], world.pose_tuple(imitator_object)]
                else:
                    x = world.angles_list(0)
                    if rec.poses:
                        pose = world.poses()
                rec.add(x, y, o, target, h, _rms(x, y), pose)
        except Exception:
            if rec.x:  # keep the steps that did happen, for whoever debugs this
                self._emit(rec, ctx, phase, unit, 0, lr if learn else 0.0)
            raise
        self._emit(rec, ctx, phase, unit, 0, lr if learn else 0.0)
        self._check_physics(ctx, rec)
        if start is not None:
            self._keep(rec, start, replay)
        pe = rec.pe
        final_err = [a - b for a, b in zip(rec.x[-1], rec.y[-1], strict=True)]
        return ActionScore(pe[-1], sum(pe) / len(pe), final_err)

    def _keep(self, rec: _Recorder, start: tuple, replay: Recording | None) -> None:
        """Both robots' action as Recordings (the replayed demonstrator's is its own)."""
        poses, x0, y0 = start
        w = self.world

        def recording(role: int, first: list[float], angles: list) -> Recording:
            touching = {side: w.contact(role, f"forearm_{side}") for side in ("left", "right")}
            return Recording(first, angles, [p[role] for p in rec.pose],
                             [p[2 + role] for p in rec.pose], poses[role], poses[2 + role],
                             touching)

        self.last_imitation = recording(1, y0, rec.y)
        if replay is None:
            self.last_demonstration = recording(0, x0, rec.x)

    def summary(self, role: int) -> ActionSummary:
        """What robot ``role`` (0 the demonstrator, 1 the imitator) did in the last action, as
        `grounding demo` measures it (needs ``keep_actions``)."""
        return summarise(self.last_demonstration if role == 0 else self.last_imitation)

    def _recall(self, ctx: TrialContext, unit: int, cycle: int) -> list[list[float]]:
        """Fig. 3's first phase: the defining word's output, recorded for the action's steps
        without moving and without learning.  With no learning the network's output is the
        same at every step, so one forward pass serves them all."""
        h, o = self.net.forward(unit)
        n = self.steps_per_action
        if self.log_steps:
            self.world.reset()
            x = self.world.angles_list(0)
            y = self.world.angles_list(1)
            pose = self.world.poses()
            rec = _Recorder(poses=True)
            for _ in range(n):
                rec.add(x, y, o, NAN8, h, math.nan, pose)
            self._emit(rec, ctx, "recall", unit, cycle, 0.0)
        else:
            self.step += n
        return [o] * n

    # ------------------------------------------------------------ trials
    def imitate(self, ctx: TrialContext, lr: float) -> ActionScore:
        """A basic word learned by watching the demonstrator (BG, and rehearsal in HG)."""
        first = self.step
        unit = self.lexicon.words[ctx.word].unit
        score = self._act(ctx, unit, ctx.word, "imitate", lr, "imitate")
        self._trial_record(ctx, "imitate", first, score)
        self._check_finite(ctx)
        return score

    def transfer(self, ctx: TrialContext, lr: float) -> ActionScore:
        """A described word learned by grounding transfer (Fig. 3), never from the
        demonstrator: it performs the word only so that the action can be scored."""
        first = self.step
        word = self.lexicon.words[ctx.word]
        parts = [self.lexicon.words[p] for p in word.parts]
        mode = self.config.curriculum.transfer
        if mode == "sequential":
            score = None
            for cycle, part in enumerate(parts):
                record = self._recall(ctx, part.unit, cycle)
                score = self._act(ctx, word.unit, word.name, "transfer", lr, record)
        else:
            records = [self._recall(ctx, part.unit, cycle) for cycle, part in enumerate(parts)]
            score = self._act(ctx, word.unit, word.name, "transfer", lr, merge(records))
        self._trial_record(ctx, "transfer", first, score)
        self._check_finite(ctx)
        return score

    def test(self, ctx: TrialContext) -> ActionScore:
        """A word by name alone: no teacher, no learning."""
        first = self.step
        unit = self.lexicon.words[ctx.word].unit
        score = self._act(ctx, unit, ctx.word, "test", 0.0, None)
        self._trial_record(ctx, "test", first, score)
        return score

    def trial(self, trial: Trial, lr: float) -> ActionScore:
        """One trial of a curriculum (or of a teaching at the prompt), as its kind says."""
        ctx = TrialContext(trial.stage, trial.epoch, trial.index, trial.word)
        if trial.kind == "imitate":
            return self.imitate(ctx, lr)
        if trial.kind == "transfer":
            return self.transfer(ctx, lr)
        return self.test(ctx)


def merge(records: list[list[list[float]]]) -> list[list[float]]:
    """The Discussion's merge of the motor simulations: each output unit takes its target from
    the defining word that drives it most (largest mean |output| over the recall), judged from
    the agent's own recorded outputs only."""
    arr = np.array(records)  # (words, steps, outputs)
    drive = np.abs(arr).mean(axis=1)  # (words, outputs)
    pick = drive.argmax(axis=0)  # (outputs,)
    merged = arr[pick, :, np.arange(arr.shape[2])].T  # (steps, outputs)
    return merged.tolist()
