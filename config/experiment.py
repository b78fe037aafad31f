"""The experiment configuration: the paper's numbers as defaults, every silence a named field.

The dataclass defaults below *are* the paper's configuration; ``configs/paper.toml`` writes the
same values out (a test keeps the two equal), and any TOML file may override any subset.
Each field carries its own check (``Annotated[..., Range(...)]``, ``Literal[...]``; the
mechanism is grounding.core.config): unknown keys, wrong types and out-of-range values are
refused with one line naming the key.  The ``[run]`` table holds how a run is carried out
(processes, what is logged, a live view, which outputs follow the run); the resolved config,
``[run]`` included, is what a run folder, every log and every checkpoint carry.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

from grounding.core.body import OUTPUT_NAMES
from grounding.core.config import (
    ConfigError,
    Range,
    merge,
    parse_override,
    parse_overrides,
    read_toml,
    to_toml,
)
from grounding.core.names import LogLevel

from .sim import SimConfig

# the config API: ours, and the mechanism's (grounding.core.config) that callers use with it
__all__ = ["ConfigError", "CurriculumConfig", "ExperimentConfig", "ImitationConfig",
           "NetworkConfig", "RunConfig", "ScoringConfig", "TalkConfig", "check_buildable",
           "output_connections",
           "config_from_toml", "load_config", "parse_override", "parse_overrides",
           "preset_names", "to_toml"]

Positive = Range(gt=0)
# Integer bounds: each config integer lands in a field of the log, a column of the scans or a
# C int of the engine, and must fit it (logging/schema.py, analysis/scan.py)
UINT16 = 2**16 - 1  # /step epoch and trial_step
INT16 = 2**15 - 1  # the scans' replication column
INT64 = 2**63 - 1  # summary.json's and results.parquet's seed
MAX_WORDS = 256  # a word's code in /step and /trial is a uint8
MAX_HIDDEN = 4096  # learner/checkpoint.py's bound on what it loads
MAX_ITERATIONS = 10_000  # pybullet's solver iterations and settling steps: C ints, and time
# section 2.2's modular hidden-to-output connections, the fully connected ablation, or the
# follow-up's simple recurrent network (NetworkConfig)
Architecture = Literal["modular", "full", "recurrent"]
# how a recurrent network's hidden units feed its outputs: section 2.2's pairs, or all of them
OutputConnections = Literal["modular", "full"]
# what a grounding-transfer trial changes: every weight and bias (section 2.2), or the
# described word's own input column (a departure; CurriculumConfig, TalkConfig)
TransferLearns = Literal["all", "word_input"]
# where a described word's input column starts: as initialised (section 3), or as its defining
# words' on the modules they drive (a departure; CurriculumConfig, TalkConfig)
NewWordStart = Literal["random", "defining_words"]
NonNegative = Range(ge=0)


@dataclass(frozen=True)
class NetworkConfig:
    input_units: Annotated[int, Range(gt=0, le=MAX_WORDS)] = 26  # section 2.2: 26 localist
    hidden_units: Annotated[int, Range(gt=0, le=MAX_HIDDEN)] = 8  # section 2.2
    output_units: Annotated[int, Positive] = 8  # section 2.2: one per motorized joint
    # section 2.2: "four groups of two hidden nodes to four pairs of output nodes"; "full" is
    # the fully connected ablation the paper cites (Greco, Riga & Cangelosi 2003).
    architecture: Architecture = "modular"
    module_size: Annotated[int, Range(gt=0, le=MAX_HIDDEN)] = 2
    # section 3: weights initialised in +-1.0 (beyond +-10 every unit saturates, and numpy
    # cannot draw from a range past +-1e308 at all)
    init_range: Annotated[float, Range(gt=0, le=10)] = 1.0
    # architecture = "recurrent" is NOT the 2006 paper's model but its authors' follow-up
    # (Stramandinoli, Marocco & Cangelosi 2012, Neural Networks): an Elman simple recurrent
    # network.  Its context units hold the previous step's hidden activations (0, the bipolar
    # units' rest, before an action's first step) and feed every hidden unit beside the word's
    # localist input, so its output can change within an action (docs/RECURRENT.md).  It
    # learns online at every control step as section 2.2 says, by Elman's one-step gradient:
    # the context is an input like the word, copied, never differentiated through.  That is
    # the gradient of the step's own error (the paper's rule, one backprop step per step, at
    # the cost of one more matrix product), where truncated backprop through time would replay
    # a horizon of past steps at every step, many times the step's arithmetic, for dependencies
    # the imitation target already carries from the angles of each step.
    # How a recurrent network's hidden units feed its outputs (read only under "recurrent"):
    # section 2.2's four pairs ("modular"), or every hidden unit every output ("full").
    recurrent_outputs: OutputConnections = "modular"
    # A READING for the recurrent network (off: the paper's and the follow-up's word-only
    # input): the imitator's own 8 driven joint angles as it observes them before a step
    # (wheels counted from the action's start, as logged) feed every hidden unit too.  In a
    # Fig. 3 recall the robot does not move, so this input reads the body at rest after a
    # reset for every recalled step (learner/transfer.py at_rest).
    proprioception: bool = False


@dataclass(frozen=True)
class ImitationConfig:
    alpha: Annotated[float, NonNegative] = 0.5  # section 2.2: scale
    beta: Annotated[float, NonNegative] = 0.5  # section 2.2: gain
    # DEPARTURE (section 2.2 does not bound f): the estimate is kept inside [-1, 1], the range
    # of the bipolar output units that must learn it.
    clamp_target: bool = True


@dataclass(frozen=True)
class CurriculumConfig:
    steps_per_action: Annotated[int, Range(gt=0, le=UINT16)] = 100  # section 2.3.1
    bg_epochs: Annotated[int, Range(ge=0, le=UINT16)] = 50  # section 3
    hg1_epochs: Annotated[int, Range(ge=0, le=UINT16)] = 100  # section 3
    hg2_epochs: Annotated[int, Range(ge=0, le=UINT16)] = 150  # section 3
    bg_learning_rate: Annotated[float, NonNegative] = 0.05  # section 3
    # section 3: "0.01 during the grounding transfer process of HG1 and HG2"
    hg_learning_rate: Annotated[float, NonNegative] = 0.01
    # DEPARTURE (section 3 gives no rate for it): the BG words rehearsed by imitation in HG
    # learn at the grounding-transfer rate, not BG's 0.05.
    hg_rehearsal_learning_rate: Annotated[float, NonNegative] = 0.01
    # Silence (README, "Readings of silences"): HG2 epochs rehearse the BG words by imitation and
    # the HG1 words by
    # their descriptions, as HG1 epochs rehearse the BG words (section 2.3.2: 13 HG1 trials).
    rehearse_in_hg2: bool = True
    # Silence: the order of trials in an epoch.  Shuffled per epoch from the replication's seed,
    # so no word is always learned last.
    shuffle_trials: bool = True
    # Grounding transfer (Fig. 3, section 2.3.2).  "sequential" is the figure as printed: one
    # recall and one training cycle per defining word, the default.  "merge" is a DEPARTURE
    # from it, an option, motivated by the Discussion's "merge the results of the two motor
    # simulations": one cycle whose target takes each output unit from the defining word that
    # drives it (largest mean |output| in the agent's own recall).  docs/REPRODUCTION.md
    # measures both: under the servo, sequential with cycle_teaches = "driven" meets section 3
    # as merge does, and with "all" it fails.
    transfer: Literal["merge", "sequential"] = "sequential"
    # Which outputs each of Fig. 3's training cycles corrects (read under transfer =
    # "sequential"; merge's one cycle takes each output from one word already).  Section 2.3.2
    # says each defining word's recorded output is "used as a target input for back
    # propagation learning" and never which outputs a cycle corrects; section 2.2 says the
    # modular hidden-to-output connections were "designed to allow the robotic agents to learn
    # combinations of the action words".  An output a cycle does not teach has a NaN target in
    # the log, and that cycle changes nothing of it (learner/kernels.py backward).
    # "all", a READING: every cycle teaches all 8 outputs, so each output ends between its
    #   defining words' values, the last cycle weighing most.
    # "driven", a READING, the default: each cycle teaches the outputs its own defining word
    #   drives, as the learner judges from its own recall (learner/transfer.py drives): an
    #   output is driven by the defining word whose recalled output stands farthest from the
    #   median of what the agent's other known words (of a lower level than the new word) put
    #   there.  Every output is taught by exactly one cycle, a hold that neither word moves
    #   included.
    # "strongest", a measured alternative: the same partition by the largest |recalled
    #   output| (merge's criterion), which gives a hold against gravity to whichever word
    #   holds hardest.
    # "joint_map", an ORACLE control, not a model: each cycle teaches every output except
    #   those another defining word's basic words move in the demonstrator's programs, which
    #   the learner is never said to know (docs/REPRODUCTION.md measures what it is worth).
    cycle_teaches: Literal["all", "driven", "strongest", "joint_map"] = "driven"
    # Which parameters a grounding-transfer trial changes.  "all" is section 2.2 as printed
    # ("All weights and biases are subject to change").  "word_input" is a DEPARTURE from it
    # (an option, off for `grounding run`): the described word's own input column alone, read
    # from section 2.3.2's "adaptively linking the hidden units' activations of the words
    # contained in the description".  It keeps a new word's first, large errors out of the
    # weights every word shares, which is what makes the BG words' error jump at the HG1 and
    # HG2 starts (docs/INTERFERENCE.md).  Rehearsal and the rest of the curriculum stay.
    transfer_learns: TransferLearns = "all"
    # Where a described word's input column starts at its first transfer trial.  "random" is
    # section 3 ("initialized in the range +-1.0").  "defining_words" is a DEPARTURE (an option,
    # off for `grounding run`): on each module's hidden units the column starts as that of the
    # defining word that drives the module most, so the first transfer trials start near their
    # targets and send no large errors into the shared weights (docs/INTERFERENCE.md).
    new_word_start: NewWordStart = "random"


@dataclass(frozen=True)
class ScoringConfig:
    # A word is executed successfully when every one of the 8 joints is within this many
    # radians of the demonstrator's at the action's last step (not in the paper).
    success_tolerance: Annotated[float, NonNegative] = 0.1


@dataclass(frozen=True)
class TalkConfig:
    """How `grounding talk` teaches a described word (section 2.3.2's natural language
    interface, at runtime); nothing here changes how `grounding run` trains."""

    # DEPARTURE from section 2.2 ("All weights and biases are subject to change"), chosen from
    # the measurements of docs/INTERFERENCE.md: "word_input" teaches the new word by grounding
    # transfer on its own input column alone (a reading of section 2.3.2's "adaptively linking
    # the hidden units' activations of the words contained in the description").  No weight
    # another word uses changes, so no known word can be lost, and an epoch is the new word's
    # trial alone: there is nothing to rehearse.  "all" is the paper's rule with each epoch
    # rehearsing every taught word (section 2.3.2, as the curriculum's HG stages do); there
    # a new word costs known ones for many epochs (docs/INTERFERENCE.md).
    transfer_learns: TransferLearns = "word_input"
    # Where a new word's input column starts.  "random" keeps the column the network was
    # initialised with (section 3: weights in +-1.0).  "defining_words" is a DEPARTURE from it:
    # on each module's hidden units the column starts as the column of the defining word that
    # drives that module most (the merge's choice, module by module), so the new word starts
    # out calling up its defining words' hidden activations, section 2.3.2's "adaptively
    # linking the hidden units' activations of the words contained in the description".
    # From a random start, learning on the column alone reaches a wheel pair's target only
    # very slowly (the pair's two outputs move almost together), and a new word taught to a
    # BG checkpoint misses on a wheel (docs/INTERFERENCE.md).
    new_word_start: NewWordStart = "defining_words"


@dataclass(frozen=True)
class RunConfig:
    """How a run is carried out; nothing here changes what is learned or logged per step."""

    jobs: Annotated[int, Range(ge=0, le=MAX_ITERATIONS)] = 0  # processes; 0: all cores
    log: LogLevel = "steps"  # what goes to MCAP: every step, the trials only, or nothing
    # A rerun view while training runs: "" (none), "spawn", "connect", "connect=URL" or
    # "save=FILE.rrd" (grounding.logging.rerun.live).
    live: str = ""
    report: bool = True  # write report/ when the run is done (needs log = "steps")
    replay: bool = True  # write replay.rrd when the run is done (needs log = "steps")


@dataclass(frozen=True)
class ExperimentConfig:
    seed: Annotated[int, Range(ge=0, le=INT64)] = 0
    # section 3 ran 10; one is the quick default (README)
    replications: Annotated[int, Range(gt=0, le=INT16)] = 1
    lexicon: str = ""  # path of a lexicon TOML; "" = the paper's (configs/lexicon.toml)
    network: NetworkConfig = field(default_factory=NetworkConfig)
    imitation: ImitationConfig = field(default_factory=ImitationConfig)
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig)
    scoring: ScoringConfig = field(default_factory=ScoringConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    talk: TalkConfig = field(default_factory=TalkConfig)
    run: RunConfig = field(default_factory=RunConfig)




def check_buildable(config: ExperimentConfig) -> ExperimentConfig:
    """The checks that span fields: a network that can be built and driven.  Each
    field's own range is checked where it is read (grounding.core.config); these are run on
    the config as a whole, once it is resolved."""
    n = config.network
    if n.output_units != len(OUTPUT_NAMES):
        raise ConfigError(f"network.output_units must be {len(OUTPUT_NAMES)}, one per driven "
                          f"joint of the body ({', '.join(OUTPUT_NAMES)}), got {n.output_units}")
    if n.proprioception and n.architecture != "recurrent":
        raise ConfigError("network.proprioception feeds the recurrent network "
                          f"(network.architecture = \"recurrent\"), not a {n.architecture} one")
    if output_connections(n) == "modular":
        if n.output_units % n.module_size:
            raise ConfigError(f"network.module_size must divide network.output_units "
                              f"({n.output_units}) into whole modules, got {n.module_size}")
        if n.hidden_units != n.output_units:
            full = ("recurrent_outputs" if n.architecture == "recurrent" else "architecture")
            raise ConfigError(f"a modular network pairs each module's hidden units with its "
                              f"outputs: network.hidden_units must be {n.output_units}, got "
                              f"{n.hidden_units} (or network.{full} = \"full\")")
    if config.sim.force_program == "steady" and config.sim.wheel_program != "push":
        raise ConfigError(f"sim.force_program = \"steady\" gives every joint one constant force, "
                          f"so the wheels push (sim.wheel_program = \"push\"), got "
                          f"sim.wheel_program = {config.sim.wheel_program!r}")
    return config


def output_connections(n: NetworkConfig) -> str:
    """How the network's hidden units feed its outputs: "modular" or "full"."""
    return n.recurrent_outputs if n.architecture == "recurrent" else n.architecture


def preset_names() -> list[str]:
    folder = resources.files("grounding.configs").joinpath("presets")
    return sorted(p.name.removesuffix(".toml") for p in folder.iterdir()
                  if p.name.endswith(".toml"))


def load_config(path: str | Path | None = None, preset: str | None = None,
                overrides: dict[str, Any] | None = None) -> ExperimentConfig:
    """Defaults (the paper), then a preset, then a file, then command-line overrides."""
    config = ExperimentConfig()
    if preset:
        if preset not in preset_names():
            raise ConfigError(f"unknown preset {preset!r}; presets: {', '.join(preset_names())}")
        text = resources.files("grounding.configs").joinpath(f"presets/{preset}.toml")
        config = merge(config, tomllib.loads(text.read_text()))
    if path:
        config = merge(config, read_toml(path))
    if overrides:
        config = merge(config, overrides)
    return check_buildable(config)


def config_from_toml(text: str) -> ExperimentConfig:
    """The config a run folder, a log or a checkpoint carries (``to_toml``'s text), back as an
    ExperimentConfig over the defaults, checked like any config file."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"stored config is not valid TOML: {e}") from None
    return check_buildable(merge(ExperimentConfig(), data))


