"""Acting and learning in the world, one trial at a time.

A `Session` joins the world, the imitator's controller, the demonstrator, the lexicon and a
recorder (learner/records.py: whoever keeps its records; the experiment wires it to a log).
Training, testing and the operator's prompt all act through it, so an action means the same
thing (and is logged the same way) whoever asked for it.  An action is one call into
the world's step backend (sim/stepio/), which runs the controller's step kernel
(learner/controller.py) beside the demonstrator; what the steps leave is the action's trace
(learner/action.py), scored here and handed to the recorder.  Fig. 3's grounding transfer is
a procedure of such actions (learner/transfer.py).

The order inside a control step follows section 2.2: the network computes its output for the
word heard; the imitation algorithm (or the recorded teaching input of a transfer) gives the
target from the angles the robots have now; the output goes to the motors; backprop corrects
the weights; then physics advances.  A step's record holds the angles *after* its physics
step, so the record of step 100 is the final posture the paper scores.
"""

from __future__ import annotations

import numpy as np

from grounding.config.experiment import ExperimentConfig
from grounding.core.errors import GroundingError
from grounding.sim.motor import command_error
from grounding.sim.perform import ActionSummary, Demonstrator, Recording, summarise
from grounding.sim.stepio.base import ActionRun, Poses
from grounding.sim.world import World

from . import transfer
from .action import COL_OUT, COL_PE, COL_X, COL_Y, ActionBuffer, ActionScore, TrialContext
from .curriculum import Trial
from .lexicon import Lexicon
from .network import Network
from .records import ActionRecord, NoRecorder, Recorder, TrialRecord
from .recurrent import controller_for


class TrainingError(GroundingError):
    """Training cannot go on, e.g. a weight became NaN; the message says where."""


class Session:
    """``recorder``: whoever keeps the session's records (None: nobody; its ``steps`` says
    whether it keeps the steps' too).
    ``keep_actions``: keep both robots' last action as Recordings (``last_demonstration``,
    ``last_imitation``), for whoever reports what they did (the operator).
    ``transfer_learns``: what a transfer trial changes, "all" or "word_input" (None: the
    config's ``curriculum.transfer_learns``; the operator passes its ``talk`` one).
    ``start_words``: described words whose input column starts from their defining words' at
    their first transfer trial (``unstarted``; None: every described word of the lexicon if
    ``curriculum.new_word_start`` says so, else none)."""

    def __init__(self, world: World, network: Network, lexicon: Lexicon,
                 config: ExperimentConfig, recorder: Recorder | None = None,
                 first_step: int = 0, keep_actions: bool = False,
                 transfer_learns: str | None = None, start_words: set[str] | None = None):
        self.world = world
        self.net = network
        self.controller = controller_for(network, config.imitation)
        self.lexicon = lexicon
        self.config = config
        self.recorder = recorder or NoRecorder()
        self.log_steps = self.recorder.steps
        self.step = first_step
        self.steps_per_action = config.curriculum.steps_per_action
        self.demonstrator = Demonstrator(world, self.steps_per_action)
        self.rest = None  # both robots at rest, read once (learner/transfer.py at_rest)
        # The recording the last action replayed (None: the demonstrator acted live), for
        # whoever reports what it did: the world itself holds it asleep at its start.
        self.last_demonstration: Recording | None = None
        self.keep_actions = keep_actions
        self.last_imitation: Recording | None = None
        self.transfer_learns = transfer_learns or config.curriculum.transfer_learns
        if start_words is None and config.curriculum.new_word_start == "defining_words":
            start_words = {w.name for w in lexicon.words.values() if w.parts}
        self.unstarted = set(start_words or ())

    def __enter__(self) -> Session:
        return self

    def __exit__(self, *exc) -> None:
        # what the recorder holds, whatever ended the session: the log up to there is kept
        self.recorder.flush()

    def program(self, word: str) -> np.ndarray:
        """The demonstrator's program for any word of the lexicon (composites combine)."""
        return self.demonstrator.program(word, self.lexicon.segments(word))

    # ------------------------------------------------------------ one action
    def act(self, ctx: TrialContext, unit: int, demo_word: str, phase: str, lr: float,
            teacher, cycle: int = 0, word_input: bool = False) -> ActionScore:
        """One action of the imitator on input ``unit`` beside the demonstrator performing
        ``demo_word``.  ``teacher``: None (no learning), "imitate", or a recorded target per
        step (grounding transfer, whose ``cycle`` the log records).  ``word_input``: a
        recorded target learns on ``unit``'s input column alone."""
        parts = self.lexicon.segments(demo_word)
        demonstration = self.demonstrator.demonstration(demo_word, parts)
        self.last_demonstration = self.demonstrator.recording(demo_word, parts)
        lr = lr if teacher is not None and lr > 0 else 0.0
        action = ActionBuffer(demonstration.steps, self.controller.n_hidden)
        kernel = self.controller.kernel(action.a, unit, lr, teacher, word_input)
        poses = Poses.rows(demonstration) if self.log_steps or self.keep_actions else None
        run = self.world.step_io.run_action(kernel, demonstration, poses,
                                            keep=self.keep_actions)
        self.emit(action, run.steps, ctx, phase, unit, cycle, lr, poses)
        if run.refused:
            self._refused(ctx, action, run.steps)
        if run.error is not None:
            raise run.error
        self._check_physics(ctx, action, run.steps)
        if self.keep_actions:
            self._keep(action, run, poses)
        return action.score()

    def emit(self, action: ActionBuffer, rows: int, ctx: TrialContext, phase: str, unit: int,
             cycle: int, lr: float, poses: Poses | None) -> None:
        """The first ``rows`` steps of ``action`` to the recorder (when it keeps steps)."""
        if self.log_steps and rows:
            self.recorder.action(ActionRecord(action.a, action.columns, rows, self.step,
                                              ctx.stage, ctx.epoch, ctx.trial, phase, unit,
                                              cycle, lr, poses))
        self.step += rows

    def trial_record(self, ctx: TrialContext, phase: str, first_step: int,
                     score: ActionScore) -> None:
        self.recorder.trial(TrialRecord(ctx.stage, ctx.epoch, ctx.trial,
                                        self.lexicon.words[ctx.word].unit, phase, first_step,
                                        self.step - first_step, score.final, score.average))

    # ------------------------------------------------------------ what went wrong
    @staticmethod
    def _check_physics(ctx: TrialContext, action: ActionBuffer, rows: int) -> None:
        """A NaN angle comes from the physics, never from a weight (the motors refuse a NaN
        command), so it is named as such, not blamed on the network."""
        pe = action.a[1:rows + 1, COL_PE]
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
        self.check_finite(ctx)  # else a NaN weight is the only way to get here
        raise command_error(action.a[t + 1, COL_OUT:COL_OUT + 8])

    def check_finite(self, ctx: TrialContext) -> None:
        if not self.controller.finite():
            raise TrainingError(f"a weight became NaN in stage {ctx.stage}, epoch {ctx.epoch}, "
                                f"while learning {ctx.word}; the log up to there is kept")

    # ------------------------------------------------------------ what the robots did
    def _keep(self, action: ActionBuffer, run: ActionRun, poses: Poses) -> None:
        """Both robots' action as Recordings (the replayed demonstrator's is its own)."""
        n, start, touching = action.steps, run.start, run.touching

        def tuples(rows: np.ndarray) -> list[tuple[float, ...]]:
            return [tuple(r) for r in rows[:n].tolist()]

        self.last_imitation = Recording(action.a[0, COL_Y:COL_Y + 8].tolist(),
                                        action.column(COL_Y, n).tolist(),
                                        tuples(poses.imitator_base),
                                        tuples(poses.imitator_object), start[1], start[3],
                                        touching[1])
        if self.last_demonstration is None:
            self.last_demonstration = Recording(action.a[0, COL_X:COL_X + 8].tolist(),
                                                action.column(COL_X, n).tolist(),
                                                tuples(poses.demonstrator_base),
                                                tuples(poses.demonstrator_object), start[0],
                                                start[2], touching[0])

    def summary(self, role: int) -> ActionSummary:
        """What robot ``role`` (0 the demonstrator, 1 the imitator) did in the last action, as
        `grounding demo` measures it (needs ``keep_actions``)."""
        return summarise(self.last_demonstration if role == 0 else self.last_imitation)

    # ------------------------------------------------------------ trials
    def imitate(self, ctx: TrialContext, lr: float) -> ActionScore:
        """A basic word learned by watching the demonstrator (BG, and rehearsal in HG)."""
        first = self.step
        unit = self.lexicon.words[ctx.word].unit
        score = self.act(ctx, unit, ctx.word, "imitate", lr, "imitate")
        self.trial_record(ctx, "imitate", first, score)
        self.check_finite(ctx)
        return score

    def transfer(self, ctx: TrialContext, lr: float) -> ActionScore:
        """A described word learned by grounding transfer (Fig. 3: learner/transfer.py)."""
        return transfer.transfer_trial(self, ctx, lr)

    def test(self, ctx: TrialContext) -> ActionScore:
        """A word by name alone: no teacher, no learning."""
        first = self.step
        unit = self.lexicon.words[ctx.word].unit
        score = self.act(ctx, unit, ctx.word, "test", 0.0, None)
        self.trial_record(ctx, "test", first, score)
        return score

    def trial(self, trial: Trial, lr: float) -> ActionScore:
        """One trial of a curriculum (or of a teaching at the prompt), as its kind says."""
        ctx = TrialContext(trial.stage, trial.epoch, trial.index, trial.word)
        if trial.kind == "imitate":
            return self.imitate(ctx, lr)
        if trial.kind == "transfer":
            return self.transfer(ctx, lr)
        return self.test(ctx)

