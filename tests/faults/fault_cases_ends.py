"""Fault cases: a log ends where its Data End says; a run's files name only its own files; what
a log or a checkpoint holds is checked before it is used.

- Bytes after a finished log's end, a Data End or footer that does not check, a zero CRC in a
  log of this project's writer: the log is *damaged* (one line naming it), never read as an
  unfinished one whose metadata nobody checks.  An unfinished log's chunks must go forward (a
  repeated chunk is damage), and a manifest that says ``complete`` over an unfinished log is a
  damaged run folder.
- A manifest's ``logs``, and a run folder's checkpoints, name files inside the folder; another
  run's checkpoint copied in is talked to with a warning.
- Metadata of the wrong type (valid CRCs: the log rewritten by mcap's Writer), crafted
  checkpoints that are valid archives: one line each.
"""

from __future__ import annotations

import json
import shutil
import struct
from pathlib import Path

import numpy as np
from fault_registry import Call, Ctx, absent, as_killed, case, read_manifest
from fault_support import rewrite_log

MAGIC = b"\x89MCAP0\r\n"
FOOTER = 9 + 20


def _ends(log) -> tuple[bytes, int, int]:
    """The log's bytes, its footer's offset and its Data End's."""
    data = log.read_bytes()
    footer = len(data) - len(MAGIC) - FOOTER
    summary = struct.unpack_from("<Q", data, footer + 9)[0]
    return data, footer, summary - 13


def _damaged_run(ctx: Ctx, change) -> tuple:
    """A copy of the logged run whose log ``change(bytes, footer, data_end)`` rewrote, with
    its success tolerance edited to 0.9 first (so that a read that skipped the checks would
    report 16/16 words of a run that has none)."""
    run = ctx.copy_run()
    log = run / "rep-000.mcap"
    data, footer, data_end = _ends(log)
    data = data.replace(b"success_tolerance = 0.1", b"success_tolerance = 0.9", 1)
    log.write_bytes(change(data, footer, data_end))
    return run, log


def _no_report(run):
    return lambda r: absent(run / "report")


# ---------------------------------------------------------------------- bytes after the end
@case(2, r"rep-000\.mcap: damaged log: 10 bytes follow its end")
def case_analyze_a_log_with_ten_zero_bytes_after_its_end(ctx):
    """The issue's reproduction: the report once used the edited 0.9 and said 16/16."""
    run, _ = _damaged_run(ctx, lambda d, f, e: d + bytes(10))
    return Call(["analyze", str(run)], [run], here=True, after=_no_report(run))


@case(2, r"rep-000\.mcap: damaged log: 8 bytes follow its end")
def case_replay_a_log_with_an_mcap_magic_after_its_end(ctx):
    run, _ = _damaged_run(ctx, lambda d, f, e: d + MAGIC)
    return Call(["replay", str(run), "--out", str(ctx.tmp / "x.rrd")], [run], here=True,
                after=lambda r: absent(ctx.tmp / "x.rrd"))


@case(2, r"rep-000\.mcap: damaged log: ")
def case_export_a_log_with_a_second_footer_after_its_end(ctx):
    run, _ = _damaged_run(ctx, lambda d, f, e: d + d[f:])
    return Call(["export", str(run), "--to", "ros2", "--out", str(ctx.tmp / "x.mcap")], [run],
                here=True, after=lambda r: absent(ctx.tmp / "x.mcap"))


@case(2, r"rep-000\.mcap: damaged log: its Data End record says it is \d+ bytes long, not 4")
def case_analyze_a_log_whose_data_end_length_has_a_flipped_bit(ctx):
    run, _ = _damaged_run(ctx, lambda d, f, e: flip_bytes(d, e + 1, 0x10))
    return Call(["analyze", str(run)], [run], here=True, after=_no_report(run))


@case(2, r"rep-000\.mcap: damaged log: it ends with MCAP's closing magic, but with no footer")
def case_replay_a_log_whose_footer_opcode_has_a_flipped_bit(ctx):
    run, _ = _damaged_run(ctx, lambda d, f, e: flip_bytes(d, f, 0x01))
    return Call(["replay", str(run), "--out", str(ctx.tmp / "x.rrd")], [run], here=True)


@case(2, r"rep-000\.mcap: damaged log: its Data End holds no CRC, which this project's writer")
def case_analyze_a_log_whose_data_end_crc_was_zeroed(ctx):
    run, _ = _damaged_run(ctx, lambda d, f, e: d[: e + 9] + bytes(4) + d[e + 13 :])
    return Call(["analyze", str(run)], [run], here=True, after=_no_report(run))


@case(2, r"rep-000\.mcap: damaged log: its data section .* does not match its CRC")
def case_replay_a_log_cut_after_its_data_end_checks_its_data_crc(ctx):
    """A Data End with no summary after it is an unfinished log, but its CRC is there: the
    edited metadata is caught."""
    run, _ = _damaged_run(ctx, lambda d, f, e: d[: e + 13])
    as_killed(run)
    return Call(["replay", str(run), "--out", str(ctx.tmp / "x.rrd")], [run], here=True)


@case(0, r"--no-verify: the logs' CRCs are not checked")
def case_replay_no_verify_reads_a_log_with_bytes_after_its_end_as_damaged(ctx):
    run, _ = _damaged_run(ctx, lambda d, f, e: d + bytes(10))

    def after(r) -> None:
        assert "warning: " in r.stderr and "damaged log read unchecked (--no-verify): 10 bytes " \
            "follow its end" in r.stderr and "never finished" not in r.stderr, r.stderr
        assert (ctx.tmp / "x.rrd").stat().st_size > 0

    return Call(["replay", str(run), "--out", str(ctx.tmp / "x.rrd"), "--no-verify"], [run],
                here=True, after=after)


# ---------------------------------------------------------------------- unfinished logs
def _chunks(data: bytes) -> list[tuple[int, int]]:
    """(start, end) of each Chunk record with the Message Index records after it."""
    spans, p = [], len(MAGIC)
    while p + 9 <= len(data):
        op, length = data[p], struct.unpack_from("<Q", data, p + 1)[0]
        if op == 0x0F:  # Data End
            break
        if op == 0x06:
            spans.append([p, p + 9 + length])
        elif op == 0x07 and spans and spans[-1][1] == p:
            spans[-1][1] = p + 9 + length
        p += 9 + length
    return [tuple(s) for s in spans]


@case(2, r"rep-000\.mcap: damaged log: its /step step numbers go back \(0 after 14[0-9][0-9]")
def case_analyze_an_unfinished_log_with_a_chunk_repeated(ctx):
    """It once read 4,240 steps out of 2,840, the step numbers running backwards."""
    run = as_killed(ctx.copy_run())
    log = run / "rep-000.mcap"
    data, _, data_end = _ends(log)
    a, b = _chunks(data)[1]
    log.write_bytes(data[:b] + data[a:b] + data[b:data_end])
    return Call(["analyze", str(run)], [run], here=True, after=_no_report(run))


@case(2, r"rep-000\.mcap: damaged log: its /step step numbers go back")
def case_replay_an_unfinished_log_with_two_chunks_swapped(ctx):
    run = as_killed(ctx.copy_run())
    log = run / "rep-000.mcap"
    data, _, data_end = _ends(log)
    # the robot's chunk, then each time the steps' chunk is full the steps' and the trials'
    (a1, b1), trials, (a2, b2) = _chunks(data)[1:4]
    log.write_bytes(data[:a1] + data[a2:b2] + data[slice(*trials)] + data[a1:b1]
                    + data[b2:data_end])
    return Call(["replay", str(run), "--stage", "BG", "--out", str(ctx.tmp / "x.rrd")], [run],
                here=True)


@case(2, r"rep-000\.mcap: damaged run folder: its manifest says the run is complete, but this")
def case_analyze_a_complete_run_whose_log_was_cut(ctx):
    run = ctx.copy_run()
    log = run / "rep-000.mcap"
    log.write_bytes(log.read_bytes()[:200_000])
    return Call(["analyze", str(run)], [run], here=True, after=_no_report(run))


@case(2, r"rep-000\.mcap: damaged run folder: its manifest says the run is complete, but this")
def case_export_a_complete_run_whose_log_was_cut(ctx):
    run = ctx.copy_run()
    log = run / "rep-000.mcap"
    log.write_bytes(log.read_bytes()[:-40])
    return Call(["export", str(run), "--to", "ros2", "--out", str(ctx.tmp / "x.mcap")], [run],
                here=True)


# ---------------------------------------------------------------------- paths of the run
def _listing(ctx: Ctx, logs: list[str]):
    run = ctx.copy_run()
    (run / "manifest.json").write_text(json.dumps(read_manifest(run) | {"logs": logs}))
    return run


@case(2, r"manifest\.json: logs names '\.\./other/rep-000\.mcap', which is not a file of the run")
def case_analyze_a_manifest_that_lists_another_runs_log(ctx):
    shutil.copytree(ctx.run, ctx.tmp / "other")
    run = _listing(ctx, ["../other/rep-000.mcap"])
    return Call(["analyze", str(run)], [run], here=True, after=_no_report(run))


@case(2, r"manifest\.json: logs names '/etc/passwd', which is not a file of the run folder")
def case_replay_a_manifest_that_lists_an_absolute_path(ctx):
    run = _listing(ctx, ["/etc/passwd"])
    return Call(["replay", str(run), "--out", str(ctx.tmp / "x.rrd")], [run], here=True)


@case(2, r"logs names 'rep-000\.mcap', a symbolic link to .*other/rep-000\.mcap, outside the run")
def case_export_a_run_whose_log_is_a_link_out_of_it(ctx):
    other = shutil.copytree(ctx.run, ctx.tmp / "other")
    run = ctx.copy_run()
    (run / "rep-000.mcap").unlink()
    (run / "rep-000.mcap").symlink_to(other / "rep-000.mcap")
    return Call(["export", str(run), "--to", "ros2", "--out", str(ctx.tmp / "x.mcap")], [run],
                here=True)


@case(2, r"checkpoint names 'checkpoints/rep-000-TEST\.npz', a symbolic link to .*other")
def case_talk_to_a_checkpoint_that_is_a_link_out_of_its_run(ctx):
    other = shutil.copytree(ctx.talk_source, ctx.tmp / "other")
    run = ctx.talk_run()
    cp = run / "checkpoints" / "rep-000-TEST.npz"
    cp.unlink()
    cp.symlink_to(other / "checkpoints" / "rep-000-TEST.npz")
    return Call(["talk", str(run), "--script", ctx.script(":words"), "--no-log"], [run])


@case(0, r"warning: .*rep-000-TEST\.npz is not this run folder's own checkpoint: it belongs to run")
def case_talk_to_another_runs_checkpoint_copied_in_says_so(ctx):
    """As if another run's checkpoints were copied in: the folder's id is not theirs."""
    run = ctx.copy_run()
    manifest = read_manifest(run)
    (run / "manifest.json").write_text(json.dumps(manifest | {"run_id": "0" * 32}))
    return Call(["talk", str(run), "--script", ctx.script(":words"), "--no-log"], [run])


# ---------------------------------------------------------------------- what a log holds
def _rewritten(ctx: Ctx, change) -> Path:
    """The run's log alone, written again by mcap's Writer (valid CRCs) with its metadata
    records changed by ``change(records)``."""
    log = ctx.tmp / "rep-000.mcap"
    return rewrite_log(ctx.run / "rep-000.mcap", log, metadata=change)


@case(2, r"damaged log: its 'schema' metadata names CLOSE_LEFT_ARM for more than one input")
def case_analyze_a_log_whose_words_are_named_twice(ctx):
    log = _rewritten(ctx, lambda m: m["schema"].update({"word.1": "CLOSE_LEFT_ARM"}))
    return Call(["analyze", str(log), "--out", str(ctx.tmp / "report")], [ctx.tmp], here=True)


@case(2, r"its 'schema' metadata says n_words = 'many', not a whole number up to 256")
def case_replay_a_log_whose_word_count_is_not_a_number(ctx):
    log = _rewritten(ctx, lambda m: m["schema"].update({"n_words": "many"}))
    return Call(["replay", str(log), "--out", str(ctx.tmp / "x.rrd")], [ctx.tmp], here=True)


@case(2, r"the log's config metadata is damaged: curriculum\.bg_epochs must be an integer")
def case_analyze_a_log_whose_config_has_a_value_of_the_wrong_type(ctx):
    def change(m):
        m["config"]["toml"] = m["config"]["toml"].replace("bg_epochs = 2", 'bg_epochs = "2"')

    log = _rewritten(ctx, change)
    return Call(["analyze", str(log), "--out", str(ctx.tmp / "report")], [ctx.tmp], here=True)


@case(2, r"the log's lexicon metadata is damaged: basic must be a list")
def case_analyze_a_log_whose_lexicon_has_a_value_of_the_wrong_type(ctx):
    def change(m):
        m["lexicon"]["toml"] = m["lexicon"]["toml"].replace("basic = [", 'basic = "x"\nb = [')

    log = _rewritten(ctx, change)
    return Call(["analyze", str(log), "--out", str(ctx.tmp / "report")], [ctx.tmp], here=True)


# ---------------------------------------------------------------------- crafted checkpoints
def _crafted(ctx: Ctx, **change) -> Call:
    """The trained run's TEST checkpoint, a valid .npz with ``change`` applied (``meta_KEY``
    for a key of its meta), talked to."""
    run = ctx.talk_run()
    path = run / "checkpoints" / "rep-000-TEST.npz"
    arrays = dict(np.load(path, allow_pickle=False))
    meta = json.loads(str(arrays["meta"]))
    for key, value in change.items():
        if key.startswith("meta_"):
            meta[key.removeprefix("meta_")] = value
        else:
            arrays[key] = value(arrays[key])
    arrays["meta"] = np.array(json.dumps(meta))
    path.unlink()
    np.savez(path, **arrays)
    return Call(["talk", str(run), "--script", ctx.script(":words", "GRAB"), "--no-log"], [run])


@case(2, r"damaged checkpoint: w_in is not finite floating point \(dtype int64\)")
def case_talk_to_a_checkpoint_whose_weights_are_integers(ctx):
    return _crafted(ctx, w_in=lambda a: a.astype(np.int64))


@case(2, r"damaged checkpoint: w_in is not finite floating point")
def case_talk_to_a_checkpoint_with_a_nan_weight(ctx):
    return _crafted(ctx, w_in=lambda a: np.where(a == a.flat[3], np.nan, a))


@case(2, r"damaged checkpoint: b_hidden has shape \(5,\), expected \(8,\)")
def case_talk_to_a_checkpoint_whose_biases_have_the_wrong_shape(ctx):
    return _crafted(ctx, b_hidden=lambda a: a[:5])


@case(2, r"damaged checkpoint: its connection mask is not 0/1")
def case_talk_to_a_checkpoint_whose_mask_is_not_a_mask(ctx):
    return _crafted(ctx, mask=lambda a: a * 2)


@case(2, r"damaged checkpoint: its generator state is not one numpy can restore")
def case_talk_to_a_checkpoint_whose_generator_state_is_wrong(ctx):
    return _crafted(ctx, meta_rng_state={"bit_generator": "PCG64",
                                         "state": {"state": 10**60, "inc": 1},
                                         "has_uint32": 0, "uinteger": 0})


@case(2, r"damaged checkpoint: its replication 100000000000000000000 is not in \[0, 32767\]")
def case_talk_to_a_checkpoint_whose_replication_is_out_of_range(ctx):
    return _crafted(ctx, meta_replication=10**20)


@case(2, r"damaged checkpoint: unknown stage 'XYZ'")
def case_talk_to_a_checkpoint_of_an_unknown_stage(ctx):
    return _crafted(ctx, meta_stage="XYZ")


def flip_bytes(data: bytes, at: int, bit: int) -> bytes:
    out = bytearray(data)
    out[at] ^= bit
    return bytes(out)
