"""One line in, one reply out: what `grounding talk` understands and how its answers read.

The prompt and a script both feed lines here.  A line is an utterance of the pidgin English
(a command or a description, parsed by the lexicon) or a ``:command`` of the session.  A bad
line is answered with one line saying what is wrong, and changes nothing.  The work itself is
done by `grounding.talk.operator.Operator`; this module only chooses what to call and turns
the results into text (the terminal around it is cli/talk.py).
"""

from __future__ import annotations

import difflib
import shlex
from collections.abc import Callable
from dataclasses import dataclass

from grounding.core.errors import GroundingError
from grounding.learner.episode import TrainingError
from grounding.learner.lexicon import Command
from grounding.logging.errors import LogError

from .operator import Operator, OperatorError, Performance, Teaching

HELP = """\
  WORD                      perform a known word, beside the demonstrator performing it too
  NEW is WORD and WORD      teach a new word from two known ones by grounding transfer
                            ("is" and "and" may be left out or bracketed: NEW [is] A [and] B)
  NEW is WORD then WORD     teach a sequence: NEW's action is the first word's, then the
                            second's (the 2012 follow-up's kind of word; docs/RECURRENT.md)
  :words                    the lexicon: each word's unit, level and definition
  :test [WORD ...]          perform every word (or those named) and tabulate the errors
  :teach WORD [EPOCHS]      more teaching epochs for a described word
  :save PATH                write a checkpoint (`grounding talk PATH` starts from it)
  :help                     this help
  :quit                     leave (Ctrl-D too); Ctrl-C while teaching stops after the trial"""

META_COMMANDS = (":words", ":test", ":teach", ":save", ":help", ":quit")

# What the terminal gives a teaching, per word: progress(epochs done, epochs asked), called
# with 0 first; should_stop(), asked between trials; finish(), called when it is over.
Teacher = Callable[[str], tuple[Callable[[int, int], None], Callable[[], bool],
                                Callable[[], None]]]


@dataclass
class Reply:
    ok: bool
    text: str


class Conversation:
    def __init__(self, operator: Operator, teacher: Teacher | None = None):
        self.op = operator
        self.teacher = teacher
        self.done = False
        self.taught: set[str] = set()

    def handle(self, line: str) -> Reply:
        """Answer one line; never raises for bad input (the session goes on)."""
        try:
            stripped = line.strip()
            if stripped.startswith(":"):
                return Reply(True, self._meta(stripped))
            return Reply(True, self._utterance(line))
        except TrainingError as e:
            return Reply(False, f"error: {e}; the network, words and random state are back to "
                                "what they were before")
        except LogError as e:  # a full disk, say: what was learned is still here
            return Reply(False, f"error: {e} (what was learned is kept: :save PATH writes it)")
        except GroundingError as e:  # a bad line: an unknown word, a bad description, ...
            return Reply(False, f"error: {e}")

    # ------------------------------------------------------------ utterances
    def _utterance(self, line: str) -> str:
        utterance = self.op.parse(line)
        if isinstance(utterance, Command):
            return performance_text(self.op.command(utterance.word), self.op.tolerance)
        progress, stop, finish = self._callbacks(utterance.new)
        try:
            teaching = self.op.describe(utterance, progress=progress, should_stop=stop)
        finally:
            finish()
        self.taught.add(utterance.new)
        return teaching_text(teaching, self.op.tolerance)

    def _callbacks(self, name: str):
        if self.teacher is None:
            return None, None, lambda: None
        return self.teacher(name)

    # ------------------------------------------------------------ :commands
    def _meta(self, line: str) -> str:
        try:
            parts = shlex.split(line)
        except ValueError as e:
            raise OperatorError(f"cannot read {line!r}: {e}") from None
        name, args = parts[0].lower(), parts[1:]
        if name == ":help":
            return HELP
        if name == ":quit":
            self.done = True
            return "bye"
        if name == ":words":
            self._no_args(name, args)
            return words_text(self.op, self.taught)
        if name == ":test":
            return test_table(self.op.test(args or None), self.op.tolerance)
        if name == ":save":
            if len(args) != 1:
                raise OperatorError(":save takes one path, e.g. :save wave.npz")
            path = self.op.save(args[0])
            return f"saved {path} (talk from it again: grounding talk {shlex.quote(str(path))})"
        if name == ":teach":
            return self._teach(args)
        near = difflib.get_close_matches(name, META_COMMANDS, n=2, cutoff=0.6)
        hint = f"; did you mean {', '.join(near)}?" if near else "; :help lists them"
        raise OperatorError(f"unknown command {name}{hint}")

    @staticmethod
    def _no_args(name: str, args: list[str]) -> None:
        if args:
            raise OperatorError(f"{name} takes no arguments")

    def _teach(self, args: list[str]) -> str:
        if not 1 <= len(args) <= 2:
            raise OperatorError(":teach takes a described word and optionally a number of "
                                "epochs, e.g. :teach WAVE 20")
        epochs = None
        if len(args) == 2:
            try:
                epochs = int(args[1])
            except ValueError:
                raise OperatorError(f"epochs must be a whole number, got {args[1]!r}") from None
        word = self.op.lexicon.require(args[0].upper())
        if not word.parts:  # checked here too, so no progress bar opens for nothing
            raise OperatorError(f"{word.name} is a basic word: it is learned by imitation, "
                                "not from a description")
        if epochs is not None and epochs < 0:
            raise OperatorError(f"epochs must be >= 0, got {epochs}")
        progress, stop, finish = self._callbacks(word.name)
        try:
            teaching = self.op.teach(word.name, epochs, progress=progress, should_stop=stop)
        finally:
            finish()
        return teaching_text(teaching, self.op.tolerance, again=True)


# ---------------------------------------------------------------------- text
def _signed(values: dict[str, float], unit: str = "") -> str:
    return ", ".join(f"{k} {v:+.2f}{unit}" for k, v in values.items())


def _movement_line(label: str, m) -> str:
    moved = _signed(m.moved) if m.moved else "no joint moved"
    touch = ", ".join(s for s, t in m.forearms_touch_object.items() if t) or "none"
    return (f"  {label:<13}{moved}; base {m.base_forward_m:+.3f} m, object "
            f"{m.object_forward_m:+.3f} m; forearms on the object: {touch}")


def verdict(p: Performance, tolerance: float) -> str:
    if p.success:
        return f"success (every joint within {tolerance:g} rad of the demonstrator's)"
    off = {k: e for k, e in p.final_joint_errors.items() if abs(e) > tolerance}
    return f"not reached: off by more than {tolerance:g} rad at {_signed(off, ' rad')}"


def performance_text(p: Performance, tolerance: float) -> str:
    untaught = "" if p.taught else " [never taught to this imitator: an untrained response]"
    return "\n".join([
        f"{p.word} ({p.level}){untaught}: final RMS {p.final_rms:.3f} rad, average RMS "
        f"{p.average_rms:.3f} rad: {verdict(p, tolerance)}",
        _movement_line("imitator", p.imitator),
        _movement_line("demonstrator", p.demonstrator),
    ])


def teaching_text(t: Teaching, tolerance: float, again: bool = False) -> str:
    w = t.word
    how = "taught" if again else "learned"
    epochs = (f"{t.epochs_done} of {t.epochs_asked} epochs (stopped)" if t.stopped
              else f"{t.epochs_done} epoch{'s' if t.epochs_done != 1 else ''}")
    what = ("with rehearsal of the other words" if t.rehearsed
            else f"on {w.name}'s own input weights")
    lines = [f"{how} {w.name} ({w.level_name}, input unit {w.unit}) = {w.definition}: "
             f"{epochs}, {t.trials} trial{'s' if t.trials != 1 else ''} {what}, "
             f"{t.seconds:.1f} s"]
    if t.epochs_asked == 0:
        lines[0] += " (no teaching asked: --epochs 0 or a config with 0 HG epochs)"
    lines.append(performance_text(t.result, tolerance))
    if not t.result.success:
        lines.append(_new_word_off_text(t, tolerance))
    if t.retained:
        lines.append(_others_text(t, tolerance))
    return "\n".join(lines)


def _new_word_off_text(t: Teaching, tolerance: float) -> str:
    """Where the new word is still off, and how far off its defining words are there: a
    described word repeats their outputs, so it can be no closer than they are."""
    w = t.word
    off = [j for j, e in t.result.final_joint_errors.items() if abs(e) > tolerance]
    parts = {p.word: p for p in t.before if p.word in w.parts}
    there = "; ".join(
        f"{j}: " + ", ".join(f"{name} {parts[name].final_joint_errors[j]:+.2f} rad"
                             for name in w.parts if name in parts)
        for j in off)
    return (f"{w.name} is still off; its defining words themselves, where it is off: {there} "
            f"(a described word repeats their outputs); more epochs: :teach {w.name} [EPOCHS]")


def _others_text(t: Teaching, tolerance: float) -> str:
    """How the other words stand after a teaching: every one that is off, and why."""
    now = sum(p.success for p in t.retained)
    was = sum(p.success for p in t.before)
    text = (f"other words within {tolerance:g} rad: {now}/{len(t.retained)} after, "
            f"{was}/{len(t.before)} before")
    if not t.rehearsed:
        moved = t.moved
        text += ("; none moved: the teaching changed no weight another word uses "
                 "(talk.transfer_learns = word_input)" if not moved
                 else f"; moved although no weight they use changed: {', '.join(moved)}")
    elif t.forgotten:
        text += (f"; lost for now: {', '.join(t.forgotten)} (rehearsed in every epoch but not "
                 f"back yet; more epochs: :teach {t.word.name})")
    if t.off_before:
        text += f"; off before the teaching too: {', '.join(t.off_before)}"
    return text


def test_table(results: list[Performance], tolerance: float) -> str:
    width = max([len(p.word) for p in results] + [4])
    rows = [f"{'word':<{width}}  level  final RMS  average RMS  success"]
    for p in results:
        rows.append(f"{p.word:<{width}}  {p.level:<5}  {p.final_rms:9.3f}  {p.average_rms:11.3f}  "
                    f"{'yes' if p.success else 'no'}")
    ok = sum(p.success for p in results)
    rows.append(f"{ok}/{len(results)} within {tolerance:g} rad of the demonstrator at the last "
                "step")
    return "\n".join(rows)


def words_text(op: Operator, taught: set[str]) -> str:
    words = op.words()
    width = max(len(w.name) for w in words)
    rows = [f"unit  {'word':<{width}}  level  definition"]
    for w in words:
        note = ("   (taught this session)" if w.name in taught
                else "" if op.is_taught(w.name) else "   (not taught yet)")
        rows.append(f"{w.unit:4d}  {w.name:<{width}}  {w.level_name:<5}  {w.definition}{note}")
    rows.append(f"{op.free_units} of {op.lexicon.input_units} input units free")
    return "\n".join(rows)
