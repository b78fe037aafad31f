"""The operator of section 2.3.2: a person who types pidgin English to a trained robot.

Independent of any terminal: `grounding talk` (cli/talk.py) reads the lines and prints the
results; this module loads a run's checkpoint into a world and a `Session`, and turns an
utterance into actions.  A *command* ("GRAB") makes the imitator perform the word beside the
demonstrator, which performs the same word (it knows every word's basic parts), and measures
what moved and how far the imitator's posture is from the demonstrator's.  A *description*
("WAVE is ARMS_UP and MOVE_BACKWARD") defines the word and teaches it by grounding transfer
(talk/teaching.py: by default on the new word's own input weights alone, so that no known word
can be lost); then the new word is tested by its name alone, and every other word again.

Every action goes through the `Session` and so is logged exactly as training is (talk/log.py):
commands and tests under stage TEST, a taught word's epochs under HG1 or HG2 by its level, the
global step going on from where the checkpoint's network stood.

Bad input changes nothing: an utterance is checked whole before anything is learned, and if
teaching fails (a weight became NaN) the network, the lexicon and the random state go back to
what they were before the description.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from grounding.config.experiment import config_from_toml, to_toml
from grounding.core import runfolder
from grounding.core.body import OUTPUT_NAMES
from grounding.core.config import merge
from grounding.core.errors import GroundingError
from grounding.core.files import WriteError
from grounding.core.names import STAGES, TEST, Word
from grounding.core.runfolder import RunFolder
from grounding.learner.action import ActionScore, TrialContext
from grounding.learner.checkpoint import TALK_STAGE, Checkpoint, CheckpointError
from grounding.learner.curriculum import action_length_error, steps_through, taught_through
from grounding.learner.episode import Session, TrainingError
from grounding.learner.lexicon import Command, Description, LexiconError
from grounding.learner.replication import open_world, robot_description
from grounding.logging.sink import NullSink, StepSink
from grounding.logging.step_records import StepRecorder

from .log import TalkLog
from .results import Performance, Teaching
from .teaching import teach

__all__ = ["TALK_STAGE", "Operator", "OperatorError", "Performance", "Teaching",
           "find_checkpoint"]



class OperatorError(GroundingError):
    """Bad operator input that is not an utterance (a path, an option); one line."""


# ---------------------------------------------------------------------- loading
def find_checkpoint(run: str | Path, replication: int = 0, stage: str | None = None) -> Path:
    """The checkpoint a talk starts from: a ``.npz`` given directly, or a run folder's
    ``checkpoints/rep-III-S.npz`` (default: the last stage the replication reached), which
    must lie inside the run folder (a symbolic link out of it is refused)."""
    run = Path(run)
    if run.exists() and not run.is_dir():  # Checkpoint.load refuses what is not a file
        return run
    if not run.is_dir():
        raise OperatorError(f"{run}: no such run folder or checkpoint")
    folder = RunFolder(run)
    have = folder.saved_stages(replication)
    if stage is not None:
        stage = stage.upper()
        if stage not in STAGES:
            raise OperatorError(f"unknown stage {stage}; stages: {', '.join(STAGES)}")
        if stage not in have:
            raise OperatorError(f"{run} has no checkpoint of replication {replication} at stage "
                                f"{stage}" + (f" (it has {', '.join(have)})" if have else ""))
        return _inside(folder, replication, stage)
    if not have:
        raise OperatorError(f"{run} has no checkpoints of replication {replication} "
                            f"(looked for {folder.checkpoint(replication, 'S').name} "
                            "with S one of " + ", ".join(STAGES) + ")")
    return _inside(folder, replication, have[-1])


def _inside(folder: RunFolder, replication: int, stage: str) -> Path:
    path = folder.checkpoint(replication, stage)
    name = str(path.relative_to(folder.path))
    return runfolder.inside(folder.path, name, f"{folder.path}: checkpoint")


def identity_warnings(path: Path, checkpoint: Checkpoint) -> list[str]:
    """What to say when a run folder's checkpoint is another run's (copied into it): its run
    id against the folder's manifest's.  A loose checkpoint (``:save``) is its own."""
    path = Path(path).resolve()
    if path.parent.name != runfolder.CHECKPOINTS:
        return []
    folder = RunFolder.of_checkpoint(path)
    manifest = runfolder.read_manifest(folder.path)
    own = (manifest or {}).get("run_id", "")
    if not own or checkpoint.run_id == own:
        return []
    whose = (f"run {checkpoint.run_id}" if checkpoint.run_id
             else "a run that did not record its id")
    return [f"{path} is not this run folder's own checkpoint: it belongs to {whose}, the "
            f"folder {folder.path} to run {own} (copied in?); talking to it all the same, and "
            "logging into this folder"]


# ---------------------------------------------------------------------- the operator
class Operator:
    """A trained imitator in a world, taking commands and descriptions one at a time.

    ``epochs``: teaching epochs for every description (None: the config's ``hg1_epochs`` for a
    level-1 word, ``hg2_epochs`` for a higher one).  ``log_dir``: where the session's MCAP logs
    go (None: no log).  ``live``: a rerun live view of the session (spawn, connect[=URL] or
    save=FILE.rrd; grounding.logging.rerun.live).  ``talk``: values of the config's ``[talk]``
    table for this session (``{"transfer_learns": "all"}``), over the checkpoint's.
    """

    def __init__(self, checkpoint: Checkpoint, *, source: str = "",
                 log_dir: str | Path | None = None, epochs: int | None = None,
                 live: str | None = None, talk: dict[str, Any] | None = None):
        if epochs is not None and epochs < 0:
            raise OperatorError(f"epochs must be >= 0, got {epochs}")
        self.checkpoint = checkpoint
        self.source = source
        self.config = config_from_toml(checkpoint.config_toml)
        if talk:  # how this session teaches; the trained model stays the checkpoint's
            self.config = merge(self.config, {"talk": talk})
        self.lexicon = checkpoint.lexicon
        self.network = checkpoint.network
        if self.network.n_in != self.lexicon.input_units:
            raise CheckpointError(f"{source or 'checkpoint'}: the network has "
                                  f"{self.network.n_in} input units but its lexicon "
                                  f"{self.lexicon.input_units}")
        self.rng = checkpoint.rng()
        self.epochs = epochs
        if checkpoint.taught is not None:
            self.taught = set(checkpoint.taught)
        else:
            self.taught = taught_through(checkpoint.stage, self.lexicon,
                                         self.config.curriculum)
        self.tolerance = self.config.scoring.success_tolerance
        first = checkpoint.step
        if first is None:
            first = steps_through(checkpoint.stage, self.lexicon, self.config.curriculum)
        self.world = open_world(self.config)
        self.log: TalkLog | None = None
        sink: StepSink = NullSink()
        try:
            if log_dir is not None or live is not None:
                self.log = TalkLog(
                    Path(log_dir) if log_dir is not None else None,
                    urdf=robot_description(self.config),
                    config_toml=to_toml(self.config),
                    run={"seed": str(self.config.seed),
                         "replication": str(checkpoint.replication),
                         "replication_seed": str(checkpoint.replication_seed)},
                    talk={"checkpoint": source, "checkpoint_stage": checkpoint.stage,
                          "transfer_learns": self.config.talk.transfer_learns},
                    live=live, replication=checkpoint.replication,
                    hidden_units=self.network.n_hidden)
                sink = self.log.open(self.lexicon, first)
            self.session = self._session(sink, first)
        except BaseException:
            if self.log is not None:
                self.log.close()
            self.world.close()
            raise
        self.warnings: list[str] = []  # what the prompt says before it starts (open())
        self.epochs_logged = {"HG1": 0, "HG2": 0}  # teaching epochs so far, per stage
        self._tests = 0  # TEST trials logged so far this session

    def _session(self, sink: StepSink, first_step: int) -> Session:
        """The Session every action goes through, its records to ``sink``; a transfer learns
        as ``[talk]`` says, and only a word described in this session starts from its defining
        words (teaching.py)."""
        recorder = StepRecorder(sink, time_step=self.config.sim.time_step,
                                steps=self.log is not None,
                                hidden_units=self.network.n_hidden)
        return Session(self.world, self.network, self.lexicon, self.config, recorder,
                       first_step=first_step, keep_actions=True,
                       transfer_learns=self.config.talk.transfer_learns, start_words=set())

    @classmethod
    def open(cls, run: str | Path, replication: int = 0, stage: str | None = None, *,
             epochs: int | None = None, log: bool = True,
             live: str | None = None, talk: dict[str, Any] | None = None) -> Operator:
        """Load replication ``replication`` of a run at ``stage`` (default: its last)."""
        path = find_checkpoint(run, replication, stage)
        checkpoint = Checkpoint.load(path)
        notes = identity_warnings(path, checkpoint)
        operator = cls(checkpoint, source=str(path), epochs=epochs,
                       log_dir=RunFolder.of_checkpoint(path).path if log else None, live=live,
                       talk=talk)
        operator.warnings = notes
        return operator

    # ------------------------------------------------------------ state
    @property
    def step(self) -> int:
        return self.session.step

    @property
    def log_paths(self) -> list[Path]:
        return list(self.log.paths) if self.log else []

    def words(self) -> list[Word]:
        return sorted(self.lexicon.words.values(), key=lambda w: w.unit)

    @property
    def free_units(self) -> int:
        return self.lexicon.input_units - len(self.lexicon.words)

    def default_epochs(self, word: Word) -> int:
        if self.epochs is not None:
            return self.epochs
        cur = self.config.curriculum
        return cur.hg1_epochs if word.level <= 1 else cur.hg2_epochs

    def parse(self, line: str) -> Command | Description:
        """An utterance, checked against the lexicon without changing anything."""
        utterance = self.lexicon.parse(line)
        if isinstance(utterance, Command):
            self.lexicon.require(utterance.word)
        return utterance

    def is_taught(self, name: str) -> bool:
        return name in self.taught

    def _check_description(self, d: Description) -> Word | None:
        """Why a description cannot be taught, as a LexiconError; or the untaught word of the
        lexicon that it describes (a BG checkpoint's GRAB), to be taught as it stands."""
        if d.new in d.parts:
            raise LexiconError(f"{d.new} cannot be defined from itself")
        for part in d.parts:
            word = self.lexicon.require(part)
            if word.name not in self.taught:
                how = (f"teach it first: {word.name} is {word.definition}"
                       if word.parts else "basic words are learned by imitation in a run's BG")
                raise LexiconError(f"{word.name} has not been taught to this imitator yet "
                                   f"(checkpoint of stage {self.checkpoint.stage}), so it cannot "
                                   f"ground a new word; {how}")
        if d.sequence:  # its parts in turn: their steps add up
            spa = self.config.curriculum.steps_per_action
            too_long = action_length_error(d.new, sum(self.lexicon.action_steps(p, spa)
                                                      for p in d.parts))
            if too_long:
                raise LexiconError(f"{too_long}: it cannot be logged")
        existing = self.lexicon.words.get(d.new)
        if existing is not None and existing.name not in self.taught:
            same = (existing.parts == d.parts if d.sequence else
                    set(existing.parts) == set(d.parts))
            if not same or existing.sequence != d.sequence:
                was = (f"as {existing.definition}" if existing.parts else "as a basic word")
                raise LexiconError(f"{d.new} is in this run's lexicon {was}, not taught yet; "
                                   "describe it so, or choose another name")
            return existing
        return None

    # ------------------------------------------------------------ acting
    def _performance(self, name: str, score: ActionScore) -> Performance:
        word = self.lexicon.words[name]
        return Performance(
            word=name, level=word.level_name, final_rms=score.final,
            average_rms=score.average, success=score.success(self.tolerance),
            taught=name in self.taught,
            final_joint_errors=dict(zip(OUTPUT_NAMES, score.final_joint_errors, strict=True)),
            imitator=self.session.summary(1), demonstrator=self.session.summary(0))

    def perform(self, name: str) -> Performance:
        """Perform a word of the lexicon by name, logged as a test (no learning)."""
        ctx = TrialContext(TEST, 0, self._tests % 65536, name)
        self._tests += 1
        score = self.session.test(ctx)
        return self._performance(name, score)  # read before the next action resets the world

    def command(self, name: str) -> Performance:
        """Perform a known word by its name alone (no learning)."""
        return self.perform(self.lexicon.require(name.strip().strip("[]").upper()).name)

    def test(self, names: list[str] | None = None) -> list[Performance]:
        """Perform each of ``names`` (default: every word taught) by name, as a run's test
        does."""
        if names:
            words = [self.lexicon.require(n.strip().upper()).name for n in names]
        else:
            words = [w.name for w in self.words() if w.name in self.taught]
        return [self.perform(n) for n in words]

    # ------------------------------------------------------------ learning
    def describe(self, description: Description, epochs: int | None = None,
                 progress: Callable[[int, int], None] | None = None,
                 should_stop: Callable[[], bool] | None = None) -> Teaching:
        """Define the described word, then teach it (see ``teach``)."""
        if epochs is not None and epochs < 0:
            raise OperatorError(f"epochs must be >= 0, got {epochs}")
        existing = self._check_description(description)
        saved = self._snapshot()
        if existing is not None:
            word = existing
        else:
            word = self.lexicon.define(description)  # the lexicon's checks, before any change
        try:
            if existing is None and self.log is not None:  # a log's head names all its words
                self.log.open(self.lexicon, self.session.step)
            return self._teach(word, epochs, progress, should_stop, new=True)
        except TrainingError:
            self._restore(saved)
            raise

    def teach(self, name: str, epochs: int | None = None,
              progress: Callable[[int, int], None] | None = None,
              should_stop: Callable[[], bool] | None = None) -> Teaching:
        """More epochs for a word already described (one stopped early, say)."""
        word = self.lexicon.require(name.upper())
        if not word.parts:
            raise OperatorError(f"{word.name} is a basic word: it is learned by imitation, "
                                "not from a description")
        self._check_description(Description(word.name, word.parts, word.sequence))
        if epochs is not None and epochs < 0:
            raise OperatorError(f"epochs must be >= 0, got {epochs}")
        saved = self._snapshot()
        try:
            return self._teach(word, epochs, progress, should_stop)
        except TrainingError:
            self._restore(saved)
            raise

    def _teach(self, word: Word, epochs: int | None, progress, should_stop,
               new: bool = False) -> Teaching:
        n_epochs = self.default_epochs(word) if epochs is None else epochs
        return teach(self, word, n_epochs, progress, should_stop, new)

    def _snapshot(self):
        return (self.network.weights(), dict(self.lexicon.words), self.rng.bit_generator.state,
                set(self.taught))

    def _restore(self, saved) -> None:
        """Undo a failed teaching: weights, words and random state as they were before."""
        weights, words, rng_state, taught = saved
        self.taught = taught
        self.network.load(weights)
        self.lexicon.words.clear()
        self.lexicon.words.update(words)
        self.rng.bit_generator.state = rng_state
        # a fresh session forgets the demonstrator programs of words that no longer exist
        self.session = self._session(self.session.recorder.sink, self.session.step)

    # ------------------------------------------------------------ keeping
    def save(self, path: str | Path) -> Path:
        """A checkpoint of the imitator as it stands (``grounding talk PATH`` loads it), at
        ``path`` (``~`` expanded; its folder must exist: none is created)."""
        path = Path(path).expanduser()
        if path.suffix != ".npz":
            path = path.with_name(path.name + ".npz")
        if path.exists() and path.is_dir():
            raise OperatorError(f"{path} is a folder")
        cp = Checkpoint(self.network, self.lexicon, self.checkpoint.config_toml,
                        self.rng.bit_generator.state, TALK_STAGE, self.checkpoint.replication,
                        self.checkpoint.replication_seed, step=self.session.step,
                        taught=[w.name for w in self.words() if w.name in self.taught],
                        run_id=self.checkpoint.run_id)
        try:
            return cp.save(path).resolve()  # never over an existing file, the run's own too
        except WriteError as e:
            raise OperatorError(str(e)) from None

    def close(self) -> None:
        if self.log is not None:
            self.log.close()
        self.world.close()

    def __enter__(self) -> Operator:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
