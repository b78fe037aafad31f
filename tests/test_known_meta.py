"""What the analysis reads of a run from its logs' heads (analysis/meta.py, source.py), on
metadata and folders written by hand: a word's level from its description, the stages'
epochs and offsets, the modules, and what is odd about a run folder."""

from __future__ import annotations

import json
import shutil

import polars as pl
import pytest
from known_support import Plan, known_act, known_meta, write_known_run

from grounding.analysis.errors import AnalysisError
from grounding.analysis.meta import level_names, parse_lexicon, run_meta
from grounding.analysis.output import parquet_bytes
from grounding.analysis.source import open_run


def test_a_words_level_is_one_more_than_its_highest_defining_word():
    words = parse_lexicon({"basic": ["a", "B"], "filler_words": ["IS", "plus"],
                           "descriptions": ["ab is a plus b", "X [is] AB [plus] A",
                                            "Y B X", "Z is [Y] plus [b]"]}, "here")
    assert words == {"A": (0, (), False), "B": (0, (), False), "AB": (1, ("A", "B"), False),
                     "X": (2, ("AB", "A"), False), "Y": (3, ("B", "X"), False),
                     "Z": (4, ("Y", "B"), False)}
    default = parse_lexicon({"basic": ["A", "B"], "descriptions": ["C is A and B",
                                                                   "D is C [then] A"]}, "here")
    assert default["C"] == (1, ("A", "B"), False)
    assert default["D"] == (2, ("C", "A"), True)  # a sequence


@pytest.mark.parametrize("text", ["C is A", "C is A and B and A", "C is A and D", "is A and B"])
def test_a_description_the_parser_cannot_read_is_refused(text):
    with pytest.raises(AnalysisError, match="here: the log's lexicon has a description it "
                                            "cannot read"):
        parse_lexicon({"basic": ["A", "B"], "descriptions": [text]}, "here")


def test_the_run_meta_is_the_logs_config_lexicon_and_body():
    plan = Plan(epochs=(3, 4, 5), steps=7, transfer="sequential", tolerance=0.05,
                module_size=4)
    meta = known_meta(plan)
    assert [(w.name, w.unit, w.level) for w in meta.words] == [
        ("CLOSE_LEFT_ARM", 0, 0), ("CLOSE_RIGHT_ARM", 1, 0), ("MOVE_FORWARD", 2, 0),
        ("GRAB", 3, 1), ("CARRY", 4, 2)]
    assert meta.epochs == {"BG": 3, "HG1": 4, "HG2": 5, "TEST": 1}
    assert meta.offsets == {0: 0, 1: 3, 2: 7, 3: 12}
    assert meta.boundaries == [("BG", 0, 3), ("HG1", 3, 7), ("HG2", 7, 12)]
    assert meta.training_epochs == 12
    assert (meta.steps_per_action, meta.transfer, meta.module_size, meta.n_hidden) == (
        7, "sequential", 4, 8)
    assert meta.success_tolerance == 0.05 and meta.architecture == "modular"
    assert meta.modules == [("module 0", [0, 1, 2, 3]), ("module 1", [4, 5, 6, 7])]
    assert known_meta().modules[3] == ("wheels", [6, 7])
    assert meta.word("GRAB").parts == ("CLOSE_LEFT_ARM", "CLOSE_RIGHT_ARM")
    assert [w.name for w in meta.composite] == ["GRAB", "CARRY"]
    assert meta.by_unit[4].name == "CARRY"
    assert meta.run == {"seed": "0", "replication": "0"}
    assert "[curriculum]" in meta.config_toml and meta.config["curriculum"]["bg_epochs"] == 3
    assert "descriptions" in meta.lexicon_toml
    assert meta.outputs.logged and not meta.session


def test_free_input_units_are_not_words():
    metadata = Plan().metadata()
    metadata["schema"] |= {"n_words": "7", "word.5": "", "word.6": ""}
    assert len(run_meta(metadata, "here").words) == 5
    assert run_meta(metadata | {"talk": {"session": "talk-000.mcap"}}, "here").session


@pytest.mark.parametrize("change, message", [
    (lambda m: m.pop("config"), "no 'config' metadata record"),
    (lambda m: m.pop("lexicon"), "no 'lexicon' metadata record"),
    (lambda m: m["config"].update(toml="[broken"), "'config' metadata is not TOML"),
    (lambda m: m["schema"].update({"word.1": "NOPE"}), "words NOPE of the log are not in"),
    (lambda m: m["config"].update(toml=m["config"]["toml"].replace("bg_epochs", "bg")),
     "the log's config has no curriculum.bg_epochs"),
    (lambda m: m["config"].update(toml=m["config"]["toml"].replace("[scoring]", "[x]")),
     "the log's config has no scoring.success_tolerance"),
])
def test_metadata_the_analysis_cannot_use_is_one_line_naming_the_log(change, message):
    metadata = Plan().metadata()
    change(metadata)
    with pytest.raises(AnalysisError, match=message) as e:
        run_meta(metadata, "rep-007.mcap")
    assert str(e.value).startswith("rep-007.mcap: ")


def test_level_codes_are_named():
    names = pl.DataFrame({"level": [0, 1, 2, 3, 15, 16]}).select(level_names(pl.col("level")))
    assert names.to_series().to_list() == ["BG", "HG1", "HG2", "HG3", "HG15", None]


def test_a_table_is_written_as_parquet_bytes():
    frame = pl.DataFrame({"a": [1, 2], "b": ["x", "y"]})
    import io

    assert pl.read_parquet(io.BytesIO(parquet_bytes(frame))).equals(frame)


# ------------------------------------------------------------------ a run folder
@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return write_known_run(tmp_path_factory.mktemp("meta") / "run", Plan(replications=3),
                           known_act)


def _copy(run, tmp_path):
    return shutil.copytree(run, tmp_path / "run")


def test_a_complete_run_folder_opens_with_no_notes(run):
    opened = open_run(run)
    assert opened.is_folder and opened.name == "run" and opened.status == "complete"
    assert [(r.replication, r.path.name) for r in opened.logs] == [
        (0, "rep-000.mcap"), (1, "rep-001.mcap"), (2, "rep-002.mcap")]
    assert opened.notes == [] and opened.summary["replications_completed"] == 3
    assert opened.manifest["replications"] == 3 and opened.verify


def test_a_single_log_is_its_own_run(run):
    opened = open_run(run / "rep-002.mcap", verify=False)
    assert not opened.is_folder and opened.summary is None and opened.manifest is None
    assert [r.replication for r in opened.logs] == [2] and opened.status == "unknown"
    assert not opened.verify


def test_what_is_odd_about_a_folder_becomes_a_note(run, tmp_path):
    folder = _copy(run, tmp_path)
    (folder / "rep-001.mcap").unlink()
    manifest = json.loads((folder / "manifest.json").read_text())
    (folder / "manifest.json").write_text(json.dumps(manifest | {"status": "interrupted"}))
    opened = open_run(folder)
    assert [r.replication for r in opened.logs] == [0, 2]
    assert opened.notes == [
        "Logs listed in the manifest are missing: rep-001.mcap.",
        "The manifest says the run is 'interrupted': it did not finish, so later stages and "
        "the test may be missing from some replications."]
    (folder / "manifest.json").unlink()
    opened = open_run(folder)
    assert opened.notes == ["The folder has no manifest.json (killed before the runner wrote "
                            "it?); analysed the 2 rep-*.mcap logs found in it."]
    assert opened.status == "unknown"


def test_logs_that_disagree_on_their_replication_are_numbered_in_file_order(run, tmp_path):
    folder = _copy(run, tmp_path)
    shutil.copy(folder / "rep-000.mcap", folder / "rep-002.mcap")  # two "replication 0"s
    opened = open_run(folder)
    assert [(r.replication, r.path.name) for r in opened.logs] == [
        (0, "rep-000.mcap"), (1, "rep-001.mcap"), (2, "rep-002.mcap")]
    assert opened.notes == ["Logs disagree on their replication numbers; numbered them in file "
                            "order."]


def test_logs_of_different_runs_are_refused_and_a_different_config_noted(tmp_path):
    a = write_known_run(tmp_path / "a", Plan(replications=1), known_act)
    b = write_known_run(tmp_path / "b", Plan(replications=1, epochs=(2, 2, 1)), known_act)
    c = write_known_run(tmp_path / "c", Plan(replications=1, tolerance=0.2), known_act)
    (a / "manifest.json").unlink()
    shutil.copy(b / "rep-000.mcap", a / "rep-001.mcap")
    with pytest.raises(AnalysisError, match="rep-001.mcap: its lexicon or curriculum differs"):
        open_run(a)
    shutil.copy(c / "rep-000.mcap", a / "rep-001.mcap")
    notes = open_run(a).notes
    assert notes[-1] == ("rep-001.mcap's config differs from rep-000.mcap's (beyond the lexicon "
                         "and curriculum); the report shows the first.")
