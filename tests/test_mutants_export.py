"""The parquet export's and the figures' file paths, the ones the known answers leave unseen
(analysis/export.py, output.py, columns.py): an export checks every chunk's CRC unless told not
to, goes to its default folder from a path as from an opened run, names itself in its refusals
and names the file a failed write was for; a figure's PNG is a PNG at the report's DPI and
compression whatever matplotlib's settings, and its figure is closed; a misspelt name is told
its three nearest names."""

from __future__ import annotations

import io
import struct
import zlib
from pathlib import Path

import matplotlib
import polars as pl
import pytest
from known_support import Plan, known_act, write_known_log, write_known_run
from mcap.reader import make_reader

from grounding.analysis import plots, scan_run
from grounding.analysis.columns import _literal_strings, _unknown, check_enum_filters
from grounding.analysis.errors import AnalysisError
from grounding.analysis.export import export_parquet
from grounding.analysis.output import png_bytes
from grounding.core.files import FileExistsWriteError
from grounding.logging.errors import LogFormatError

matplotlib.use("Agg")


def _channel_topics(path: Path) -> dict[int, str]:
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    return {c.id: c.topic for c in summary.channels.values()}


def _break_a_chunks_crc(path: Path, topic: str) -> None:
    """The stored CRC of the first chunk that holds only ``topic``'s messages made wrong (its
    data intact, the data section's CRC made right again): only a CRC check can see it."""
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    ids = {c.id for c in summary.channels.values() if c.topic == topic}
    chunk = next(c for c in summary.chunk_indexes if set(c.message_index_offsets) <= ids
                 and c.message_index_offsets)
    b = bytearray(path.read_bytes())
    at = chunk.chunk_start_offset
    assert b[at] == 0x06  # a Chunk record: opcode, length, start, end, size, then the CRC
    b[at + 1 + 8 * 4] ^= 0xFF
    footer = len(b) - 8 - (1 + 8 + 8 + 8 + 4)
    assert b[footer] == 0x02
    data_end = struct.unpack_from("<Q", b, footer + 9)[0] - (1 + 8 + 4)
    assert b[data_end] == 0x0F
    struct.pack_into("<I", b, data_end + 9, zlib.crc32(b[:data_end]))
    path.write_bytes(b)


@pytest.mark.parametrize("topic", ["/step", "/trial"])
def test_an_export_checks_every_chunks_crc_unless_told_not_to(tmp_path, topic):
    log = tmp_path / "rep-000.mcap"
    write_known_log(log, Plan(), known_act, chunk_size=1)  # a chunk per record
    assert topic in _channel_topics(log).values()
    _break_a_chunks_crc(log, topic)
    with pytest.raises(LogFormatError, match="CRC mismatch"):
        export_parquet(log, tmp_path / "checked")
    assert not (tmp_path / "checked").exists()
    out = export_parquet(log, tmp_path / "unchecked", verify_crc=False)
    assert pl.read_parquet(out / "steps.parquet").height == 164
    assert pl.read_parquet(out / "trials.parquet").height == 29


def test_an_export_of_a_path_goes_to_its_default_folder_and_names_itself_when_refused(
        tmp_path):
    run = write_known_run(tmp_path / "run", Plan(), known_act)
    out = export_parquet(str(run))
    assert out == run / "parquet"
    assert pl.read_parquet(out / "steps.parquet").height == 164
    with pytest.raises(FileExistsWriteError, match=r"already exists; a parquet export is never"):
        export_parquet(run)


@pytest.mark.parametrize("message, first", [("no space left\non device", "no space left"),
                                            ("", "ComputeError")])
def test_a_failed_write_names_the_file_and_the_first_line_of_polars_error(
        tmp_path, monkeypatch, message, first):
    run = write_known_run(tmp_path / "run", Plan(), known_act)

    def full_disk(self, path, **kw):
        raise pl.exceptions.ComputeError(message)

    monkeypatch.setattr(pl.LazyFrame, "sink_parquet", full_disk)
    with pytest.raises(AnalysisError) as caught:
        export_parquet(run, tmp_path / "out")
    assert str(caught.value) == f"{tmp_path / 'out' / 'steps.parquet'}: cannot write ({first})"
    assert not (tmp_path / "out").exists()


def test_a_figure_is_a_png_at_the_reports_dpi_and_compression_and_is_closed():
    import matplotlib.pyplot as plt
    from PIL import Image

    fig = plt.figure(figsize=(2.0, 1.5), dpi=37)  # its own dpi is not the report's
    fig.add_subplot().plot([0, 1], [1, 0])
    other = plt.figure()  # the current figure is another one
    want = io.BytesIO()
    fig.savefig(want, format="png", dpi=plots.DPI, pil_kwargs={"compress_level": 3})
    with matplotlib.rc_context({"savefig.format": "pdf", "savefig.dpi": 50}):
        data = png_bytes(fig)
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert Image.open(io.BytesIO(data)).size == (2 * plots.DPI, int(1.5 * plots.DPI))
    assert data == want.getvalue()  # compress_level 3, not PIL's default 6
    assert not plt.fignum_exists(fig.number) and plt.fignum_exists(other.number)
    plt.close(other)


def test_a_misspelt_name_is_told_its_three_nearest():
    assert _unknown("w", "GRAB", ["GRAB1", "GRAB2", "GRAB3", "GRAB4"]) == (
        "w holds no 'GRAB' (nearest: GRAB4, GRAB3, GRAB2), so a filter comparing with it "
        "selects all rows or none; its values are GRAB1, GRAB2, GRAB3, GRAB4")


def test_the_names_a_literal_holds_are_its_strings_and_its_lists_strings():
    assert _literal_strings(pl.lit("X")) == ["X"]
    assert _literal_strings(pl.lit(["A", None, "C"])) == ["A", "C"]
    assert _literal_strings(pl.lit(pl.Series([["A", None], None, ["C"]]))) == ["A", "C"]
    assert _literal_strings(pl.lit([1, 2])) == []  # a list of numbers holds no name
    assert _literal_strings(pl.lit(3)) == []
    assert _literal_strings(pl.col("word_name")) == []  # not a literal


def test_the_joint_error_is_float32_like_the_angles_and_nan_not_null_on_a_recall(tmp_path):
    run = write_known_run(tmp_path / "run", Plan(), known_act)
    steps = scan_run(run).select("phase_name", "joint_error", "imitator_angles").collect()
    assert steps.schema["joint_error"] == steps.schema["imitator_angles"] == \
        pl.Array(pl.Float32, 8)
    recall = steps.filter(pl.col("phase_name") == "recall")["joint_error"]
    assert recall.len() == 48  # 12 recalls of 4 steps
    values = recall.explode()  # NaN in every joint, not null (numpy would show both as NaN)
    assert values.len() == 48 * 8 and values.null_count() == 0 and values.is_nan().all()


def test_a_comparison_with_a_computed_side_is_not_checked_for_names():
    enums = {"word_name": ["A", "B"]}
    check_enum_filters(pl.col("word_name").cast(pl.String) == "ZZ", enums)  # no column side
    check_enum_filters(pl.col("word_name") == pl.col("other").first(), enums)  # no literal
    with pytest.raises(AnalysisError, match="word_name holds no 'ZZ'"):
        check_enum_filters(pl.col("word_name") == "ZZ", enums)
