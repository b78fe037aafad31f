"""The run log's contract (docs/ARCHITECTURE.md, "The log's chunk layout", and logging/schema.py),
checked on a real run's log.

The run is conftest's ``logged_run`` (a smoke run by `grounding run`, every step logged: all
four stages, the paper's 16 words, merge transfers), which the session makes once anyway;
none of these contracts needs the words to be learned.

Two halves.  The container: the MCAP file's bytes are walked here with ``struct`` alone, per
the MCAP specification (magic; records of opcode u8, length u64, body; chunks decompressed as
their compression field says), independently of logging/reader.py and of mcap-python, which
both ignore the message indexes (they decompress whole chunks).  Another indexed reader
(Foxglove, rerun, the mcap CLI) may seek by them, so every index entry must land on its
message, every count must count the records, and every CRC must be the CRC-32 of what the
spec says it covers.  The
content: what the steps and trials say (read with the project's reader) must be consistent
with each other and with the curriculum: trials tile the steps, ``error`` is ``target -
output``, the codes mean what the ``schema`` metadata says, and the schedule is the config's.
"""

from __future__ import annotations

import struct
import zlib
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from grounding.config.experiment import load_config
from grounding.core.names import PHASES, STAGES
from grounding.learner.curriculum import (
    epochs,
    stage_words,
    steps_of,
    steps_through,
    total_steps,
    trials,
)
from grounding.learner.lexicon import Lexicon
from grounding.logging.reader import read_log

MAGIC = b"\x89MCAP0\r\n"
# MCAP opcodes (https://mcap.dev/spec#records)
HEADER, FOOTER, SCHEMA, CHANNEL, MESSAGE, CHUNK, MESSAGE_INDEX, CHUNK_INDEX = range(1, 9)
STATISTICS, METADATA, METADATA_INDEX, SUMMARY_OFFSET, DATA_END = 0x0B, 0x0C, 0x0D, 0x0E, 0x0F

CFG = load_config(preset="smoke")
LEXICON = Lexicon.load(CFG.lexicon or None)
STAGE = {name: i for i, name in enumerate(STAGES)}
PHASE = {name: i for i, name in enumerate(PHASES)}
DT_NS = round(CFG.sim.time_step * 1e9)
N = CFG.curriculum.steps_per_action


# ------------------------------------------------------------------ an MCAP walker of our own
class Body:
    """A cursor over one record's body, reading MCAP's little-endian primitives."""

    def __init__(self, data: bytes):
        self.data, self.pos = data, 0

    def take(self, fmt: str):
        value = struct.unpack_from("<" + fmt, self.data, self.pos)
        self.pos += struct.calcsize("<" + fmt)
        return value[0] if len(value) == 1 else value

    def string(self) -> str:
        n = self.take("I")
        self.pos += n
        return self.data[self.pos - n:self.pos].decode()

    def blob(self, length_fmt: str = "I") -> bytes:
        n = self.take(length_fmt)
        self.pos += n
        return self.data[self.pos - n:self.pos]

    def pairs(self, fmt: str) -> list:
        """An MCAP map or array of fixed-size entries: u32 byte length, then the entries."""
        raw = self.blob()
        size = struct.calcsize("<" + fmt)
        assert len(raw) % size == 0
        return [struct.unpack_from("<" + fmt, raw, k) for k in range(0, len(raw), size)]

    def string_map(self) -> dict[str, str]:
        raw = Body(self.blob())
        out = {}
        while raw.pos < len(raw.data):
            key = raw.string()
            out[key] = raw.string()
        return out


def walk(data: bytes, start: int = 0, end: int | None = None) -> list[tuple[int, int, bytes]]:
    """(offset, opcode, body) of every record in data[start:end]; the records must fill it."""
    end = len(data) if end is None else end
    out, pos = [], start
    while pos < end:
        op, length = struct.unpack_from("<BQ", data, pos)
        body = data[pos + 9:pos + 9 + length]
        assert len(body) == length, f"record at {pos} is cut off"
        out.append((pos, op, body))
        pos += 9 + length
    assert pos == end, f"records overrun their section ({pos} != {end})"
    return out


def decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(data)
    assert compression == "", f"unknown chunk compression {compression!r}"
    return data


@dataclass
class Message:
    channel: int
    sequence: int
    log_time: int
    payload: bytes


@dataclass
class Chunk:
    offset: int  # of the Chunk record in the file
    length: int  # of the whole record, opcode and length included
    start_time: int
    end_time: int
    uncompressed_size: int
    uncompressed_crc: int
    compression: str
    compressed: bytes
    records: bytes  # decompressed
    messages: dict[int, Message]  # by offset into ``records``
    indexes: dict[int, tuple[int, list[tuple[int, int]]]] = field(default_factory=dict)
    index_length: int = 0  # bytes of the Message Index records after the chunk


@dataclass
class Mcap:
    data: bytes
    records: list  # the data section's records (after the magic, up to Data End)
    chunks: list[Chunk]
    data_end: int  # offset of the Data End record
    data_crc: int
    summary: list  # the summary section's records
    summary_start: int
    summary_offset_start: int
    summary_crc: int
    footer: int  # offset of the Footer record


def parse(data: bytes) -> Mcap:
    assert data[:8] == MAGIC and data[-8:] == MAGIC
    footer = len(data) - 8 - (9 + 20)
    op, length = struct.unpack_from("<BQ", data, footer)
    assert (op, length) == (FOOTER, 20)
    summary_start, summary_offset_start, summary_crc = struct.unpack_from("<QQI", data,
                                                                          footer + 9)
    data_end = summary_start - (9 + 4)
    records = walk(data, 8, data_end)
    op, length, data_crc = struct.unpack_from("<BQI", data, data_end)
    assert (op, length) == (DATA_END, 4)
    assert records[0][1] == HEADER
    chunks: list[Chunk] = []
    for offset, op, body in records:
        if op == CHUNK:
            b = Body(body)
            start, end, size, crc = b.take("Q"), b.take("Q"), b.take("Q"), b.take("I")
            compression = b.string()
            compressed = b.blob("Q")
            assert b.pos == len(body)
            inner = decompress(compression, compressed, size)
            messages = {}
            for pos, iop, ibody in walk(inner):
                assert iop in (SCHEMA, CHANNEL, MESSAGE), f"opcode {iop:#x} inside a chunk"
                if iop == MESSAGE:
                    channel, sequence, log_time, _ = struct.unpack_from("<HIQQ", ibody)
                    messages[pos] = Message(channel, sequence, log_time, ibody[22:])
            chunks.append(Chunk(offset, 9 + len(body), start, end, size, crc, compression,
                                compressed, inner, messages))
        elif op == MESSAGE_INDEX:
            assert chunks, "a Message Index record before any chunk"
            b = Body(body)
            channel = b.take("H")
            chunks[-1].indexes[channel] = (offset, b.pairs("QQ"))
            chunks[-1].index_length += 9 + len(body)
        else:
            assert op in (SCHEMA, CHANNEL, METADATA, HEADER), f"opcode {op:#x} at {offset}"
    summary = walk(data, summary_start, footer)
    return Mcap(data, records, chunks, data_end, data_crc, summary, summary_start,
                summary_offset_start, summary_crc, footer)


def all_messages(mcap: Mcap) -> list[Message]:
    return [m for c in mcap.chunks for m in c.messages.values()]


def summary_records(mcap: Mcap, opcode: int) -> list[tuple[int, Body]]:
    return [(off, Body(body)) for off, op, body in mcap.summary if op == opcode]


def channel_ids(mcap: Mcap) -> dict[str, int]:
    out = {}
    for _, op, body in mcap.records:
        if op == CHANNEL:
            b = Body(body)
            cid, _ = b.take("H"), b.take("H")
            out[b.string()] = cid
    return out


# ------------------------------------------------------------------ fixtures
@pytest.fixture(scope="module")
def mcap(logged_run: Path) -> Mcap:
    return parse((logged_run / "rep-000.mcap").read_bytes())


@pytest.fixture(scope="module")
def log(logged_run: Path):
    return read_log(logged_run / "rep-000.mcap")


# ------------------------------------------------------------------ the container
def test_the_log_is_chunked_and_compressed_as_the_writer_says(mcap):
    """logging/container.py writes zstd chunks; a chunk holds only Message records (the walk
    decodes every one), of one channel: the URDF has a chunk of its own, the steps chunks of
    many blocks and the trials theirs, so the index checks below see offsets far from 0, and
    each step chunk is records of one stride (logging/chunk_rows.py)."""
    assert len(mcap.chunks) >= 3
    assert {len(c.indexes) for c in mcap.chunks} == {1}
    assert len({next(iter(c.indexes)) for c in mcap.chunks}) == 3
    assert {c.compression for c in mcap.chunks} == {"zstd"}
    assert all(len(c.compressed) < c.uncompressed_size for c in mcap.chunks)


def test_every_message_index_entry_lands_on_its_message(mcap):
    """The spec: a Message Index entry's offset is into its chunk's uncompressed records and
    points at a Message record of its channel with its log time; together a chunk's indexes
    list each of its messages once, in log-time order.  Offsets that restart at 0 with each
    block written, as a mutant of the container had them, fail here (our reader and
    mcap-python never look)."""
    for chunk in mcap.chunks:
        seen = set()
        for channel, (_, entries) in chunk.indexes.items():
            times = [t for t, _ in entries]
            assert times == sorted(times)
            for log_time, offset in entries:
                assert chunk.records[offset] == MESSAGE, (chunk.offset, offset)
                message = chunk.messages[offset]
                assert message.channel == channel and message.log_time == log_time
                seen.add(offset)
        assert seen == set(chunk.messages), chunk.offset


def test_chunk_records_say_their_size_times_and_crc(mcap):
    for chunk in mcap.chunks:
        assert len(chunk.records) == chunk.uncompressed_size
        assert chunk.uncompressed_crc == zlib.crc32(chunk.records) != 0
        times = [m.log_time for m in chunk.messages.values()]
        assert (chunk.start_time, chunk.end_time) == (min(times), max(times))


def test_the_data_section_crc_covers_every_byte_before_data_end(mcap):
    """Data End's CRC: every byte from the file's start (magic included) to the Data End
    record, so a changed byte of the metadata, which has no CRC of its own, is caught."""
    assert mcap.data_crc == zlib.crc32(mcap.data[:mcap.data_end]) != 0


def test_the_summary_crc_covers_the_summary_and_the_footer_up_to_it(mcap):
    """The spec: the CRC-32 of every byte from summary_start through the footer's
    summary_offset_start field (the footer's opcode, length and two offsets included)."""
    covered = mcap.data[mcap.summary_start:mcap.footer + 9 + 8 + 8]
    assert mcap.summary_crc == zlib.crc32(covered) != 0


def test_the_statistics_count_the_records(mcap):
    (_, stats), = summary_records(mcap, STATISTICS)
    message_count, schema_count, channel_count = stats.take("Q"), stats.take("H"), stats.take("I")
    attachment_count, metadata_count, chunk_count = (stats.take("I") for _ in range(3))
    start, end = stats.take("Q"), stats.take("Q")
    per_channel = dict(stats.pairs("HQ"))
    messages = all_messages(mcap)
    counted = Counter(op for _, op, _ in mcap.records)
    assert message_count == len(messages)
    assert per_channel == dict(Counter(m.channel for m in messages))
    assert (schema_count, channel_count, metadata_count) == (counted[SCHEMA], counted[CHANNEL],
                                                             counted[METADATA])
    assert attachment_count == 0 and chunk_count == len(mcap.chunks)
    times = [m.log_time for m in messages]
    assert (start, end) == (min(times), max(times))


def test_the_chunk_indexes_point_at_their_chunks_and_message_indexes(mcap):
    indexes = summary_records(mcap, CHUNK_INDEX)
    assert len(indexes) == len(mcap.chunks)
    for (_, b), chunk in zip(indexes, mcap.chunks, strict=True):
        start, end, offset, length = (b.take("Q") for _ in range(4))
        index_offsets = dict(b.pairs("HQ"))
        index_length = b.take("Q")
        compression = b.string()
        compressed_size, uncompressed_size = b.take("Q"), b.take("Q")
        assert (offset, length) == (chunk.offset, chunk.length)
        assert (start, end) == (chunk.start_time, chunk.end_time)
        assert index_offsets == {cid: off for cid, (off, _) in chunk.indexes.items()}
        assert index_length == chunk.index_length
        assert compression == chunk.compression
        assert (compressed_size, uncompressed_size) == (len(chunk.compressed),
                                                        len(chunk.records))


def test_the_summary_offsets_and_metadata_index_point_at_their_records(mcap):
    data = mcap.data
    offsets = summary_records(mcap, SUMMARY_OFFSET)
    assert offsets and offsets[0][0] == mcap.summary_offset_start
    groups = set()
    for _, b in offsets:
        opcode, start, length = b.take("B"), b.take("Q"), b.take("Q")
        group = walk(data, start, start + length)
        assert {op for _, op, _ in group} == {opcode}
        groups.add(opcode)
    assert {SCHEMA, CHANNEL, STATISTICS, CHUNK_INDEX, METADATA_INDEX} <= groups
    names = []
    for _, b in summary_records(mcap, METADATA_INDEX):
        offset, length, name = b.take("Q"), b.take("Q"), b.string()
        (_, op, body), = walk(data, offset, offset + length)
        assert op == METADATA and Body(body).string() == name
        names.append(name)
    assert sorted(names) == sorted(Body(body).string() for _, op, body in mcap.records
                                   if op == METADATA)


def test_log_time_is_sim_time_and_sequences_count_each_channel(mcap):
    """The contract: sim time is the log time.  A step's record holds the state after its
    physics step, so step s is logged at (s + 1) * time_step; a trial at the end of its last
    step.  Sequence numbers count each channel's messages from 0."""
    ids = channel_ids(mcap)
    step_channel, trial_channel = ids["/step"], ids["/trial"]
    messages = sorted(all_messages(mcap), key=lambda m: (m.channel, m.sequence))
    by_channel: dict[int, list[Message]] = {}
    for m in messages:
        by_channel.setdefault(m.channel, []).append(m)
    for channel, ms in by_channel.items():
        assert [m.sequence for m in ms] == list(range(len(ms))), channel
    # a CDR payload: the encapsulation header (CDR little endian), then the fields, each
    # aligned to its size: a step's first is uint32 step; a trial's uint8 stage, uint16
    # epoch, uint16 trial, uint8 word, uint8 phase put first_step and n_steps at 8 and 12
    steps = by_channel[step_channel]
    assert all(m.payload[:4] == b"\x00\x01\x00\x00" for m in steps)
    numbers = np.array([struct.unpack_from("<I", m.payload, 4)[0] for m in steps])
    assert np.array_equal(numbers, np.arange(total_steps(LEXICON, CFG.curriculum)))
    assert [m.log_time for m in steps] == [(s + 1) * DT_NS for s in numbers.tolist()]
    for m in by_channel[trial_channel]:
        first, n = struct.unpack_from("<II", m.payload, 4 + 8)
        assert m.log_time == (first + n) * DT_NS


# ------------------------------------------------------------------ the content
def _trial_keys(rows) -> list[tuple[int, int, int]]:
    return list(zip(rows["stage"].tolist(), rows["epoch"].tolist(), rows["trial"].tolist(),
                    strict=True))


def test_consecutive_trials_tile_the_steps(log):
    """Trial i's steps are [first_step, first_step + n_steps), the next trial starts where it
    ends, the last one ends at the last step, and no other step carries its (stage, epoch,
    trial): a trial's n_steps one short, or one step too many, fails here."""
    steps, trials = log.steps, log.trials
    assert np.array_equal(steps["step"], np.arange(len(steps)))
    first, n = trials["first_step"].astype(int), trials["n_steps"].astype(int)
    assert first[0] == 0 and np.all(n > 0)
    assert np.array_equal(first[1:], first[:-1] + n[:-1])
    assert first[-1] + n[-1] == len(steps)
    counts = Counter(_trial_keys(steps))
    for row, k in zip(trials, _trial_keys(trials), strict=True):
        s = steps[row["first_step"]:row["first_step"] + row["n_steps"]]
        assert set(_trial_keys(s)) == {k}
        assert counts[k] == row["n_steps"], k
        trained = s[s["phase"] != PHASE["recall"]]  # a recall is of a defining word
        assert np.all(trained["word"] == row["word"]) and np.all(trained["phase"] == row["phase"])
        # trial_step counts the steps of each action of the trial (recalls are actions too)
        assert np.array_equal(s["trial_step"], np.arange(len(s)) % N)


def test_the_logged_error_is_target_minus_output(log):
    """schema.py: error = target - output, NaN where no target.  It is computed in float64
    and stored as float32, like target and output, so it equals the float32 difference of
    the stored values to within their rounding (eps * (|t| + |o| + |e|)); a flipped sign is
    off by 2 |error|."""
    s = log.steps
    t, o, e = (s[k].astype(np.float64) for k in ("target", "output", "error"))
    has = np.isfinite(t)
    assert np.array_equal(has, np.isfinite(e))
    assert np.all(np.isnan(e[~has]))
    eps = float(np.finfo(np.float32).eps)
    bound = eps * (np.abs(t) + np.abs(o) + np.abs(e))
    assert np.all(np.abs(e[has] - (t[has] - o[has])) <= bound[has])
    assert np.abs(e[has]).max() > 0.1  # a rule that logged zeros would pass the line above


def test_a_target_exists_exactly_where_a_step_is_taught(log):
    s = log.steps
    imitate, transfer = s["phase"] == PHASE["imitate"], s["phase"] == PHASE["transfer"]
    assert np.isfinite(s["target"][imitate]).all()
    # a Fig. 3 cycle teaches the outputs its own word drives (curriculum.cycle_teaches =
    # "driven"), the others are NaN: a transfer trial's cycles share its outputs out
    assert np.isnan(s["target"][transfer]).any() and np.isfinite(s["target"][transfer]).any()
    assert np.all(np.isnan(s["target"][~(imitate | transfer)]))


def test_imitation_targets_follow_the_rule_from_the_logged_angles(log):
    """Section 2.2: target = output + alpha * tanh(beta * (x - y)), from the angles before
    the step, i.e. the previous record's (clamped to [-1, 1]: imitation.clamp_target).  At an
    action's first step both robots stand at the default posture, so the target is the
    output."""
    s = log.steps
    im = CFG.imitation
    later = np.flatnonzero((s["phase"] == PHASE["imitate"]) & (s["trial_step"] > 0))
    x = s["demonstrator_angles"][later - 1].astype(np.float64)
    y = s["imitator_angles"][later - 1].astype(np.float64)
    o = s["output"][later].astype(np.float64)
    want = np.clip(o + im.alpha * np.tanh(im.beta * (x - y)), -1.0, 1.0)
    assert np.abs(s["target"][later] - want).max() < 1e-6
    first = (s["phase"] == PHASE["imitate"]) & (s["trial_step"] == 0)
    assert np.all(s["error"][first] == 0.0)


def test_stage_phase_and_word_codes_mean_what_the_schema_record_says(log):
    record = log.metadata["schema"]
    assert [record[f"stage.{i}"] for i in range(len(STAGES))] == ["BG", "HG1", "HG2", "TEST"]
    assert [record[f"phase.{i}"] for i in range(len(PHASES))] == ["imitate", "recall",
                                                                  "transfer", "test"]
    for name, word in LEXICON.words.items():
        assert record[f"word.{word.unit}"] == name
    s = log.steps
    assert np.all(np.diff(s["stage"].astype(int)) >= 0)  # BG, then HG1, HG2, TEST
    phases = {stage: set(s["phase"][s["stage"] == code].tolist())
              for stage, code in STAGE.items()}
    assert phases == {"BG": {PHASE["imitate"]},
                      "HG1": {PHASE["imitate"], PHASE["recall"], PHASE["transfer"]},
                      "HG2": {PHASE["imitate"], PHASE["recall"], PHASE["transfer"]},
                      "TEST": {PHASE["test"]}}
    for row in log.trials:
        name = record[f"word.{row['word']}"]
        stage = STAGES[row["stage"]]
        kind = "test" if stage == "TEST" else ("imitate" if LEXICON.words[name].level == 0
                                               else "transfer")
        assert row["phase"] == PHASE[kind], (stage, name)


def test_the_cycle_names_the_defining_word_a_recall_belongs_to(log):
    """Fig. 3's transfer (the default): per defining word, in order, a recall and a training
    action, both cycle k for the k-th of the word's parts; every other step cycle 0."""
    steps = log.steps
    names = {w.unit: n for n, w in LEXICON.words.items()}
    for row in log.trials[log.trials["phase"] == PHASE["transfer"]]:
        s = steps[row["first_step"]:row["first_step"] + row["n_steps"]]
        parts = LEXICON.words[names[row["word"]]].parts
        assert len(s) == 2 * len(parts) * N
        for k, part in enumerate(parts):
            recall, train = s[2 * k * N:(2 * k + 1) * N], s[(2 * k + 1) * N:(2 * k + 2) * N]
            assert np.all(recall["phase"] == PHASE["recall"])
            assert np.all(recall["word"] == LEXICON.words[part].unit)
            assert np.all(recall["cycle"] == k) and np.all(train["cycle"] == k)
            assert np.all(train["phase"] == PHASE["transfer"])
    fig3 = np.isin(steps["phase"], [PHASE["recall"], PHASE["transfer"]])
    assert np.all(steps["cycle"][~fig3] == 0)


def test_epochs_and_trial_indexes_count_from_zero_in_order(log):
    trials = log.trials
    for stage, code in STAGE.items():
        rows = trials[trials["stage"] == code]
        n_epochs = epochs(CFG.curriculum)[stage]
        assert np.array_equal(np.unique(rows["epoch"]), np.arange(n_epochs))
        assert np.all(np.diff(rows["epoch"].astype(int)) >= 0)
        per_epoch = len(stage_words(stage, LEXICON, CFG.curriculum))
        assert np.array_equal(rows["trial"], np.tile(np.arange(per_epoch), n_epochs))


# ------------------------------------------------------------------ the schedule
def test_the_logged_schedule_is_the_curriculums(log):
    """Per stage, trials = epochs x the stage's words, each trial as many steps as
    curriculum.steps_of says, and the log as long as total_steps (the progress bar's count,
    and where a talk session's steps go on from)."""
    cur = CFG.curriculum
    trials = log.trials
    for stage, code in STAGE.items():
        rows = trials[trials["stage"] == code]
        assert len(rows) == epochs(cur)[stage] * len(stage_words(stage, LEXICON, cur)), stage
        last = rows[-1]
        assert last["first_step"] + last["n_steps"] == steps_through(stage, LEXICON, cur)
    # the shuffled order is the run's own; what each (stage, epoch, word) costs is not
    planned = Counter((STAGE[t.stage], t.epoch, LEXICON.words[t.word].unit,
                       steps_of(t, LEXICON, cur)) for t in trials_of(LEXICON, cur))
    logged = Counter(zip(*(trials[k].tolist() for k in ("stage", "epoch", "word", "n_steps")),
                         strict=True))
    assert logged == planned
    assert len(log.steps) == total_steps(LEXICON, cur)


def trials_of(lexicon, cur):
    return trials(lexicon, cur, np.random.default_rng(0))  # any order: only counts matter


def test_the_papers_schedule():
    """Section 3 with the paper's lexicon (8 basic, 5 first-order, 3 second-order words):
    BG 50 epochs x 8 trials, HG1 100 x 13 (5 new + 8 rehearsed), HG2 150 x 16 (rehearse_in_hg2),
    the test 16; 100 steps an action, a transfer (Fig. 3) a recall and a training action per
    defining word.  So a replication logs 921,600 steps and steps the physics 581,600 times
    (a recall does not move)."""
    cfg = load_config()
    lexicon = Lexicon.load(None)
    cur = cfg.curriculum
    planned = list(trials_of(lexicon, cur))
    assert Counter(t.stage for t in planned) == {"BG": 400, "HG1": 1300, "HG2": 2400, "TEST": 16}
    per_epoch = Counter((t.stage, t.epoch) for t in planned)
    assert {n for (stage, _), n in per_epoch.items() if stage == "HG1"} == {13}
    kinds = Counter((t.stage, t.kind) for t in planned)
    assert kinds == {("BG", "imitate"): 400, ("HG1", "imitate"): 800, ("HG1", "transfer"): 500,
                     ("HG2", "imitate"): 1200, ("HG2", "transfer"): 1200, ("TEST", "test"): 16}
    logged = [steps_of(t, lexicon, cur) for t in planned]
    assert sum(logged) == total_steps(lexicon, cur) == 921_600
    moving = sum(n - (len(lexicon.words[t.word].parts) * 100 if t.kind == "transfer" else 0)
                 for t, n in zip(planned, logged, strict=True))
    assert moving == 581_600
    assert [steps_through(s, lexicon, cur) for s in STAGES] == [40_000, 320_000, 920_000,
                                                                921_600]
