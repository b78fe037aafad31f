"""The experiment configuration: the paper's numbers as defaults, every silence a named field.

The dataclass defaults below *are* the paper's configuration; ``configs/paper.toml`` writes the
same values out (a test keeps the two equal), and any TOML file may override any subset.
Unknown keys, wrong types and out-of-range values are refused with one line naming the key.
"""

from __future__ import annotations

import dataclasses
import tomllib
import typing
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from grounding.sim.config import SimConfig


class ConfigError(ValueError):
    """A config file or override that cannot be used; one line naming the key."""


@dataclass(frozen=True)
class NetworkConfig:
    input_units: int = 26  # section 2.2: 26 localist input units
    hidden_units: int = 8  # section 2.2
    output_units: int = 8  # section 2.2: one per motorized joint group member
    # section 2.2: "four groups of two hidden nodes to four pairs of output nodes"; "full" is
    # the fully connected ablation the paper cites (Greco, Riga & Cangelosi 2003).
    architecture: str = "modular"
    module_size: int = 2
    init_range: float = 1.0  # section 3: weights initialised in +-1.0


@dataclass(frozen=True)
class ImitationConfig:
    alpha: float = 0.5  # section 2.2: scale
    beta: float = 0.5  # section 2.2: gain


@dataclass(frozen=True)
class CurriculumConfig:
    steps_per_action: int = 100  # section 2.3.1
    bg_epochs: int = 50  # section 3
    hg1_epochs: int = 100  # section 3
    hg2_epochs: int = 150  # section 3
    bg_learning_rate: float = 0.05  # section 3
    hg_learning_rate: float = 0.01  # section 3
    # Silence (DESIGN.md): HG2 epochs rehearse the BG words by imitation and the HG1 words by
    # their descriptions, as HG1 epochs rehearse the BG words (section 2.3.2: 13 HG1 trials).
    rehearse_in_hg2: bool = True
    # Silence: the order of trials in an epoch.  Shuffled per epoch from the replication's seed,
    # so no word is always learned last.
    shuffle_trials: bool = True
    # Grounding transfer (Fig. 3).  "sequential" is the figure as printed: one full-vector
    # training cycle per defining word.  "merge" is the Discussion's "merge the results of the
    # two motor simulations": one cycle whose target takes each output unit from the defining
    # word that drives it (largest mean |output| in the agent's own recall).  merge is the
    # default because it is the reading that reproduces section 3 (docs/REPRODUCTION.md).
    transfer: str = "merge"


@dataclass(frozen=True)
class ScoringConfig:
    # A word is executed successfully when every one of the 8 joints is within this many
    # radians of the demonstrator's at the action's last step (not in the paper).
    success_tolerance: float = 0.1


@dataclass(frozen=True)
class ExperimentConfig:
    seed: int = 0
    replications: int = 1  # section 3 ran 10; one is the quick default (README)
    lexicon: str = ""  # path of a lexicon TOML; "" = the paper's (configs/lexicon.toml)
    network: NetworkConfig = field(default_factory=NetworkConfig)
    imitation: ImitationConfig = field(default_factory=ImitationConfig)
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig)
    scoring: ScoringConfig = field(default_factory=ScoringConfig)
    sim: SimConfig = field(default_factory=SimConfig)


CHOICES = {
    "network.architecture": ("modular", "full"),
    "curriculum.transfer": ("merge", "sequential"),
    "sim.wheel_collision": ("sphere", "cylinder"),
}
POSITIVE = {"network.hidden_units", "network.output_units", "network.input_units",
            "network.module_size", "curriculum.steps_per_action", "replications",
            "sim.time_step", "sim.solver_iterations", "sim.torque_solver_iterations"}
NON_NEGATIVE = {"curriculum.bg_epochs", "curriculum.hg1_epochs", "curriculum.hg2_epochs",
                "curriculum.bg_learning_rate", "curriculum.hg_learning_rate",
                "network.init_range", "imitation.alpha", "imitation.beta",
                "scoring.success_tolerance", "seed", "sim.settle_steps"}


def _hints(cls) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _check(key: str, value: Any, typ: Any) -> Any:
    origin = typing.get_origin(typ)
    if origin is typing.Literal:
        choices = typing.get_args(typ)
        if value not in choices:
            raise ConfigError(f"{key} must be one of {', '.join(map(str, choices))}, "
                              f"got {value!r}")
        return value
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{key} must be a list, got {value!r}")
        args = typing.get_args(typ)
        if len(value) != len(args):
            raise ConfigError(f"{key} must have {len(args)} elements, got {len(value)}")
        return tuple(_check(f"{key}[{i}]", v, a)
                     for i, (v, a) in enumerate(zip(value, args, strict=True)))
    if typ is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key} must be true or false, got {value!r}")
    elif typ is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key} must be an integer, got {value!r}")
    elif typ is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{key} must be a number, got {value!r}")
        value = float(value)
    elif typ is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key} must be a string, got {value!r}")
    if key in CHOICES and value not in CHOICES[key]:
        raise ConfigError(f"{key} must be one of {', '.join(CHOICES[key])}, got {value!r}")
    if key in POSITIVE and not value > 0:
        raise ConfigError(f"{key} must be > 0, got {value!r}")
    if key in NON_NEGATIVE and not value >= 0:
        raise ConfigError(f"{key} must be >= 0, got {value!r}")
    return value


def _merge(obj: Any, data: dict[str, Any], prefix: str = "") -> Any:
    """A copy of dataclass ``obj`` with the values of ``data`` (nested tables) applied."""
    hints = _hints(type(obj))
    names = {f.name for f in dataclasses.fields(obj)}
    changes = {}
    for k, v in data.items():
        key = f"{prefix}{k}"
        if k not in names:
            near = [n for n in names if n.startswith(k[:3])]
            hint = f" (did you mean {', '.join(sorted(near))}?)" if near else ""
            raise ConfigError(f"unknown config key {key}{hint}")
        current = getattr(obj, k)
        if dataclasses.is_dataclass(current):
            if not isinstance(v, dict):
                raise ConfigError(f"{key} must be a table")
            changes[k] = _merge(current, v, f"{key}.")
        else:
            changes[k] = _check(key, v, hints[k])
    try:
        return dataclasses.replace(obj, **changes)
    except ValueError as e:  # a dataclass's own __post_init__ check
        raise ConfigError(str(e)) from None


def _read_toml(path: str | Path) -> dict[str, Any]:
    try:
        return tomllib.loads(Path(path).read_text())
    except OSError as e:
        raise ConfigError(f"cannot read config {path}: {e.strerror}") from None
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"config {path} is not valid TOML: {e}") from None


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
        config = _merge(config, tomllib.loads(text.read_text()))
    if path:
        config = _merge(config, _read_toml(path))
    if overrides:
        config = _merge(config, overrides)
    return config


def config_from_toml(text: str) -> ExperimentConfig:
    """The config a run folder, a log or a checkpoint carries (``to_toml``'s text), back as an
    ExperimentConfig over the defaults, checked like any config file."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"stored config is not valid TOML: {e}") from None
    return _merge(ExperimentConfig(), data)


def parse_override(text: str) -> dict[str, Any]:
    """``curriculum.transfer=sequential`` as a nested dict, the value read as TOML."""
    if "=" not in text:
        raise ConfigError(f"override {text!r} must look like KEY=VALUE")
    key, raw = text.split("=", 1)
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw  # a bare string
    out: dict[str, Any] = {}
    node = out
    parts = key.strip().split(".")
    for part in parts[:-1]:
        node = node.setdefault(part, {})
    node[parts[-1]] = value
    return out


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """Every ``--set KEY=VALUE`` of a command line as one nested override table."""
    overrides: dict[str, Any] = {}
    for item in items:
        deep_update(overrides, parse_override(item))
    return overrides


def deep_update(into: dict, new: dict) -> dict:
    """Merge nested override tables (``--set a.b=1 --set a.c=2``) into one."""
    for k, v in new.items():
        if isinstance(v, dict) and isinstance(into.get(k), dict):
            deep_update(into[k], v)
        else:
            into[k] = v
    return into


def to_dict(config: Any) -> dict[str, Any]:
    d = dataclasses.asdict(config)

    def fix(x):
        if isinstance(x, dict):
            return {k: fix(v) for k, v in x.items()}
        if isinstance(x, tuple):
            return list(x)
        return x

    return fix(d)


def to_toml(config: Any) -> str:
    """The resolved config as TOML (what a run folder and every log carry)."""
    d = to_dict(config)
    lines: list[str] = []
    tables: list[tuple[str, dict]] = []
    for k, v in d.items():
        if isinstance(v, dict):
            tables.append((k, v))
        else:
            lines.append(f"{k} = {_toml_value(v)}")
    for name, table in tables:
        lines.append(f"\n[{name}]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(v)

