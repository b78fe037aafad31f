"""The paper's numbers are the defaults, and configs are checked before anything runs."""

import pytest

from grounding.config.experiment import (
    ConfigError,
    ExperimentConfig,
    load_config,
    parse_override,
    to_toml,
)


def test_paper_toml_is_the_defaults():
    from importlib import resources

    path = resources.files("grounding.configs").joinpath("paper.toml")
    assert load_config(str(path)) == ExperimentConfig()


def test_the_papers_numbers():
    c = ExperimentConfig()
    assert (c.network.input_units, c.network.hidden_units, c.network.output_units) == (26, 8, 8)
    assert c.network.architecture == "modular" and c.network.init_range == 1.0
    assert (c.imitation.alpha, c.imitation.beta) == (0.5, 0.5)
    cur = c.curriculum
    assert (cur.steps_per_action, cur.bg_epochs, cur.hg1_epochs, cur.hg2_epochs) == \
        (100, 50, 100, 150)
    assert (cur.bg_learning_rate, cur.hg_learning_rate) == (0.05, 0.01)


def test_resolved_config_round_trips_through_toml(tmp_path):
    c = load_config(overrides=parse_override("curriculum.transfer=sequential"))
    path = tmp_path / "c.toml"
    path.write_text(to_toml(c))
    assert load_config(path) == c


@pytest.mark.parametrize("override, message", [
    ("nope=1", "unknown config key nope"),
    ("sim.time_step=0", "sim.time_step must be > 0"),
    ("sim.wheel_collision=\"square\"", "sim.wheel_collision must be one of"),
    ("network.hidden_units=2.5", "must be an integer"),
    ("curriculum.shuffle_trials=1", "must be true or false"),
    ("sim.object_size=[1, 2]", "must have 3 elements"),
    ("sim.push_peak_arm=1.5", "sim.push_peak_arm must be in [0, 1]"),
    ("network.proprioception=true", "feeds the recurrent network"),
    ("network.recurrent_outputs=\"pairs\"", "network.recurrent_outputs must be one of"),
])
def test_bad_values_are_refused_with_the_key(override, message):
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]")):
        load_config(overrides=parse_override(override))


def test_smoke_preset_is_short():
    c = load_config(preset="smoke")
    assert c.curriculum.bg_epochs <= 2 and c.curriculum.steps_per_action <= 20


def test_checks_sit_beside_their_fields():
    import dataclasses
    import typing

    from grounding.config.experiment import CurriculumConfig, NetworkConfig
    from grounding.core.config import Range

    hints = typing.get_type_hints(CurriculumConfig, include_extras=True)
    assert Range(ge=0, le=2**16 - 1) in typing.get_args(hints["bg_epochs"])
    assert typing.get_args(typing.get_type_hints(NetworkConfig)["architecture"]) == (
        "modular", "full", "recurrent")
    assert {f.name for f in dataclasses.fields(ExperimentConfig())} >= {"run", "sim"}


def _leaf_fields(obj, prefix=""):
    import dataclasses
    import typing

    hints = typing.get_type_hints(type(obj), include_extras=True)
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            yield from _leaf_fields(value, f"{prefix}{f.name}.")
        else:
            yield f"{prefix}{f.name}", hints[f.name]


def test_every_number_in_the_config_carries_a_range():
    """A number field without a Range would take any value (a negative mass, a learning rate
    of 1e9): each one states its range beside it, so a renamed field keeps its check."""
    import typing

    from grounding.core.config import Range

    def numbers(t):
        base = typing.get_args(t)[0] if typing.get_origin(t) is typing.Annotated else t
        if typing.get_origin(base) is tuple:
            return list(typing.get_args(base))
        return [t] if base in (int, float) else []

    def ranged(t):
        return typing.get_origin(t) is typing.Annotated and any(
            isinstance(a, Range) for a in typing.get_args(t)[1:])

    missing = [key for key, typ in _leaf_fields(ExperimentConfig())
               for t in numbers(typ) if not ranged(t)]
    assert not missing, missing


@pytest.mark.parametrize("override", ["curriculum.bg_learning_rate=inf",
                                      "scoring.success_tolerance=nan",
                                      "sim.object_mass=-0.5", "sim.arm_max_speed=-3",
                                      "sim.object_size=[0.4, -0.24, 1.1]",
                                      "sim.joint_friction=1.5", "sim.motor=\"force\""])
def test_infinite_negative_and_unknown_values_are_refused(override):
    with pytest.raises(ConfigError):
        load_config(overrides=parse_override(override))


@pytest.mark.parametrize("override, message", [
    ("run.jobs=-1", r"run.jobs must be in \[0, 10000\]"),
    ("run.log=\"all\"", "run.log must be one of steps, trials, off"),
    ("sim.solver_iterations=0", r"sim.solver_iterations must be in \(0, 10000\]"),
])
def test_run_options_and_sim_fields_are_checked(override, message):
    with pytest.raises(ConfigError, match=message):
        load_config(overrides=parse_override(override))
