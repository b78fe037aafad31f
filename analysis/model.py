"""Which model a run ran, said in words from its logged config, and why its result departs from
the paper's where it does.

A reader of a report must not have to know the project's defaults: the defaults move (the motor,
the transfer rule), and a report is read long after its run.  So every sentence here is built
from the config the log carries.  Each model choice is a config key whose values are described
in ``CHOICES``, with the value that is the paper as printed; a value this table does not know
(a newer option) is still named, as ``key = value``, never silently taken for the paper's.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Choice:
    """One model choice: a config key, the paper's own value (None: the paper is silent, every
    value is a reading), a short name and a phrase per known value, and what the paper says."""

    key: str
    paper: str | None
    names: dict[str, str]  # value -> a few words ("velocity servo")
    phrases: dict[str, str]  # value -> what it does, in a sentence's clause
    paper_says: str  # the paper's own choice, with its section
    only_if: tuple[str, str] | None = None  # (key, value): the choice matters only then


CHOICES = (
    Choice("sim.motor", "torque",
           {"servo": "a velocity servo", "torque": "a force on each joint"},
           {"servo": "an output sets its joint's target speed, a small output holds the joint, "
                     "and a joint stops and holds at the end of its range",
            "torque": "an output is the force on its joint, times the joint's largest torque"},
           "section 2.2 makes an output the force on its joint"),
    Choice("sim.force_program", None,
           {"computed": "computed-torque demonstrator programs",
            "steady": "steady-force demonstrator programs"},
           {"computed": "the demonstrator's forces are derived by tracking each word's "
                        "reference trajectory",
            "steady": "the demonstrator pushes with one steady force per joint for the whole "
                      "action"},
           "section 2.1 says only \"prespecified forces\"", only_if=("sim.motor", "torque")),
    Choice("curriculum.transfer", "sequential",
           {"merge": "merged grounding transfer", "sequential": "sequential grounding transfer"},
           {"merge": "each output takes its target from the defining word that drives it most, "
                     "in one training cycle (the Discussion's \"merge the results of the two "
                     "motor simulations\")",
            "sequential": "one recall and one training cycle per defining word, in turn"},
           "Fig. 3 runs one recall and one training cycle per defining word"),
    Choice("curriculum.cycle_teaches", None,
           {"all": "every transfer cycle teaching all 8 outputs",
            "driven": "each transfer cycle teaching the outputs its own defining word drives",
            "strongest": "each transfer cycle teaching the outputs its word holds strongest",
            "joint_map": "transfer cycles taught from the demonstrator's joint map (an oracle "
                         "control)"},
           {"all": "each output ends between its defining words' values, the last cycle "
                   "weighing most",
            "driven": "an output is taught by the one cycle whose word, in the learner's own "
                      "recall, drives it"},
           "section 2.3.2 does not say which outputs a cycle corrects",
           only_if=("curriculum.transfer", "sequential")),
    Choice("network.architecture", "modular",
           {"modular": "a modular network", "full": "a fully connected network",
            "recurrent": "an Elman recurrent network (the 2012 follow-up's model, not the "
                         "2006 paper's)"},
           {"modular": "each pair of hidden units feeds one pair of outputs",
            "full": "every hidden unit feeds every output",
            "recurrent": "context units hold the last step's hidden layer, so the output can "
                         "change within an action; it learns by Elman's one-step gradient"},
           "section 2.2 connects four pairs of hidden units to four pairs of outputs"),
    Choice("network.recurrent_outputs", "modular",
           {"modular": "modular recurrent outputs", "full": "fully connected recurrent outputs"},
           {"modular": "each pair of hidden units feeds one pair of outputs",
            "full": "every hidden unit feeds every output"},
           "section 2.2 connects four pairs of hidden units to four pairs of outputs",
           only_if=("network.architecture", "recurrent")),
    Choice("network.proprioception", None,
           {"false": "no proprioception", "true": "proprioception"},
           {"false": "the network hears only the word (and its context)",
            "true": "the imitator's own 8 joint angles feed the hidden units; in a recall the "
                    "body is read at rest"},
           "the 2006 network hears only the word", only_if=("network.architecture",
                                                            "recurrent")),
    Choice("imitation.clamp_target", "false",
           {"true": "the imitation target clamped to [−1, 1]",
            "false": "an unbounded imitation target"},
           {"true": "the target is kept in the outputs' range",
            "false": "the target is f(t+1) as printed"},
           "section 2.3.1 does not bound f(t+1)"),
)


def get(config: dict[str, Any], key: str) -> Any:
    """``config["a"]["b"]`` for ``"a.b"``, or None where the log's config lacks it."""
    node: Any = config
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def _text(value: Any) -> str:
    return str(value).lower() if isinstance(value, bool) else str(value)


@dataclass(frozen=True)
class Ran:
    """What one choice was in this run."""

    choice: Choice
    value: str

    @property
    def name(self) -> str:
        return self.choice.names.get(self.value, f"`{self.choice.key} = {self.value}`")

    @property
    def is_paper(self) -> bool | None:
        """True: the paper as printed; False: a departure; None: the paper is silent."""
        return None if self.choice.paper is None else self.value == self.choice.paper

    @property
    def tag(self) -> str:
        return {True: "the paper's", False: "a departure", None: "a reading"}[self.is_paper]

    def clause(self) -> str:
        """``a velocity servo (`sim.motor = "servo"`, a departure; section 2.2: ...)``."""
        said = "" if self.is_paper else f": {self.choice.paper_says}"
        return f"{self.name} (`{self.choice.key} = \"{self.value}\"`; {self.tag}{said})"

    def explanation(self) -> str:
        phrase = self.choice.phrases.get(self.value)
        return f"{self.name}: {phrase}" if phrase else self.clause()


def model(config: dict[str, Any]) -> list[Ran]:
    """Every model choice of ``CHOICES`` that the config has (and that applies)."""
    out = []
    for choice in CHOICES:
        value = get(config, choice.key)
        if value is None:
            continue
        if choice.only_if is not None and _text(get(config, choice.only_if[0])) != \
                choice.only_if[1]:
            continue
        out.append(Ran(choice, _text(value)))
    return out


def model_sentence(config: dict[str, Any]) -> str:
    """"**Model:** a velocity servo (..., a departure; ...), merged grounding transfer (...)."
    for the report's head: which model ran, and which of its choices are the paper's."""
    ran = model(config)
    if not ran:
        return "The log's config names none of the model's choices (an older log?)."
    text = "**Model:** " + ", ".join(r.clause() for r in ran) + "."
    if all(r.is_paper is not False for r in ran):
        text += " Every choice named here is the paper's as printed."
    return text


@dataclass(frozen=True)
class Outcome:
    """What the departure sentences need of a run's result, per level (ours, the paper's)."""

    final: dict[str, float]  # level name -> our final RMS at test (mean over replications)
    paper_final: dict[str, float]  # level name -> the paper's final RMS
    composite_learned: int  # composite words successful in every replication
    composite_total: int


def _ratio_range(final: dict[str, float], paper: dict[str, float]) -> tuple[float, float] | None:
    ratios = [paper[n] / final[n] for n in final if n in paper and final[n] > 0]
    return (min(ratios), max(ratios)) if ratios else None


def _times(lo: float, hi: float) -> str:
    return f"{lo:.0f}×" if round(lo) == round(hi) else f"{lo:.0f}–{hi:.0f}×"


def departures(config: dict[str, Any], outcome: Outcome) -> list[str]:
    """One sentence per way this run's result departs from the paper's, each saying why, from
    the config that ran (never from what the defaults are)."""
    motor = _text(get(config, "sim.motor"))
    transfer = _text(get(config, "curriculum.transfer"))
    out: list[str] = []
    below = _ratio_range(outcome.final, outcome.paper_final)
    above = _ratio_range(outcome.paper_final, outcome.final)  # ours / paper
    if below and below[0] > 2:
        why = ("the servo drives an arm to the end of its range and holds it there, where the "
               "demonstrator's arm ends too, so the final error measures little more than how "
               "far the wheels rolled" if motor == "servo" else
               f"this motor (`sim.motor = \"{motor}\"`) ends the joints nearer the "
               "demonstrator's than the paper's robots did")
        out.append(f"The final errors are {_times(*below)} smaller than the paper's: {why}.")
    elif above and above[0] > 2:
        why = ("under a force (the paper as printed) the network, which hears only the word "
               "and so answers with a steady output, cannot hold an arm whose load changes or "
               "roll the wheels as far as the demonstrator does"
               if motor == "torque" else
               f"with `sim.motor = \"{motor}\"` the joints end farther from the demonstrator's")
        out.append(f"The final errors are {_times(*above)} larger than the paper's: {why}.")
    teaches = get(config, "curriculum.cycle_teaches")  # None: a log from before the choice
    if outcome.composite_total and outcome.composite_learned < outcome.composite_total:
        if transfer == "sequential" and teaches in (None, "all"):
            out.append(f"Only {outcome.composite_learned} of {outcome.composite_total} words "
                       "learned by description succeed: with sequential transfer (Fig. 3 as "
                       "printed) each defining word's cycle trains every output toward its own "
                       "recall, so each output ends near the even compromise of both words' "
                       "values, not at the one that drives it (`curriculum.cycle_teaches = "
                       "\"all\"`).")
        else:
            teaching = "" if teaches is None else f", `curriculum.cycle_teaches = \"{teaches}\"`"
            out.append(f"Only {outcome.composite_learned} of {outcome.composite_total} words "
                       f"learned by description succeed (`curriculum.transfer = "
                       f"\"{transfer}\"`{teaching}, `sim.motor = \"{motor}\"`).")
    elif outcome.composite_total and transfer == "merge":
        out.append("Every word learned by description succeeds, and the transfer that taught "
                   "them is a departure: it merges the defining words output by output (the "
                   "paper's Discussion), where Fig. 3 prints one cycle per defining word "
                   "(`curriculum.transfer = \"sequential\"`).")
    return out
