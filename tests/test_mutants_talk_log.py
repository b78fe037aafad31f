"""An operator session's log head and a word taught again (talk/log.py, talk/operator.py).

Written for the mutation run (bench/mutation.py, docs/TESTING.md): a talk log of a network of
another size read back by the project's own reader, and ``:teach`` of a sequence word whose
parts in turn no longer fit the log's step within an action, on a copy of the smoke run
(conftest ``run``), without a log.
"""

from __future__ import annotations

from dataclasses import replace

import pytest
from fake_logs import FAKE_URDF

from grounding.learner.lexicon import Lexicon, LexiconError
from grounding.logging import cdr
from grounding.logging.reader import read_log
from grounding.logging.schema import N_HIDDEN
from grounding.talk.log import TalkLog
from grounding.talk.operator import Operator

TWICE = "TWICE is CLOSE_LEFT_ARM then CLOSE_RIGHT_ARM"
SPA = 32_768  # two actions of it are one step past the uint16 step within an action


def test_a_talk_logs_head_says_the_sessions_hidden_units(tmp_path):
    """A session of a 5-hidden-unit network writes a log whose schema record says 5 hidden
    units and the step payload of 5 (cdr.step_layout(5)), not the paper's 8: `grounding
    analyze` decodes the steps by what the head says."""
    hidden = 5
    assert hidden != N_HIDDEN
    log = TalkLog(tmp_path, urdf=FAKE_URDF, config_toml="", run={}, talk={},
                  hidden_units=hidden)
    try:
        log.open(Lexicon.load(), 0)
        assert log.paths == [tmp_path / "talk-000.mcap"]
    finally:
        log.close()
    schema = read_log(log.path).metadata["schema"]
    assert schema["hidden_units"] == str(hidden)
    assert schema["step_cdr_size"] == str(cdr.step_layout(hidden).size)
    assert cdr.step_layout(hidden).size != cdr.step_layout(N_HIDDEN).size


def test_teaching_again_a_sequence_the_log_cannot_hold_is_refused_before_any_epoch(
        run, monkeypatch):
    """``:teach TWICE`` checks TWICE's description as it stands, a sequence: once the
    actions are 32,768 steps, its parts in turn last 65,536 steps, past the log's uint16
    step within an action, and it is refused with the same words a new description gets,
    nothing taught (a spy in place of the teaching records whether it was reached).  One
    step shorter, the same call goes on to the teaching."""
    with Operator.open(run, stage="HG1", epochs=0, log=False) as op:
        op.describe(op.parse(TWICE))
        assert op.lexicon.words["TWICE"].sequence
        taught = []
        monkeypatch.setattr(op, "_teach", lambda word, *rest: taught.append(word.name))
        op.config = replace(op.config, curriculum=replace(op.config.curriculum,
                                                          steps_per_action=SPA))
        with pytest.raises(LexiconError, match=r"^TWICE lasts 65,536 control steps, more than "
                                               r"the log's step within an action holds "
                                               r"\(65,535, a uint16\): it cannot be logged$"):
            op.teach("TWICE")
        assert taught == []
        op.config = replace(op.config, curriculum=replace(op.config.curriculum,
                                                          steps_per_action=SPA - 1))
        op.teach("TWICE")
        assert taught == ["TWICE"]
