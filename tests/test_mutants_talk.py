"""The prompt's sentences from constructed records (talk/conversation.py): the lists they join
(both forearms on the object, several words moved or lost), a joint exactly at the tolerance
(within it, as the success rule says)."""

from __future__ import annotations

from grounding.core.names import Word
from grounding.sim.perform import ActionSummary
from grounding.talk import conversation as c
from grounding.talk.results import Performance, Teaching

JOINTS = ("left_shoulder", "right_shoulder")


def _summary(touch: dict[str, bool]) -> ActionSummary:
    return ActionSummary(final_angles=dict.fromkeys(JOINTS, 0.0),
                         angle_change=dict.fromkeys(JOINTS, 0.0), max_base_tilt_deg=0.0,
                         base_forward_m=0.0, object_forward_m=0.0, forearms_touch_object=touch)


def _perf(word: str, rms: float, success: bool, errors: dict[str, float] | None = None,
          touch: dict[str, bool] | None = None) -> Performance:
    s = _summary(touch or {"left": False, "right": False})
    return Performance(word, "BG", rms, rms, success, True,
                       errors or dict.fromkeys(JOINTS, 0.0), s, s)


def test_a_movement_line_names_every_forearm_on_the_object_or_none():
    both = c._movement_line("imitator", _summary({"left": True, "right": True}))
    assert both.endswith("forearms on the object: left, right")
    none = c._movement_line("imitator", _summary({"left": False, "right": False}))
    assert none.endswith("forearms on the object: none")


def _teaching(learns: str, before: list[Performance], retained: list[Performance],
              result: Performance | None = None) -> Teaching:
    return Teaching(Word("AB", 20, 1, ("A", "B")), "HG1", learns, 1, 1, 1, 0.0, 0.0, False,
                    result or _perf("AB", 0.5, False), before, retained)


def test_the_words_that_moved_or_were_lost_are_each_named():
    before = [_perf("A", 0.1, True), _perf("B", 0.1, True), _perf("C", 0.1, True)]
    after = [_perf("A", 0.2, False), _perf("B", 0.3, False), _perf("C", 0.1, True)]
    moved = c._others_text(_teaching("word_input", before, after), 0.1)
    assert moved.endswith("; moved although no weight they use changed: A, B")
    lost = c._others_text(_teaching("all", before, after), 0.1)
    assert "; lost for now: A, B (rehearsed in every epoch" in lost


def test_a_joint_exactly_at_the_tolerance_is_not_off():
    result = _perf("AB", 0.2, False, {"left_shoulder": 0.25, "right_shoulder": -0.25})
    parts = [_perf("A", 0.1, True, {"left_shoulder": 0.5, "right_shoulder": 0.0}),
             _perf("B", 0.1, True, {"left_shoulder": 0.0, "right_shoulder": 0.5})]
    text = c._new_word_off_text(_teaching("word_input", parts, parts, result), 0.25)
    assert "where it is off:  (a described word" in text  # neither joint is past 0.25
    text = c._new_word_off_text(_teaching("word_input", parts, parts, result), 0.2)
    assert ("where it is off: left_shoulder: A +0.50 rad, B +0.00 rad; right_shoulder: "
            "A +0.00 rad, B +0.50 rad (a described") in text


def test_a_talk_log_taken_since_it_was_looked_at_is_passed_over(tmp_path):
    """A name that looked free but cannot be made (here a dangling link: exists() says no, the
    exclusive create refuses) is skipped for the next one, as one another session took."""
    import os

    from fake_logs import FAKE_URDF

    from grounding.learner.lexicon import Lexicon
    from grounding.talk.log import TalkLog

    os.symlink(tmp_path / "nowhere", tmp_path / "talk-000.mcap")
    log = TalkLog(tmp_path, urdf=FAKE_URDF, config_toml="", run={}, talk={})
    try:
        log.open(Lexicon.load(), 0)
        assert log.paths == [tmp_path / "talk-001.mcap"]
    finally:
        log.close()
    assert (tmp_path / "talk-001.mcap").stat().st_size > 0


def test_a_checkpoint_copied_into_a_run_folder_is_said_to_be_another_runs(run, tmp_path):
    import json
    from dataclasses import replace

    from grounding.core import runfolder
    from grounding.learner.checkpoint import Checkpoint
    from grounding.talk.operator import find_checkpoint, identity_warnings

    own = "run-here"
    (run / runfolder.MANIFEST).write_text(json.dumps(runfolder.manifest(
        replications=1, seed=0, log_level="off", status="complete", command="", run_id=own)))
    cp = Checkpoint.load(find_checkpoint(run))
    other = replace(cp, run_id="run-elsewhere")
    copied = other.save(run / runfolder.CHECKPOINTS / "copied.npz")
    (said,) = identity_warnings(copied, other)
    assert said.startswith(f"{copied.resolve()} is not this run folder's own checkpoint: it "
                           f"belongs to run run-elsewhere, the folder {run.resolve()} to run "
                           f"{own} (copied in?)")
    assert identity_warnings(copied, replace(cp, run_id=own)) == []
    loose = other.save(tmp_path / "loose.npz")  # a :save of its own, anywhere
    assert identity_warnings(loose, other) == []


def test_a_word_whose_name_ends_in_x_is_performed_by_its_name(run):
    from grounding.talk.operator import Operator

    with Operator.open(run, stage="HG1", epochs=0, log=False) as op:
        op.describe(op.parse("WAX is LIFT_LEFT_ARM and MOVE_BACKWARD"))
        assert op.command("[WAX]").word == op.command("wax").word == "WAX"


def test_a_talk_logs_live_view_is_drawn_from_the_same_head_as_its_file(tmp_path):
    """The live view builds its scene from the metadata the file's head holds: a session run
    with another object size shows that object, not the paper's (a view given no metadata, or
    another record, would draw the default box)."""
    from grounding.learner.lexicon import Lexicon
    from grounding.logging.rerun.scene import Scene
    from grounding.sim.urdf import robot_urdf
    from grounding.talk.log import TalkLog

    urdf = robot_urdf()
    size = [0.31, 0.47, 0.29]
    log = TalkLog(tmp_path, urdf=urdf, config_toml=f"[sim]\nobject_size = {size}\n", run={},
                  talk={}, live=f"save={tmp_path / 'live.rrd'}")
    try:
        sink = log.open(Lexicon.load(), 0)
        assert sink is log._live
        assert list(log._live.scene.object_size) == size
        assert Scene.from_metadata(urdf, {}).object_size != log._live.scene.object_size
        assert log._live.words == log._words(Lexicon.load())
    finally:
        log.close()


def test_a_sequence_taught_at_the_prompt_that_the_log_cannot_hold_is_refused(run):
    """A sequence's parts in turn add up: past the log's step within an action (a uint16) the
    description is refused before anything is taught, as a lexicon with such a sequence is."""
    from dataclasses import replace

    import pytest

    from grounding.learner.lexicon import LexiconError
    from grounding.talk.operator import Operator

    with Operator.open(run, stage="HG1", epochs=0, log=False) as op:
        before = dict(op.lexicon.words)
        spa = 32_768  # two actions of it are one step past 65,535
        op.config = replace(op.config, curriculum=replace(op.config.curriculum,
                                                          steps_per_action=spa))
        with pytest.raises(LexiconError, match=r"^TWICE lasts 65,536 control steps, more than "
                                               r"the log's step within an action holds "
                                               r"\(65,535, a uint16\): it cannot be logged$"):
            op.describe(op.parse("TWICE is CLOSE_LEFT_ARM then CLOSE_RIGHT_ARM"))
        assert op.lexicon.words == before
        op.config = replace(op.config, curriculum=replace(op.config.curriculum,
                                                          steps_per_action=spa - 1))
        op._check_description(op.parse("TWICE is CLOSE_LEFT_ARM then CLOSE_RIGHT_ARM"))
