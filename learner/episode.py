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

import numpy as np

from grounding.core.errors import GroundingError
from grounding.core.names import Word
from grounding.logging.schema import PHASE_CODE, STAGE_CODE
from grounding.logging.sink import StepSink
from grounding.sim import direct as sim_direct
from grounding.sim import kernels as sim_kernels
from grounding.sim.motor import command_error
from grounding.sim.perform import ActionSummary, Recording, record, summarise
from grounding.sim.programs import program_for
from grounding.sim.world import World

from . import kernels
from .action import ActionBuffer, ActionScore, TrialContext
from .config import ExperimentConfig
from .curriculum import Trial
from .lexicon import Lexicon
from .network import Network
from .step_batch import StepBatch
from .transfer import drives, joint_map_masks, merge, start_from_definition


class TrainingError(GroundingError):
    """Training cannot go on, e.g. a weight became NaN; the message says where."""

class Session:
    """``keep_actions``: keep both robots' last action as Recordings (``last_demonstration``,
    ``last_imitation``), for whoever reports what they did (the operator).
    ``transfer_learns``: what a transfer trial changes, "all" or "word_input" (None: the
    config's ``curriculum.transfer_learns``; the operator passes its ``talk`` one).
    ``start_words``: described words whose input column starts from their defining words' at
    their first transfer trial (``unstarted``; None: every described word of the lexicon if
    ``curriculum.new_word_start`` says so, else none)."""

    def __init__(self, world: World, network: Network, lexicon: Lexicon,
                 config: ExperimentConfig, sink: StepSink, log_steps: bool = True,
                 first_step: int = 0, keep_actions: bool = False,
                 transfer_learns: str | None = None, start_words: set[str] | None = None):
        self.world = world
        self.net = network
        self.lexicon = lexicon
        self.config = config
        self.sink = sink
        self.batch = StepBatch(sink)  # the records of the actions not yet handed to the sink
        self.log_steps = log_steps
        self.step = first_step
        self.steps_per_action = config.curriculum.steps_per_action
        self._dt_ns = int(round(config.sim.time_step * 1e9))
        self._programs: dict[str, np.ndarray] = {}
        self._replay = config.sim.demonstrator_replay
        self._recordings: dict[str, Recording] = {}
        self._replay_arrays: dict[str, tuple[np.ndarray, ...]] = {}
        self._rest: tuple[np.ndarray, list[np.ndarray]] | None = None
        # The recording the last action replayed (None: the demonstrator acted live), for
        # whoever reports what it did: the world itself holds it asleep at its start.
        self.last_demonstration: Recording | None = None
        self.keep_actions = keep_actions
        self.last_imitation: Recording | None = None
        self.transfer_learns = transfer_learns or config.curriculum.transfer_learns
        if start_words is None and config.curriculum.new_word_start == "defining_words":
            start_words = {w.name for w in lexicon.words.values() if w.parts}
        self.unstarted = set(start_words or ())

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

    def _emit(self, action: ActionBuffer, rows: int, ctx: TrialContext, phase: str, unit: int,
              cycle: int, lr: float, demonstrator_poses) -> None:
        if self.log_steps and rows:
            steps, times = self.batch.rows(rows)
            action.fill(steps, times, self._dt_ns, self.step, ctx, phase, unit, cycle, lr,
                        demonstrator_poses)
            self.batch.added()
        self.step += rows

    def _trial_record(self, ctx: TrialContext, phase: str, first_step: int,
                      score: ActionScore) -> None:
        values = {"stage": STAGE_CODE[ctx.stage], "epoch": ctx.epoch, "trial": ctx.trial,
                  "word": self.lexicon.words[ctx.word].unit, "phase": PHASE_CODE[phase],
                  "first_step": first_step, "n_steps": self.step - first_step,
                  "final_posture_error": score.final, "average_posture_error": score.average}
        self.batch.trial(values, self.step * self._dt_ns)

    def __enter__(self) -> Session:
        return self

    def __exit__(self, *exc) -> None:
        # the records the batch holds, whatever ended the session: the log up to there is kept
        self.batch.flush()

    @staticmethod
    def _check_physics(ctx: TrialContext, action: ActionBuffer, rows: int) -> None:
        """A NaN angle comes from the physics, never from a weight (the motors refuse a NaN
        command), so it is named as such, not blamed on the network."""
        pe = action.a[1:rows + 1, kernels.COL_PE]
        if np.isfinite(pe).all():
            return
        t = int(np.flatnonzero(~np.isfinite(pe))[0])
        raise TrainingError(f"the physics gave a non-finite joint angle at step {t} of the "
                            f"action in stage {ctx.stage}, epoch {ctx.epoch}, while performing "
                            f"{ctx.word}: the simulation became unstable (check the [sim] "
                            "values), not the network; the log up to there is kept")

    def _refused(self, ctx: TrialContext, action: ActionBuffer, t: int):
        """Step ``t``'s output was not a valid command: say why, from what went wrong first."""
        self._check_physics(ctx, action, t)  # NaN angles made NaN targets, then weights
        self._check_finite(ctx)  # else a NaN weight is the only way to get here
        raise command_error(action.a[t + 1, kernels.COL_OUT:kernels.COL_OUT + 8])

    def _check_finite(self, ctx: TrialContext) -> None:
        if not self.net.finite():
            raise TrainingError(f"a weight became NaN in stage {ctx.stage}, epoch {ctx.epoch}, "
                                f"while learning {ctx.word}; the log up to there is kept")

    # ------------------------------------------------------------ the action loop
    def _replayed(self, word: str, replay: Recording) -> tuple[np.ndarray, ...]:
        """A recording's angles and the demonstrator's base and object poses, as arrays."""
        if word not in self._replay_arrays:
            self._replay_arrays[word] = (np.array(replay.angles), np.array(replay.base),
                                         np.array(replay.object))
        return self._replay_arrays[word]

    def _act(self, ctx: TrialContext, unit: int, demo_word: str, phase: str, lr: float,
             teacher, cycle: int = 0, word_input: bool = False) -> ActionScore:
        """One action of the imitator on input ``unit`` beside the demonstrator performing
        ``demo_word``.  ``teacher``: None (no learning), "imitate", or a recorded target per
        step (grounding transfer, whose ``cycle`` the log records).  ``word_input``: a
        recorded target learns on ``unit``'s input column alone.

        Each step: the compiled control step (learner/kernels.py), the imitator's motor
        commands out, physics, the imitator's joints read back; the demonstrator's angles are
        its recording's, or (performing live) read from the world too.
        """
        world, net = self.world, self.net
        program = self.program(demo_word)
        replay = self._recording(demo_word, program)
        self.last_demonstration = replay
        n = len(program)
        poses = self.log_steps or self.keep_actions
        action = ActionBuffer(n, net.n_hidden, poses)
        a = action.a
        learn = teacher is not None and lr > 0
        mode = (kernels.NO_TEACHER if teacher is None else
                kernels.IMITATE if isinstance(teacher, str) else
                kernels.RECORDED_INPUT if word_input else kernels.RECORDED)
        if mode == kernels.NO_TEACHER:
            a[1:, kernels.COL_TARGET:kernels.COL_TARGET + 8] = math.nan
        elif mode != kernels.IMITATE:
            a[1:, kernels.COL_TARGET:kernels.COL_TARGET + 8] = teacher
        world.reset()
        if replay is not None:
            world.pause(0)  # the solver skips the demonstrator; its recording stands in
            angles, demo_base, demo_object = self._replayed(demo_word, replay)
            a[0, kernels.COL_X:kernels.COL_X + 8] = replay.start
            a[1:, kernels.COL_X:kernels.COL_X + 8] = angles
            live = None
        else:
            world.read(0, a[0, kernels.COL_X:kernels.COL_X + 8])
            demo_base, demo_object = [], []
            changed = np.ones(n, dtype=bool)  # the demonstrator's commands, sent on change
            changed[1:] = np.any(program[1:] != program[:-1], axis=1)
            live = changed.tolist()
        world.read(1, a[0, kernels.COL_Y:kernels.COL_Y + 8])
        start = (world.poses(), a[0, :8].tolist(), a[0, 8:16].tolist()) \
            if self.keep_actions else None
        state, motor = world.motor_state[1], world.motor
        imitation = self.config.imitation
        fpar = np.array([imitation.alpha, imitation.beta, lr if learn else 0.0,
                         motor.deadband, motor.scale, motor.dt, motor.hold_gain,
                         motor.track_gain, *world.start_angles[1]])
        ipar = np.array([unit, mode, int(imitation.clamp_target), int(world.torque),
                         *world.readout_pairs[0], *world.readout_pairs[1]], dtype=np.int64)
        args = (net.w_in_t, net.b_h, net.w_out, net.b_o, net.links, net.n_links, net.back, a,
                motor.spread, motor.table, state, fpar, ipar)
        step = kernels.control_step
        done = whole = 0  # steps whose physics ran; steps whose every reading was taken too
        direct = world.direct_io(1) if live is None else None
        try:
            if direct is not None:  # the default: the whole action compiled (sim/direct.py)
                if poses:
                    action.base, action.object = np.empty((n, 7)), np.empty((n, 7))
                rows = (action.base, action.object) if poses else (np.empty((n, 0)),) * 2
                done, code = kernels.action_loop(n, *args, *direct.args(), *rows)
                if code == kernels.REFUSED:
                    self._refused(ctx, action, done)
                if code:
                    raise sim_direct.failure(code)
            elif live is None:  # the imitator alone in the solver, through pybullet's Python
                io = world.stepper(1, action.base if poses else None,
                                   action.object if poses else None)
                for t in range(n):
                    if not step(t, *args):
                        self._refused(ctx, action, t)
                    io()
                    done = t + 1
            else:
                for t in range(n):
                    if not step(t, *args):
                        self._refused(ctx, action, t)
                    world.send(1)
                    if live[t]:
                        world.command(0, program[t])
                    world.step()
                    world.read_joints(1)
                    done = t + 1
                    world.read(0, a[t + 1, kernels.COL_X:kernels.COL_X + 8])
                    if poses:
                        demo_base.append(world.pose_tuple(world.robots[0]))
                        demo_object.append(world.pose_tuple(world.objects[0]))
                        action.base.extend(world.pose_tuple(world.robots[1]))
                        action.object.extend(world.pose_tuple(world.objects[1]))
                    whole = t + 1
            if direct is None:
                step(n, *args)  # the end of the last step: its readout and posture error
        except Exception:
            if done:  # keep the steps that did happen, for whoever debugs this
                if live is not None and whole < done:
                    self._unread(action, done, demo_base, demo_object, poses)
                self._finish_row(action, done)
                self._emit(action, done, ctx, phase, unit, cycle, lr if learn else 0.0,
                           (np.array(demo_base), np.array(demo_object)))
            raise
        self._emit(action, n, ctx, phase, unit, cycle, lr if learn else 0.0,
                   (np.asarray(demo_base), np.asarray(demo_object)))
        self._check_physics(ctx, action, n)
        if start is not None:
            self._keep(action, start, replay, demo_base, demo_object)
        return action.score()

    @staticmethod
    def _unread(action: ActionBuffer, done: int, demo_base: list, demo_object: list,
                poses: bool) -> None:
        """A live step cut off after its physics, while the world was read: its demonstrator
        angles and both robots' poses are logged as unknown (NaN), so the kept steps line up
        and the error that cut it off is the one raised."""
        action.a[done, kernels.COL_X:kernels.COL_X + 8] = math.nan
        if poses:
            unknown = (math.nan,) * 7
            for rows in (demo_base, demo_object):
                del rows[done - 1:]
                rows.append(unknown)
            for flat in (action.base, action.object):
                del flat[7 * (done - 1):]
                flat.extend(unknown)

    def _finish_row(self, action: ActionBuffer, row: int) -> None:
        """What the next control step would have done first: row ``row``'s imitator angles
        and posture error from the last joint readout (for a loop cut short)."""
        w, a = self.world, action.a
        first, second = w.readout_pairs
        sim_kernels.readout(w.motor_state[1][sim_kernels.CURRENT], first, second,
                            w.start_angles[1], a[row, kernels.COL_Y:kernels.COL_Y + 8])
        a[row, kernels.COL_PE] = kernels.rms(a[row, kernels.COL_X:kernels.COL_X + 8],
                                         a[row, kernels.COL_Y:kernels.COL_Y + 8])

    def _keep(self, action: ActionBuffer, start: tuple, replay: Recording | None,
              demo_base: list, demo_object: list) -> None:
        """Both robots' action as Recordings (the replayed demonstrator's is its own)."""
        poses, x0, y0 = start
        w = self.world
        n = action.steps
        touching = {role: {side: w.contact(role, f"forearm_{side}") for side in
                           ("left", "right")} for role in (0, 1)}
        def tuples(flat: list[float]) -> list[tuple[float, ...]]:
            return [tuple(r) for r in action.pose_rows(flat, n).tolist()]

        self.last_imitation = Recording(y0, action.column(kernels.COL_Y, n).tolist(),
                                        tuples(action.base), tuples(action.object), poses[1],
                                        poses[3], touching[1])
        if replay is None:
            self.last_demonstration = Recording(x0, action.column(kernels.COL_X, n).tolist(),
                                                list(demo_base), list(demo_object), poses[0],
                                                poses[2], touching[0])

    def summary(self, role: int) -> ActionSummary:
        """What robot ``role`` (0 the demonstrator, 1 the imitator) did in the last action, as
        `grounding demo` measures it (needs ``keep_actions``)."""
        return summarise(self.last_demonstration if role == 0 else self.last_imitation)

    def _recall(self, ctx: TrialContext, unit: int, cycle: int) -> np.ndarray:
        """Fig. 3's first phase: the defining word's output, recorded for the action's steps
        without moving and without learning.  With no learning the network's output is the
        same at every step, so one forward pass serves them all; returns (steps, 8).  Nothing
        moves, so every logged row holds the robots at rest after a reset (``_at_rest``)."""
        h, o = self.net.forward(unit)
        n = self.steps_per_action
        if self.log_steps:
            row, still = self._at_rest()
            action = ActionBuffer(n, self.net.n_hidden, poses=True)
            a = action.a
            a[:, :kernels.COL_OUT] = row
            a[1:, kernels.COL_OUT:kernels.COL_OUT + 8] = o
            a[1:, kernels.COL_TARGET:kernels.COL_TARGET + 8] = math.nan
            a[1:, kernels.COL_PE] = math.nan
            a[1:, kernels.COL_HIDDEN:] = h
            action.base, action.object = still[1], still[3]
            self._emit(action, n, ctx, "recall", unit, cycle, 0.0, (still[0], still[2]))
        else:
            self.step += n
        return np.tile(np.array(o), (n, 1))

    def _at_rest(self) -> tuple[np.ndarray, list[np.ndarray]]:
        """Both robots' 8 angles (demonstrator, imitator) and the four poses after a reset,
        each pose as the (steps, 7) rows of an action that holds it: the same every time (the
        reset is exact), so read once."""
        if self._rest is None:
            w = self.world
            w.reset()
            row = np.empty(kernels.COL_OUT)
            w.read(0, row[kernels.COL_X:kernels.COL_X + 8])
            w.read(1, row[kernels.COL_Y:kernels.COL_Y + 8])
            self._rest = (row, [np.broadcast_to(np.array(pose), (self.steps_per_action, 7))
                                for pose in w.poses()])
        return self._rest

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
        if word.name in self.unstarted:
            self.unstarted.discard(word.name)
            start_from_definition(self.net, self.lexicon, word)
        mode = self.config.curriculum.transfer
        own = self.transfer_learns == "word_input"
        if mode == "sequential":
            score = None
            taught = self._taught(word, parts)
            for cycle, part in enumerate(parts):
                record = self._recall(ctx, part.unit, cycle)
                if taught is not None:
                    record[:, ~taught[cycle]] = math.nan  # not this cycle's to teach
                score = self._act(ctx, word.unit, word.name, "transfer", lr, record, cycle,
                                  word_input=own)
        else:
            records = [self._recall(ctx, part.unit, cycle) for cycle, part in enumerate(parts)]
            score = self._act(ctx, word.unit, word.name, "transfer", lr, merge(records),
                              word_input=own)
        self._trial_record(ctx, "transfer", first, score)
        self._check_finite(ctx)
        return score

    def _taught(self, word: Word, parts: list[Word]) -> np.ndarray | None:
        """Which outputs each of Fig. 3's cycles teaches (``curriculum.cycle_teaches``), a
        (cycles, outputs) mask, or None for all of them.  Decided once, before the first
        cycle, from a recall (a forward pass, nothing learned) of each defining word and, for
        "driven", of every other word the agent knows of a lower level than ``word``."""
        rule = self.config.curriculum.cycle_teaches
        if rule == "all":
            return None
        if rule == "joint_map":
            return joint_map_masks(self.lexicon, word)
        recall = [self.net.forward(p.unit)[1] for p in parts]
        known = [] if rule == "strongest" else [
            self.net.forward(w.unit)[1] for w in self.lexicon.words.values()
            if w.level < word.level and w.name not in word.parts]
        return drives(np.array(recall), np.array(known))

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
