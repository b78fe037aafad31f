"""The report's model and departure sentences (analysis/model.py) for configs and outcomes
chosen by hand, read whole: which choice is the paper's, a departure or a reading, and by how
many times the errors stand from the paper's (its final RMS over ours, or ours over its)."""

from __future__ import annotations

from grounding.analysis import model

PAPER = {"BG": 0.08, "HG1": 0.05, "HG2": 0.09}


def _config(motor, transfer, **more):
    config = {"sim": {"motor": motor}, "curriculum": {"transfer": transfer},
              "network": {"architecture": "modular"}, "imitation": {"clamp_target": False}}
    for key, value in more.items():
        table, name = key.split("__")
        config.setdefault(table, {})[name] = value
    return config


def test_the_paper_as_printed_is_said_to_be_so_choice_by_choice():
    text = model.model_sentence(_config("torque", "sequential", sim__force_program="computed",
                                        curriculum__cycle_teaches="all"))
    assert text == (
        '**Model:** a force on each joint (`sim.motor = "torque"`; the paper\'s), computed-torque '
        'demonstrator programs (`sim.force_program = "computed"`; a reading: section 2.1 says '
        'only "prespecified forces"), sequential grounding transfer (`curriculum.transfer = '
        '"sequential"`; the paper\'s), every transfer cycle teaching all 8 outputs '
        '(`curriculum.cycle_teaches = "all"`; a reading: section 2.3.2 does not say which '
        'outputs a cycle corrects), a modular network (`network.architecture = "modular"`; the '
        'paper\'s), an unbounded imitation target (`imitation.clamp_target = "false"`; the '
        "paper's). Every choice named here is the paper's as printed.")
    assert model.model_sentence({}) == ("The log's config names none of the model's choices "
                                        "(an older log?).")


def test_a_departure_is_named_with_what_the_paper_says_and_no_every_choice_claim():
    text = model.model_sentence(_config("servo", "merge"))
    assert text.startswith('**Model:** a velocity servo (`sim.motor = "servo"`; a departure: '
                           "section 2.2 makes an output the force on its joint), merged "
                           'grounding transfer (`curriculum.transfer = "merge"`; a departure: '
                           "Fig. 3 runs one recall and one training cycle per defining word)")
    assert text.endswith("(`imitation.clamp_target = \"false\"`; the paper's).")


def test_each_choice_explains_what_its_value_does():
    ran = model.model(_config("servo", "sequential", curriculum__cycle_teaches="driven",
                              sim__force_program="steady"))
    assert [(r.choice.key, r.explanation()) for r in ran] == [
        ("sim.motor", "a velocity servo: an output sets its joint's target speed, a small "
                      "output holds the joint, and a joint stops and holds at the end of its "
                      "range"),
        ("curriculum.transfer", "sequential grounding transfer: one recall and one training "
                                "cycle per defining word, in turn"),
        ("curriculum.cycle_teaches", "each transfer cycle teaching the outputs its own "
                                     "defining word drives: an output is taught by the one "
                                     "cycle whose word, in the learner's own recall, drives "
                                     "it"),
        ("network.architecture", "a modular network: each pair of hidden units feeds one pair "
                                 "of outputs"),
        ("imitation.clamp_target", "an unbounded imitation target: the target is f(t+1) as "
                                   "printed")]
    unknown = model.model(_config("hydraulic", "merge"))[0]
    assert unknown.explanation() == ('`sim.motor = hydraulic` (`sim.motor = "hydraulic"`; a '
                                     "departure: section 2.2 makes an output the force on its "
                                     "joint)")
    assert model.model({"curriculum": {"cycle_teaches": "all", "transfer": "merge"}})[-1] \
        .choice.key == "curriculum.transfer"  # cycle_teaches matters only under sequential


SMALL = model.Outcome({"BG": 0.003, "HG1": 0.005, "HG2": 0.006}, PAPER, 8, 8)
LARGE = model.Outcome({"BG": 0.2, "HG1": 0.4, "HG2": 0.9}, PAPER, 2, 8)


def test_errors_far_below_the_papers_are_explained_by_the_motor():
    """Paper over ours: 0.08 / 0.003, 0.05 / 0.005, 0.09 / 0.006 = 26.7, 10, 15: 10-27x."""
    assert model.departures(_config("servo", "merge"), SMALL) == [
        "The final errors are 10–27× smaller than the paper's: the servo drives an arm to the "
        "end of its range and holds it there, where the demonstrator's arm ends too, so the "
        "final error measures little more than how far the wheels rolled.",
        "Every word learned by description succeeds, and the transfer that taught them is a "
        "departure: it merges the defining words output by output (the paper's Discussion), "
        "where Fig. 3 prints one cycle per defining word (`curriculum.transfer = "
        "\"sequential\"`)."]
    assert model.departures(_config("hydraulic", "sequential"), SMALL) == [
        "The final errors are 10–27× smaller than the paper's: this motor (`sim.motor = "
        "\"hydraulic\"`) ends the joints nearer the demonstrator's than the paper's robots did."]


def test_errors_far_above_the_papers_and_composites_that_fail_are_explained():
    """Ours over the paper: 2.5, 8, 10 (2.5 printed 2): 2-10x; 2 of 8 composites learned."""
    assert model.departures(_config("torque", "sequential"), LARGE) == [
        "The final errors are 2–10× larger than the paper's: under a force (the paper as "
        "printed) the network, which hears only the word and so answers with a steady output, "
        "cannot hold an arm whose load changes or roll the wheels as far as the demonstrator "
        "does.",
        "Only 2 of 8 words learned by description succeed: with sequential transfer (Fig. 3 as "
        "printed) each defining word's cycle trains every output toward its own recall, so "
        "each output ends near the even compromise of both words' values, not at the one that "
        "drives it (`curriculum.cycle_teaches = \"all\"`)."]
    assert model.departures(_config("hydraulic", "sequential", curriculum__cycle_teaches="driven"),
                            LARGE) == [
        "The final errors are 2–10× larger than the paper's: with `sim.motor = \"hydraulic\"` "
        "the joints end farther from the demonstrator's.",
        "Only 2 of 8 words learned by description succeed (`curriculum.transfer = "
        "\"sequential\"`, `curriculum.cycle_teaches = \"driven\"`, `sim.motor = \"hydraulic\"`)."]
    merge = model.departures(_config("servo", "merge"), model.Outcome({}, PAPER, 1, 2))
    assert merge == ["Only 1 of 2 words learned by description succeed (`curriculum.transfer = "
                     "\"merge\"`, `sim.motor = \"servo\"`)."]


def test_errors_within_twice_the_papers_and_no_composite_need_no_explanation():
    near = model.Outcome({"BG": 0.05, "HG1": 0.09, "HG2": 0.1}, PAPER, 0, 0)
    assert model.departures(_config("torque", "sequential"), near) == []
    twice = model.Outcome({"BG": 0.16, "HG1": 0.1, "HG2": 0.18}, PAPER, 0, 0)  # exactly 2x
    assert model.departures(_config("torque", "sequential"), twice) == []
    tripled = model.Outcome({"BG": 0.26, "HG1": 0.14}, PAPER, 0, 0)  # 3.25 and 2.8: both 3
    assert model.departures(_config("torque", "sequential"), tripled)[0].startswith(
        "The final errors are 3× larger than the paper's")
    assert model.departures(_config("torque", "sequential"),
                            model.Outcome({"BG": 0.0}, PAPER, 0, 0)) == []
