"""The lexicon and the pidgin-English parser (section 2.3.2).

Two kinds of utterance exist: a *command* names one known word; a *description* names a new
word and two known ones ("GRAB [is] CLOSE_LEFT_ARM [and] CLOSE_RIGHT_ARM"), the filler words
being dropped by the parser (note 2 of the paper), brackets or not.  A description whose two
words are joined by "then" (``SEQUENCE``; "REACH_AND_TAKE is OPEN_ARMS then GRAB") is a
sequence, the 2012 follow-up's kind of word and not the 2006 paper's: its action is its first
word's steps followed by its second's, so it lasts as long as both.  A sequence cannot be
done at once with another word, so it is never a part of an "and" description.  The lexicon
is data (a TOML file), so the training curriculum, the demonstrator's composite actions and
the operator's prompt all read the same definitions.
"""

from __future__ import annotations

import difflib
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from grounding.core import inputs
from grounding.core.errors import GroundingError
from grounding.core.names import SEQUENCE, Word, segments


class LexiconError(GroundingError):
    """A bad utterance or lexicon file; the message is one line meant for the user."""


# A lexicon file's keys, and what each holds
KEYS = {"input_units": "a whole number > 0", "filler_words": "a list of words",
        "basic": "a list of words", "descriptions": "a list of descriptions (strings)"}


def _check_keys(data: dict, where: str) -> None:
    """Unknown keys and wrong types refused, as a config's are (a misspelled key would
    otherwise drop its words without a word)."""
    for key, value in data.items():
        if key not in KEYS:
            near = difflib.get_close_matches(key, list(KEYS), n=1)
            hint = f" (did you mean {near[0]}?)" if near else f"; it takes {', '.join(KEYS)}"
            raise LexiconError(f"{where}: unknown key {key!r}{hint}")
        if key == "input_units":
            ok = isinstance(value, int) and not isinstance(value, bool) and value > 0
        else:
            ok = isinstance(value, list) and all(isinstance(v, str) for v in value)
        if not ok:
            raise LexiconError(f"{where}: {key} must be {KEYS[key]}, got {value!r}")


@dataclass(frozen=True)
class Command:
    word: str


@dataclass(frozen=True)
class Description:
    new: str
    parts: tuple[str, str]
    sequence: bool = False  # "NEW is A then B"


@dataclass
class Lexicon:
    input_units: int = 26
    filler_words: tuple[str, ...] = ("is", "and")
    words: dict[str, Word] = field(default_factory=dict)

    # ----------------------------------------------------------------- building
    @classmethod
    def from_toml(cls, text: str, where: str = "lexicon") -> Lexicon:
        """A lexicon from its TOML; ``where`` names it in errors (its file)."""
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise LexiconError(f"{where} is not valid TOML: {e}") from None
        _check_keys(data, where)
        lex = cls(input_units=data.get("input_units", 26),
                  filler_words=tuple(w.lower() for w in data.get("filler_words", ["is", "and"])))
        for name in data.get("basic", []):
            lex.add_basic(name)
        for text_ in data.get("descriptions", []):
            utterance = lex.parse(text_)
            if not isinstance(utterance, Description):
                raise LexiconError(f"lexicon: {text_!r} is not a description")
            lex.define(utterance)
        return lex

    @classmethod
    def load(cls, path: str | Path | None = None) -> Lexicon:
        """The lexicon at ``path``, or the paper's (``configs/lexicon.toml``).  A bare name
        (no folder, no ``.toml``) is one of the package's lexicons, ``configs/lexicons/``."""
        if path is None:
            return cls.from_toml(resources.files("grounding.configs")
                                 .joinpath("lexicon.toml").read_text())
        if isinstance(path, str) and "/" not in path and not path.endswith(".toml"):
            folder = resources.files("grounding.configs").joinpath("lexicons")
            names = sorted(f.name.removesuffix(".toml") for f in folder.iterdir()
                           if f.name.endswith(".toml"))
            if path not in names:
                raise LexiconError(f"unknown lexicon {path!r}: give a .toml file, or one of "
                                   f"the package's: {', '.join(names)}")
            return cls.from_toml(folder.joinpath(f"{path}.toml").read_text())
        try:
            text = inputs.read_text(path, "lexicon")
        except inputs.InputError as e:
            raise LexiconError(str(e)) from None
        return cls.from_toml(text, f"lexicon {path}")

    def _check_room(self, name: str) -> None:
        if name in self.words:
            raise LexiconError(f"{name} is already defined ({self.words[name].definition}); "
                               "a word is defined once")
        if len(self.words) >= self.input_units:
            raise LexiconError(f"the lexicon is full: all {self.input_units} input units are "
                               f"taken, so {name} cannot be added")

    def add_basic(self, name: str) -> Word:
        name = self._normalise(name)
        self._check_word_name(name)
        self._check_room(name)
        word = Word(name, len(self.words), 0)
        self.words[name] = word
        return word

    def define(self, d: Description) -> Word:
        """Add the word a description defines (its level follows from its parts)."""
        self._check_word_name(d.new)
        if d.new in d.parts:
            raise LexiconError(f"{d.new} cannot be defined from itself")
        self._check_room(d.new)
        for part in d.parts:
            self.require(part)
        if d.parts[0] == d.parts[1] and not d.sequence:
            raise LexiconError(f"{d.new} needs two different words, got {d.parts[0]} twice")
        if not d.sequence:
            for part in d.parts:
                if self.words[part].sequence:
                    raise LexiconError(
                        f"{part} is a sequence ({self.words[part].definition}) and cannot be "
                        f"done at once with another word: describe {d.new} with {SEQUENCE}")
        level = 1 + max(self.words[p].level for p in d.parts)
        word = Word(d.new, len(self.words), level, tuple(d.parts), d.sequence)
        self.words[d.new] = word
        return word

    # ----------------------------------------------------------------- parsing
    def _normalise(self, token: str) -> str:
        return token.strip().strip("[]").upper()

    def _is_filler(self, token: str) -> bool:
        """A filler word, or the sequence's "then" (a connective the parser drops too)."""
        return token.strip("[]").lower() in (*self.filler_words, SEQUENCE)

    def _check_word_name(self, name: str) -> None:
        if not name or self._is_filler(name):
            raise LexiconError(f"{name or 'an empty name'!r} is a filler word and cannot name "
                               "an action")
        if not all(c.isalnum() or c == "_" for c in name):
            raise LexiconError(f"{name!r} is not a word: use letters, digits and '_'")

    def parse(self, text: str) -> Command | Description:
        """Split an utterance into a command or a description (words not checked yet).

        The expected shapes are ``WORD`` and ``NEW [is] KNOWN [and] KNOWN``; a filler where a
        word must stand ("GRAB is and MOVE_FORWARD") is an error, as is any other count.
        """
        tokens = text.replace("[", " [").replace("]", "] ").split()
        tokens = [t for t in tokens if t.strip("[]")]
        if not tokens:
            raise LexiconError("empty line: type a command (a word) or a description "
                               "(NEW is WORD and WORD, or NEW is WORD then WORD)")
        content = [t for t in tokens if not self._is_filler(t)]
        fillers = [t for t in tokens if self._is_filler(t)]
        if len(content) == 1 and not fillers:
            return Command(self._normalise(content[0]))
        if len(content) == 3:
            # fillers may only stand between the words, at most one in each gap
            positions = [i for i, t in enumerate(tokens) if not self._is_filler(t)]
            gaps = (positions[0], positions[1] - positions[0] - 1,
                    positions[2] - positions[1] - 1, len(tokens) - positions[2] - 1)
            if gaps[0] or gaps[3] or gaps[1] > 1 or gaps[2] > 1:
                raise LexiconError(f"misplaced filler word in {text.strip()!r}: write "
                                   "NEW is WORD and WORD")
            new, a, b = (self._normalise(t) for t in content)
            between = tokens[positions[1] + 1:positions[2]]
            return Description(new, (a, b), any(t.strip("[]").lower() == SEQUENCE
                                                for t in between))
        if len(content) <= 1:
            raise LexiconError(f"a filler word stands where a word should in {text.strip()!r}: "
                               "a command is one word, a description NEW is WORD and WORD")
        raise LexiconError(f"{text.strip()!r} has {len(content)} words: a command is one word, "
                           "a description three (NEW is WORD and WORD)")

    # ----------------------------------------------------------------- queries
    def require(self, name: str) -> Word:
        try:
            return self.words[name]
        except KeyError:
            near = difflib.get_close_matches(name, list(self.words), n=3, cutoff=0.5)
            hint = f"; did you mean {', '.join(near)}?" if near else ""
            raise LexiconError(f"unknown word {name}{hint}") from None

    def basic_parts(self, name: str) -> list[str]:
        """The basic words a word is made of, in definition order (CARRY: the GRAB arms and
        MOVE_FORWARD) — what the demonstrator performs for it (a sequence: over its
        ``segments``)."""
        word = self.require(self._normalise(name))
        if not word.parts:
            return [word.name]
        return [b for part in word.parts for b in self.basic_parts(part)]

    def segments(self, name: str) -> list[list[str]]:
        """What the demonstrator performs for a word, one action's steps after another: the
        basic words done at once in each (one segment for any word but a sequence, whose
        segments are its first word's and then its second's)."""
        word = self.require(self._normalise(name))
        if not word.sequence:
            return [self.basic_parts(word.name)]
        return [seg for part in word.parts for seg in self.segments(part)]

    def action_steps(self, name: str, steps_per_action: int) -> int:
        """How many control steps the word's action lasts."""
        return steps_per_action * segments(self.require(self._normalise(name)), self.words)

    def by_level(self, level: int) -> list[Word]:
        return [w for w in self.words.values() if w.level == level]

    def by_unit(self) -> list[str]:
        return [w.name for w in sorted(self.words.values(), key=lambda w: w.unit)]

    @property
    def max_level(self) -> int:
        return max((w.level for w in self.words.values()), default=0)

    def to_toml(self) -> str:
        """The lexicon back as TOML, in unit order, so a checkpoint or log carries the words
        taught after training too."""
        basic = [w.name for w in self.words.values() if not w.parts]
        desc = [f"{w.name} [is] {w.parts[0]} [{w.connective}] {w.parts[1]}"
                for w in sorted(self.words.values(), key=lambda w: w.unit) if w.parts]
        lines = [f"input_units = {self.input_units}",
                 f"filler_words = [{', '.join(repr(f) for f in self.filler_words)}]",
                 "basic = [" + ", ".join(f'"{b}"' for b in basic) + "]",
                 "descriptions = [" + ", ".join(f'"{d}"' for d in desc) + "]"]
        return "\n".join(lines) + "\n"
