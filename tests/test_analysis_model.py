"""The report's "which model ran" and "why it departs from the paper" sentences are built from
the logged config, for every motor and transfer rule, and name a value they do not know
rather than take it for the paper's (analysis/model.py)."""

import itertools

import pytest

from grounding.analysis import model

PAPER = {"BG": 0.08, "HG1": 0.05, "HG2": 0.09}


def _config(motor, transfer, **more):
    config = {"sim": {"motor": motor}, "curriculum": {"transfer": transfer},
              "network": {"architecture": "modular"}, "imitation": {"clamp_target": True}}
    for key, value in more.items():
        table, name = key.split("__")
        config.setdefault(table, {})[name] = value
    return config


@pytest.mark.parametrize("motor, transfer", list(itertools.product(["servo", "torque"],
                                                                   ["merge", "sequential"])))
def test_the_model_sentence_says_what_ran_and_what_is_the_papers(motor, transfer):
    text = model.model_sentence(_config(motor, transfer))
    assert f'`sim.motor = "{motor}"`; ' + ("the paper's" if motor == "torque" else
                                           "a departure") in text
    assert f'`curriculum.transfer = "{transfer}"`; ' + (
        "the paper's" if transfer == "sequential" else "a departure") in text
    assert "default" not in text


def test_a_value_the_report_does_not_know_is_named_not_taken_for_the_papers():
    text = model.model_sentence(_config("hydraulic", "merge"))
    assert '`sim.motor = hydraulic` (`sim.motor = "hydraulic"`; a departure' in text


def test_the_force_program_matters_only_under_torque():
    servo = model.model_sentence(_config("servo", "merge", sim__force_program="steady"))
    torque = model.model_sentence(_config("torque", "merge", sim__force_program="steady"))
    assert "force_program" not in servo and "steady-force demonstrator programs" in torque


def test_departures_say_why_from_the_motor_that_ran():
    small = model.Outcome({"BG": 0.003, "HG1": 0.005, "HG2": 0.006}, PAPER, 8, 8)
    servo = " ".join(model.departures(_config("servo", "merge"), small))
    assert "smaller than the paper's: the servo drives an arm to the end of its range" in servo
    assert "merges the defining words" in servo
    large = model.Outcome({"BG": 0.2, "HG1": 0.4, "HG2": 0.9}, PAPER, 2, 8)
    torque = " ".join(model.departures(_config("torque", "sequential"), large))
    assert "larger than the paper's: under a force (the paper as printed)" in torque
    assert "Only 2 of 8 words learned by description succeed: with sequential transfer" in torque
    assert "servo" not in torque
    near = model.Outcome({"BG": 0.07, "HG1": 0.06, "HG2": 0.1}, PAPER, 8, 8)
    assert not [d for d in model.departures(_config("torque", "sequential"), near)
                if "than the paper's" in d]  # within 2x of the paper: nothing to explain
