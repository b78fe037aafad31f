"""The terminal summary names the model that ran, choice by choice, against the paper."""

from grounding.config.experiment import load_config, to_toml
from grounding.experiment.outcome_text import model_line


def test_the_summary_says_which_model_ran(tmp_path):
    default, torque = tmp_path / "default.toml", tmp_path / "torque.toml"
    default.write_text(to_toml(load_config()))
    torque.write_text(to_toml(load_config(overrides={"sim": {"motor": "torque"},
                                                     "curriculum": {"cycle_teaches": "all"}})))
    line = model_line(default)
    assert line.startswith("model: a velocity servo (a departure), sequential grounding "
                           "transfer (the paper's), each transfer cycle teaching the outputs "
                           "its own defining word drives (a reading)")
    assert "(the paper's)" in model_line(torque).split(",")[0]
    assert "every transfer cycle teaching all 8 outputs (a reading)" in model_line(torque)


def test_a_folder_without_its_config_says_so(tmp_path):
    assert model_line(tmp_path / "config.toml").startswith("model: unknown")
