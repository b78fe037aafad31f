"""One replication of the experiment: a fresh world, a fresh network, the whole curriculum.

A replication is what one process runs.  Its seed is derived from the run's seed and its index
(so replications differ, and any one can be re-run alone), and it is the only source of chance:
the initial weights and the trial order are drawn from it, and the physics has none.
"""

from __future__ import annotations

import contextlib
import gc
import statistics
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import numpy as np

from grounding.config.experiment import ExperimentConfig
from grounding.core.body import OUTPUT_NAMES
from grounding.core.names import LEVELS
from grounding.sim import physics_clock
from grounding.sim.urdf import UrdfOptions, robot_urdf
from grounding.sim.world import World

from .action import ActionScore
from .curriculum import epochs, learning_rate, stage_words, trials
from .episode import Session
from .lexicon import Lexicon
from .network import Network
from .records import Recorder


def replication_seed(run_seed: int, index: int) -> int:
    return int(np.random.SeedSequence([run_seed, index]).generate_state(1)[0])


def open_world(config: ExperimentConfig, announce=None) -> World:
    """The world a replication of ``config`` (or a talk with its imitator) acts in;
    ``announce``: where its notes go (sim/world.py)."""
    return World(config.sim, announce=announce)


def robot_description(config: ExperimentConfig) -> str:
    """The URDF of the robots of that world: what every log of ``config`` carries."""
    return robot_urdf(options=UrdfOptions(wheel_collision=config.sim.wheel_collision))


def new_network(config: ExperimentConfig, rng: np.random.Generator) -> Network:
    n = config.network
    return Network.initial(rng, n.input_units, n.hidden_units, n.output_units, n.architecture,
                           n.init_range, n.module_size, n.recurrent_outputs,
                           len(OUTPUT_NAMES) if n.proprioception else 0)


@dataclass
class WordResult:
    level: str
    final_rms: float
    average_rms: float
    success: bool
    final_joint_errors: list[float]


@dataclass
class ReplicationResult:
    index: int
    seed: int
    completed: bool  # the whole curriculum and the test ran
    steps: int
    words: dict[str, WordResult] = field(default_factory=dict)  # at test
    levels: dict[str, dict[str, float]] = field(default_factory=dict)  # at test
    stopped_at: str = ""  # where an interrupted run stopped
    # The world's physics steps and the CPU seconds they took, timed in place
    # (sim/physics_clock.py): the floor this replication's time is measured against.  The
    # seconds are a measurement, not a result (runfolder.MEASURED: not in rep-XXX.json).
    physics_steps: int = 0
    physics_s: float = 0.0
    # How the world stepped (sim/stepio/: "c_api" or "python"): a fact of the machine, not of
    # the seed (runfolder.MEASURED).
    step_io: str = ""

    def to_json(self) -> dict:
        return asdict(self)


def run_replication(config: ExperimentConfig, lexicon: Lexicon, index: int,
                    recorder: Recorder | None = None,
                    progress: Callable[[int], None] | None = None,
                    should_stop: Callable[[], bool] | None = None,
                    on_stage_end: Callable[[str, Network, np.random.Generator], None]
                    | None = None, world: World | None = None
                    ) -> tuple[ReplicationResult, Network]:
    """Replication ``index`` of ``config``, its records to ``recorder`` (None: kept
    nowhere), in ``world`` (None: a world of its own, closed at the end; a world given is the
    caller's to close)."""
    with contextlib.ExitStack() as owned:
        if world is None:
            world = owned.enter_context(open_world(config))
        return _replicate(config, lexicon, index, recorder, progress, should_stop,
                          on_stage_end, world)


def _replicate(config, lexicon, index, recorder, progress, should_stop, on_stage_end,
               world: World) -> tuple[ReplicationResult, Network]:
    seed = replication_seed(config.seed, index)
    rng = np.random.default_rng(seed)
    network = new_network(config, rng)
    result = ReplicationResult(index=index, seed=seed, completed=False, steps=0,
                               step_io=world.step_io.name)
    cur = config.curriculum
    span = physics_clock.Span()
    with Session(world, network, lexicon, config, recorder) as session:
        # What exists now (the modules, numba's dispatchers, the world) lives as long as the
        # replication: out of the collector's sight, a full collection no longer walks it
        # (a small share of a replication's time).  Garbage is collected first, so that
        # none of it is frozen for good.
        gc.collect()
        gc.freeze()
        # a stage ends with its last trial, before the curriculum draws the next stage's
        # first shuffle: its checkpoint is the imitator of a run that stops there
        ends = {stage: (n - 1, len(stage_words(stage, lexicon, cur)) - 1)
                for stage, n in epochs(cur).items()}
        last = 0
        for trial in trials(lexicon, cur, rng):
            if should_stop and should_stop():
                result.stopped_at = f"{trial.stage} epoch {trial.epoch}"
                break
            score = session.trial(trial, learning_rate(trial, cur))
            if trial.kind == "test":
                result.words[trial.word] = _word_result(score, lexicon, trial.word, config)
            if progress:
                progress(session.step - last)
                last = session.step
            if on_stage_end and (trial.epoch, trial.index) == ends[trial.stage]:
                on_stage_end(trial.stage, network, rng)
        else:
            result.completed = True
        result.steps = session.step
        result.physics_steps = physics_clock.steps(world.clock)
        result.physics_s = round(span.physics_cpu_s(world.clock), 3)
    result.levels = level_means(result.words)
    return result, network


def _word_result(score: ActionScore, lexicon: Lexicon, word: str,
                 config: ExperimentConfig) -> WordResult:
    tol = config.scoring.success_tolerance
    return WordResult(
        level=lexicon.words[word].level_name,
        final_rms=score.final,
        average_rms=score.average,
        success=score.success(tol),
        final_joint_errors=score.final_joint_errors,
    )


def level_means(words: dict[str, WordResult]) -> dict[str, dict[str, float]]:
    """Per level, the mean over its words of the test errors (the paper's Fig. 4 bars)."""
    out = {}
    for level in LEVELS:
        ws = [w for w in words.values() if w.level == level]
        if ws:
            out[level] = {"final_rms": statistics.fmean(w.final_rms for w in ws),
                          "average_rms": statistics.fmean(w.average_rms for w in ws)}
    return out
