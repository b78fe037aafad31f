"""The pidgin-English parser and the lexicon (section 2.3.2)."""

import pytest

from grounding.learner.lexicon import Command, Description, Lexicon, LexiconError


@pytest.fixture
def lex():
    return Lexicon.load()


def test_the_papers_lexicon(lex):
    assert len(lex.words) == 16 and lex.input_units == 26
    assert [len(lex.by_level(i)) for i in range(3)] == [8, 5, 3]
    assert lex.words["GRAB"].parts == ("CLOSE_LEFT_ARM", "CLOSE_RIGHT_ARM")
    assert lex.words["CARRY"].level_name == "HG2"
    assert lex.basic_parts("CARRY") == ["CLOSE_LEFT_ARM", "CLOSE_RIGHT_ARM", "MOVE_FORWARD"]
    assert sorted(w.unit for w in lex.words.values()) == list(range(16))


@pytest.mark.parametrize("text", ["GRAB [is] CLOSE_LEFT_ARM [and] CLOSE_RIGHT_ARM",
                                  "GRAB is CLOSE_LEFT_ARM and CLOSE_RIGHT_ARM",
                                  "grab IS close_left_arm AND close_right_arm",
                                  "GRAB CLOSE_LEFT_ARM CLOSE_RIGHT_ARM"])
def test_fillers_are_ignored_brackets_or_not(lex, text):
    assert lex.parse(text) == Description("GRAB", ("CLOSE_LEFT_ARM", "CLOSE_RIGHT_ARM"))


def test_a_command_is_one_word(lex):
    assert lex.parse("  carry ") == Command("CARRY")


@pytest.mark.parametrize("text, message", [
    ("", "empty line"),
    ("GRAB CARRY", "has 2 words"),
    ("is", "filler word stands where a word should"),
    ("WAVE is and MOVE_FORWARD", "has 2 words"),
    ("WAVE is is ARMS_UP and MOVE_FORWARD", "misplaced filler"),
    ("is WAVE ARMS_UP and MOVE_FORWARD", "misplaced filler"),
])
def test_malformed_utterances(lex, text, message):
    with pytest.raises(LexiconError, match=message):
        lex.parse(text)


@pytest.mark.parametrize("text, message", [
    ("WAVE is ARMS_UPP and MOVE_FORWARD", "unknown word ARMS_UPP; did you mean ARMS_UP"),
    ("WAVE is WAVE and MOVE_FORWARD", "cannot be defined from itself"),
    ("GRAB is OPEN_LEFT_ARM and OPEN_RIGHT_ARM", "GRAB is already defined"),
    ("WAVE is ARMS_UP and ARMS_UP", "two different words"),
])
def test_bad_definitions(lex, text, message):
    with pytest.raises(LexiconError, match=message):
        lex.define(lex.parse(text))


def test_the_lexicon_holds_at_most_the_input_units(lex):
    for i in range(10):
        lex.define(lex.parse(f"W{i} is GRAB and MOVE_FORWARD"))
    with pytest.raises(LexiconError, match="lexicon is full: all 26 input units"):
        lex.define(lex.parse("ONE_MORE is GRAB and MOVE_FORWARD"))


def test_a_lexicon_file_with_words_not_yet_known_is_refused():
    with pytest.raises(LexiconError, match="unknown word B"):
        Lexicon.from_toml('basic = ["A"]\ndescriptions = ["C is A and B"]\n')


def test_to_toml_round_trips(lex):
    lex.define(lex.parse("WAVE is ARMS_UP and MOVE_BACKWARD"))
    again = Lexicon.from_toml(lex.to_toml())
    assert again.words == lex.words


def test_a_sequence_description_is_its_parts_in_turn():
    from grounding.learner.lexicon import LexiconError

    lex = Lexicon.load("sequences")
    word = lex.words["PUSH_THEN_RETREAT"]
    assert word.sequence and word.parts == ("PUSH_LEFT", "MOVE_BACKWARD") and word.level == 2
    assert word.definition == "PUSH_LEFT then MOVE_BACKWARD"
    assert lex.segments("PUSH_THEN_RETREAT") == [["CLOSE_LEFT_ARM", "MOVE_FORWARD"],
                                                 ["MOVE_BACKWARD"]]
    assert lex.segments("CARRY") == [["CLOSE_LEFT_ARM", "CLOSE_RIGHT_ARM", "MOVE_FORWARD"]]
    assert lex.action_steps("PUSH_THEN_RETREAT", 100) == 200
    assert lex.action_steps("CARRY", 100) == 100
    d = lex.parse("BACK_AND_FORTH [is] MOVE_BACKWARD [then] MOVE_FORWARD")
    assert d.sequence and not lex.parse("W is MOVE_BACKWARD and GRAB").sequence
    twice = lex.define(lex.parse("AGAIN is PUSH_THEN_RETREAT then PUSH_THEN_RETREAT"))
    assert lex.action_steps(twice.name, 100) == 400
    with pytest.raises(LexiconError, match="is a sequence .* cannot be done at once"):
        lex.define(lex.parse("BOTH is PUSH_THEN_RETREAT and ARMS_UP"))
    back = Lexicon.from_toml(lex.to_toml())
    assert back.words["AGAIN"].sequence and back.words["CARRY"].sequence is False
