"""Fault cases: nothing overwritten, logs verified, files read back checked for shape."""

from __future__ import annotations

import json
import shutil

from fault_registry import (
    SMOKE,
    TRIALS,
    Call,
    absent,
    as_killed,
    case,
    empty,
    no_pickle_advice,
    read_manifest,
    read_summary,
)
from fault_support import cut, flip, replace_once


# ---------------------------------------------------------------------- nothing overwritten
@case(2, r"refusing to overwrite .*rep-000\.mcap")
def case_live_view_saved_over_a_log(ctx):
    return Call(["run", *SMOKE, "--rerun", f"save={ctx.run / 'rep-000.mcap'}",
                 "--out", str(ctx.tmp / "new")], [ctx.run], here=True,
                after=lambda r: absent(ctx.tmp / "new"))


@case(2, r"folder .*nowhere does not exist")
def case_live_view_saved_into_a_missing_folder(ctx):
    return Call(["run", *SMOKE, "--rerun", f"save={ctx.tmp / 'nowhere' / 'live.rrd'}",
                 "--out", str(ctx.tmp / "new")], [ctx.run], here=True,
                after=lambda r: absent(ctx.tmp / "new"))


@case(2, r"already exists; a run is never overwritten")
def case_run_into_an_existing_run(ctx):
    return Call(["run", *SMOKE, "--out", str(ctx.run)], [ctx.run], here=True)


@case(2, r"already exists; a run is never overwritten")
def case_run_into_an_existing_empty_folder(ctx):
    (ctx.tmp / "empty").mkdir()
    return Call(["run", *SMOKE, "--out", str(ctx.tmp / "empty")], [ctx.tmp], here=True,
                after=lambda r: empty(ctx.tmp / "empty"))


@case(2, r"refusing to overwrite .*checkpoints/rep-000-TEST\.npz")
def case_replay_over_a_checkpoint(ctx):
    return Call(["replay", str(ctx.run), "--out", str(ctx.run / "checkpoints" /
                                                       "rep-000-TEST.npz")], [ctx.run], here=True)


@case(2, r"refusing to overwrite .*old\.rrd")
def case_replay_over_an_earlier_replay(ctx):
    (ctx.tmp / "old.rrd").write_bytes(b"an earlier replay")
    return Call(["replay", str(ctx.run), "--out", str(ctx.tmp / "old.rrd")], [ctx.run, ctx.tmp],
                here=True)


@case(2, r"refusing to overwrite .*replay-rep000-TEST\.rrd")
def case_replay_twice_into_its_default_name(ctx):
    run = ctx.copy_run()
    (run / "replay-rep000-TEST.rrd").write_bytes(b"the first replay")
    return Call(["replay", str(run)], [run], here=True)


@case(2, r"is a folder, not a file name")
def case_replay_onto_a_folder(ctx):
    return Call(["replay", str(ctx.run), "--out", str(ctx.run / "checkpoints")], [ctx.run],
                here=True)


@case(2, r"report already exists; a report is never overwritten")
def case_analyze_over_an_existing_report(ctx):
    (ctx.tmp / "report").mkdir()
    (ctx.tmp / "report" / "report.md").write_text("my notes")
    return Call(["analyze", str(ctx.run), "--out", str(ctx.tmp / "report")], [ctx.run, ctx.tmp],
                here=True)


@case(1, r"line 1: error: refusing to overwrite .*rep-000-TEST\.npz")
def case_talk_save_over_the_runs_own_checkpoint(ctx):
    run = ctx.talk_run()
    script = ctx.script(f":save {run / 'checkpoints' / 'rep-000-TEST.npz'}")
    return Call(["talk", str(run), "--script", script, "--no-log"], [run])


# ---------------------------------------------------------------------- verified logs
@case(2, r"rep-000\.mcap: damaged log: its data section .* does not match its CRC")
def case_analyze_a_log_whose_config_metadata_changed(ctx):
    run = ctx.copy_run()
    replace_once(run / "rep-000.mcap", b"success_tolerance = 0.1", b"success_tolerance = 0.9")
    return Call(["analyze", str(run)], [run], after=lambda r: absent(run / "report"), here=True)


@case(2, r"rep-000\.mcap: damaged log: its data section .* does not match its CRC")
def case_replay_a_log_whose_lexicon_metadata_changed(ctx):
    run = ctx.copy_run()
    replace_once(run / "rep-000.mcap", b"GRAB [is] CLOSE_LEFT_ARM [and] CLOSE_RIGHT_ARM",
                 b"GRAB [is] CLOSE_RIGHT_ARM [and] CLOSE_LEFT_ARM")
    return Call(["replay", str(run)], [run], here=True)


@case(2, r"rep-000\.mcap: damaged log: its footer does not point at its Data End record")
def case_replay_a_log_with_bytes_cut_from_its_metadata(ctx):
    run = ctx.copy_run()
    replace_once(run / "rep-000.mcap", b"success_tolerance = 0.1\n", b"")
    return Call(["replay", str(run)], [run], here=True)


@case(2, r"rep-000\.mcap: damaged log: its summary .* does not match its CRC")
def case_analyze_a_log_whose_summary_changed(ctx):
    run = ctx.copy_run()
    log = run / "rep-000.mcap"
    flip(log, len(log.read_bytes()) - 120)  # inside the summary's indexes
    return Call(["analyze", str(run)], [run], here=True)


@case(2, r"damaged log")
def case_replay_a_log_with_a_changed_chunk_byte(ctx):
    run = ctx.copy_run()
    flip(run / "rep-000.mcap", 40_000)  # inside the first chunk of steps
    return Call(["replay", str(run)], [run], here=True)


@case(2, r"damaged log")
def case_analyze_an_unfinished_log_with_a_changed_chunk_byte(ctx):
    run = as_killed(ctx.copy_run())
    log = run / "rep-000.mcap"
    cut(log, len(log.read_bytes()) - 5000)  # never finished: no data section CRC
    flip(log, 40_000)
    return Call(["analyze", str(run)], [run], here=True)


@case(2, r"log was never finished .* cut off before its metadata")
def case_analyze_a_log_cut_off_before_its_metadata(ctx):
    run = as_killed(ctx.copy_run())
    cut(run / "rep-000.mcap", 300)
    return Call(["analyze", str(run)], [run], here=True)


@case(2, r"log was never finished .* cut off before its metadata")
def case_replay_a_log_cut_off_before_its_metadata(ctx):
    run = as_killed(ctx.copy_run())
    cut(run / "rep-000.mcap", 300)
    return Call(["replay", str(run)], [run], here=True)


@case(2, r"the log of replication 1, rep-001\.mcap, is missing")
def case_replay_a_replication_whose_log_is_missing(ctx):
    run = ctx.copy_run()
    listed = read_manifest(run) | {"replications": 2, "logs": ["rep-000.mcap", "rep-001.mcap"]}
    (run / "manifest.json").write_text(json.dumps(listed))
    return Call(["replay", str(run), "--replication", "1"], [run], here=True)


@case(2, r"no logs to analyse .*rep-000\.mcap")
def case_analyze_a_run_whose_log_is_missing(ctx):
    run = ctx.copy_run()
    (run / "rep-000.mcap").unlink()
    return Call(["analyze", str(run)], [run], here=True)


# ---------------------------------------------------------------------- files read back
@case(2, r"summary\.json: levels must be an object")
def case_analyze_a_summary_of_the_wrong_shape(ctx):
    run = ctx.copy_run()
    (run / "summary.json").write_text(json.dumps(read_summary(run) | {"levels": 5}))
    return Call(["analyze", str(run)], [run], here=True)


@case(2, r"manifest\.json: logs must be a list")
def case_analyze_a_manifest_of_the_wrong_shape(ctx):
    run = ctx.copy_run()
    (run / "manifest.json").write_text(json.dumps(read_manifest(run) | {"logs": 5}))
    return Call(["analyze", str(run)], [run], here=True)


@case(2, r"manifest\.json is not JSON")
def case_replay_a_manifest_that_is_not_json(ctx):
    run = ctx.copy_run()
    (run / "manifest.json").write_bytes(b"\xff\xfe not json")
    return Call(["replay", str(run)], [run], here=True)


@case(2, r"sweep\.json: seeds must be an integer")
def case_resume_a_sweep_whose_state_has_the_wrong_shape(ctx):
    sweep = ctx.tmp / "sweep"
    shutil.copytree(ctx.sweep, sweep)
    state = json.loads((sweep / "sweep.json").read_text()) | {"seeds": "two"}
    (sweep / "sweep.json").write_text(json.dumps(state))
    return Call(["sweep", *TRIALS[:2], "--grid", "imitation.alpha=0.5", "--seeds", "1",
                 "--log", "trials", "--quiet", "--out", str(sweep)], [sweep], here=True)


@case(2, r"resumes only as it was started: --log steps \(it was started with trials\)")
def case_resume_a_sweep_with_another_log_level(ctx):
    return Call(["sweep", "--preset", "smoke", "--grid", "imitation.alpha=0.5", "--seeds", "1",
                 "--log", "steps", "--quiet", "--out", str(ctx.sweep)], [ctx.sweep], here=True)


@case(2, r"--seeds 3 \(it was started with 1\); --grid imitation\.alpha=0\.5,0\.6")
def case_resume_a_sweep_with_other_seeds_and_grid(ctx):
    return Call(["sweep", "--preset", "smoke", "--grid", "imitation.alpha=0.5,0.6", "--seeds",
                 "3", "--log", "trials", "--quiet", "--out", str(ctx.sweep)], [ctx.sweep],
                here=True)


@case(2, r"damaged checkpoint \(File is not a zip file\)")
def case_talk_to_a_truncated_checkpoint(ctx):
    run = ctx.talk_run()
    cut(run / "checkpoints" / "rep-000-TEST.npz", 2000)
    return Call(["talk", str(run), "--script", ctx.script(":words"), "--no-log"], [run])


@case(2, r"damaged checkpoint \(Bad CRC-32 for file 'w_in\.npy'\)")
def case_talk_to_a_checkpoint_with_a_bad_crc(ctx):
    run = ctx.talk_run()
    flip(run / "checkpoints" / "rep-000-TEST.npz", 200)
    return Call(["talk", str(run), "--script", ctx.script(":words"), "--no-log"], [run])


@case(2, r"notes\.npz is not a grounding checkpoint \(not an \.npz archive\)$")
def case_talk_to_a_file_that_is_not_a_checkpoint(ctx):
    (ctx.tmp / "notes.npz").write_text("my notes, not a checkpoint")
    return Call(["talk", str(ctx.tmp / "notes.npz"), "--no-log"], [ctx.tmp], here=True,
                after=lambda r: no_pickle_advice(r))
