"""Issue 14's faults, each as a user meets it: a bad input, a damaged file, a dying worker, a
Ctrl-C at a bad moment, a full disk, a folder the user may not write to.

Every case asserts the same four things: the exit status; that the first line of stderr is the
message (a pattern of it); that there is no traceback; and that nothing that existed before
changed (a SHA-256 of every file of the folders involved, before and after), with no
temporary file left behind.  Some cases check more (what the run folder says afterwards).

Cases refused before any work run in this process (no start-up to pay); the rest run
`grounding` in its own process, with faults injected through ``inject/sitecustomize.py``.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import socket
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from fault_support import (
    Result,
    can_mount,
    changed,
    cut,
    flip,
    grounding,
    grounding_here,
    read_only,
    replace_once,
    small_disk,
    snapshot,
    temporaries,
)

SMOKE = ("--preset", "smoke", "--quiet", "--no-report", "--no-replay")
TRIALS = (*SMOKE, "--log", "trials")


@dataclass
class Call:
    """What a case runs, and what it must leave alone."""

    args: list[str]
    watch: list[Path]  # folders and files whose every byte must stay as it was
    faults: tuple[str, ...] = ()
    here: bool = False  # refused before any work: run in this process
    obey_modes: bool = False  # file modes apply even to root (fault_support.grounding)
    after: Callable[[Result], None] | None = None  # more checks of what it left


@dataclass
class Ctx:
    tmp: Path
    run: Path  # a logged smoke run (steps, checkpoints), shared: never to be changed
    sweep: Path  # a finished sweep (trials only), shared
    talk_source: Path  # a trained smoke run's checkpoints (conftest's smoke_run)
    mount: bool  # a tmpfs can be mounted here
    disks: list = field(default_factory=list)  # open small disks, closed after the case

    def copy_run(self, name: str = "run") -> Path:
        target = self.tmp / name
        shutil.copytree(self.run, target)
        return target

    def talk_run(self) -> Path:
        target = self.tmp / "talk"
        shutil.copytree(self.talk_source, target)
        return target

    def script(self, *lines: str) -> str:
        path = self.tmp / "lesson.txt"
        path.write_text("\n".join(lines) + "\n")
        return str(path)

    def disk(self, free_kb: int = 0, only: str = "") -> tuple[Path, tuple]:
        """A full (or nearly full) disk; ``only``: without a tmpfs, which file to refuse."""
        manager = small_disk(self.tmp / f"disk{len(self.disks)}", free_kb, self.mount, only)
        self.disks.append(manager)
        return manager.__enter__()

    def read_only(self) -> Path:
        return read_only(self.tmp / "ro")


CASES: dict[str, tuple[Callable[[Ctx], Call], int, str]] = {}


def case(code: int, first: str):
    """Register a case: its exit status and a pattern the first line of stderr matches."""
    def register(fn):
        CASES[fn.__name__.removeprefix("case_")] = (fn, code, first)
        return fn
    return register


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _manifest(folder: Path) -> dict:
    return json.loads((folder / "manifest.json").read_text())


def _summary(folder: Path) -> dict:
    return json.loads((folder / "summary.json").read_text())


# ---------------------------------------------------------------------- nothing overwritten
@case(2, r"refusing to overwrite .*rep-000\.mcap")
def case_live_view_saved_over_a_log(ctx):
    return Call(["run", *SMOKE, "--rerun", f"save={ctx.run / 'rep-000.mcap'}",
                 "--out", str(ctx.tmp / "new")], [ctx.run], here=True,
                after=lambda r: _absent(ctx.tmp / "new"))


@case(2, r"folder .*nowhere does not exist")
def case_live_view_saved_into_a_missing_folder(ctx):
    return Call(["run", *SMOKE, "--rerun", f"save={ctx.tmp / 'nowhere' / 'live.rrd'}",
                 "--out", str(ctx.tmp / "new")], [ctx.run], here=True,
                after=lambda r: _absent(ctx.tmp / "new"))


@case(2, r"already exists; a run is never overwritten")
def case_run_into_an_existing_run(ctx):
    return Call(["run", *SMOKE, "--out", str(ctx.run)], [ctx.run], here=True)


@case(2, r"already exists; a run is never overwritten")
def case_run_into_an_existing_empty_folder(ctx):
    (ctx.tmp / "empty").mkdir()
    return Call(["run", *SMOKE, "--out", str(ctx.tmp / "empty")], [ctx.tmp], here=True,
                after=lambda r: _empty(ctx.tmp / "empty"))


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
    return Call(["analyze", str(run)], [run], after=lambda r: _absent(run / "report"), here=True)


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
    run = ctx.copy_run()
    log = run / "rep-000.mcap"
    cut(log, len(log.read_bytes()) - 5000)  # never finished: no data section CRC
    flip(log, 40_000)
    return Call(["analyze", str(run)], [run], here=True)


@case(2, r"log was never finished .* cut off before its metadata")
def case_analyze_a_log_cut_off_before_its_metadata(ctx):
    run = ctx.copy_run()
    cut(run / "rep-000.mcap", 300)
    return Call(["analyze", str(run)], [run], here=True)


@case(2, r"log was never finished .* cut off before its metadata")
def case_replay_a_log_cut_off_before_its_metadata(ctx):
    run = ctx.copy_run()
    cut(run / "rep-000.mcap", 300)
    return Call(["replay", str(run)], [run], here=True)


@case(2, r"the log of replication 1, rep-001\.mcap, is missing")
def case_replay_a_replication_whose_log_is_missing(ctx):
    run = ctx.copy_run()
    manifest = _manifest(run) | {"replications": 2, "logs": ["rep-000.mcap", "rep-001.mcap"]}
    (run / "manifest.json").write_text(json.dumps(manifest))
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
    (run / "summary.json").write_text(json.dumps(_summary(run) | {"levels": 5}))
    return Call(["analyze", str(run)], [run], here=True)


@case(2, r"manifest\.json: logs must be a list")
def case_analyze_a_manifest_of_the_wrong_shape(ctx):
    run = ctx.copy_run()
    (run / "manifest.json").write_text(json.dumps(_manifest(run) | {"logs": 5}))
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
                after=lambda r: _no_pickle_advice(r))


# ---------------------------------------------------------------------- inputs in range
@case(2, r"network\.output_units must be 8, one per driven joint")
def case_a_network_without_an_output_per_joint(ctx):
    return Call(["run", *SMOKE, "--set", "network.output_units=7", "--out",
                 str(ctx.tmp / "r")], [ctx.tmp], here=True)


@case(2, r"network\.module_size must divide network\.output_units \(8\)")
def case_a_modular_network_that_cannot_be_built(ctx):
    return Call(["run", *SMOKE, "--set", "network.module_size=3", "--out",
                 str(ctx.tmp / "r")], [ctx.tmp], here=True)


@case(2, r"network\.hidden_units must be 8 when steps are logged")
def case_hidden_units_the_step_log_cannot_hold(ctx):
    return Call(["run", *SMOKE, "--set", "network.architecture=full", "--set",
                 "network.hidden_units=16", "--out", str(ctx.tmp / "r")], [ctx.tmp], here=True)


@case(2, r"sim\.object_mass must be > 0, got -1\.0")
def case_a_negative_mass(ctx):
    return Call(["run", *SMOKE, "--set", "sim.object_mass=-1", "--out", str(ctx.tmp / "r")],
                [ctx.tmp], here=True)


@case(2, r"sim\.wheel_max_speed must be > 0, got -4\.0")
def case_a_negative_speed(ctx):
    return Call(["run", *SMOKE, "--set", "sim.wheel_max_speed=-4", "--out",
                 str(ctx.tmp / "r")], [ctx.tmp], here=True)


@case(2, r"scoring\.success_tolerance must be a finite number, got inf")
def case_an_infinite_tolerance(ctx):
    return Call(["run", *SMOKE, "--set", "scoring.success_tolerance=inf", "--out",
                 str(ctx.tmp / "r")], [ctx.tmp], here=True)


@case(2, r"curriculum\.hg_learning_rate must be a finite number, got nan")
def case_a_learning_rate_that_is_not_a_number(ctx):
    path = ctx.tmp / "my.toml"
    path.write_text("[curriculum]\nhg_learning_rate = nan\n")
    return Call(["run", *SMOKE, "--config", str(path), "--out", str(ctx.tmp / "r")], [ctx.tmp],
                here=True)


@case(2, r"config .*latin1\.toml is not UTF-8 text")
def case_a_config_file_that_is_not_utf8(ctx):
    path = ctx.tmp / "latin1.toml"
    path.write_bytes("# réglages\nseed = 1\n".encode("latin-1"))
    return Call(["run", *SMOKE, "--config", str(path), "--out", str(ctx.tmp / "r")], [ctx.tmp],
                here=True)


def _lexicon(ctx: Ctx, text: bytes) -> list[str]:
    path = ctx.tmp / "words.toml"
    path.write_bytes(text)
    return ["run", *SMOKE, "--set", f"lexicon={path}", "--out", str(ctx.tmp / "r")]


@case(2, r"words\.toml: unknown key 'basics' \(did you mean basic\?\)")
def case_a_lexicon_with_a_misspelled_key(ctx):
    return Call(_lexicon(ctx, b'basic = ["CLOSE_LEFT_ARM", "MOVE_FORWARD"]\n'
                              b'basics = ["OPEN_LEFT_ARM"]\n'), [ctx.tmp], here=True)


@case(2, r"words\.toml: basic must be a list of words, got 'CLOSE_LEFT_ARM'")
def case_a_lexicon_value_of_the_wrong_type(ctx):
    return Call(_lexicon(ctx, b'basic = "CLOSE_LEFT_ARM"\n'), [ctx.tmp], here=True)


@case(2, r"words\.toml: input_units must be a whole number > 0, got '26'")
def case_a_lexicon_size_of_the_wrong_type(ctx):
    return Call(_lexicon(ctx, b'input_units = "26"\nbasic = ["MOVE_FORWARD"]\n'), [ctx.tmp],
                here=True)


@case(2, r"lexicon .*words\.toml is not UTF-8 text")
def case_a_lexicon_that_is_not_utf8(ctx):
    return Call(_lexicon(ctx, 'basic = ["MOVE_FORWARD"] # avancé\n'.encode("latin-1")),
                [ctx.tmp], here=True)


# ---------------------------------------------------------------------- outside things
@case(2, r"cannot reach a rerun viewer at rerun\+http://127\.0\.0\.1:\d+/proxy")
def case_run_with_an_unreachable_live_viewer(ctx):
    url = f"rerun+http://127.0.0.1:{_free_port()}/proxy"
    return Call(["run", *SMOKE, "--rerun", f"connect={url}", "--out", str(ctx.tmp / "r")],
                [ctx.tmp], here=True, after=lambda r: _absent(ctx.tmp / "r"))


@case(2, r"cannot reach a rerun viewer at rerun\+http://127\.0\.0\.1:\d+/proxy")
def case_talk_with_an_unreachable_live_viewer(ctx):
    run = ctx.talk_run()
    url = f"rerun+http://127.0.0.1:{_free_port()}/proxy"
    return Call(["talk", str(run), "--script", ctx.script(":words"), "--rerun",
                 f"connect={url}"], [run])


# ---------------------------------------------------------------------- processes
@case(1, r"^grounding run: error: replication 1: the worker process died")
def case_a_worker_killed_by_the_os(ctx):
    out = ctx.tmp / "r"

    def after(r: Result) -> None:
        assert _manifest(out)["status"] == "failed"
        reps = _summary(out)["replications"]
        assert reps[0]["completed"] and not reps[0]["error"] and reps[1]["error"]
        assert _summary(out)["replications_completed"] == 1
        assert r.stderr.count("error: replication") == 1

    return Call(["run", *TRIALS, "--replications", "2", "--jobs", "2", "--out", str(out)],
                [ctx.tmp], faults=("kill-worker@1",), after=after)


@case(1, r"^grounding run: error: replication 0: ZeroDivisionError: injected bug \(a bug")
def case_a_worker_that_raises_a_bug(ctx):
    out = ctx.tmp / "r"

    def after(r: Result) -> None:
        assert _manifest(out)["status"] == "failed"
        assert "Traceback" in json.loads((out / "rep-000.json").read_text())["traceback"]
        assert _summary(out)["replications"][1]["completed"]

    return Call(["run", *TRIALS, "--replications", "2", "--jobs", "2", "--out", str(out)],
                [ctx.tmp], faults=("raise-in-worker@0",), after=after)


@case(130, r"stopping after the current trials")
def case_ctrl_c_while_the_pool_shuts_down(ctx):
    out = ctx.tmp / "r"

    def after(r: Result) -> None:
        assert _manifest(out)["status"] == "interrupted"
        assert _summary(out)["replications_completed"] == 2

    return Call(["run", *TRIALS, "--replications", "2", "--jobs", "2", "--out", str(out)],
                [ctx.tmp], faults=("sigint-at-shutdown",), after=after)


@case(1, r"replication 0: a weight became NaN in stage BG, epoch 0, while learning")
def case_a_weight_that_becomes_nan(ctx):
    out = ctx.tmp / "r"
    return Call(["run", *TRIALS, "--out", str(out)], [ctx.tmp], faults=("nan-weight@0.05",),
                after=lambda r: _status(out, "failed"))


@case(1, r"replication 0: the physics gave a non-finite joint angle .* not the network")
def case_a_nan_from_the_physics(ctx):
    out = ctx.tmp / "r"
    return Call(["run", *TRIALS, "--out", str(out)], [ctx.tmp], faults=("nan-physics@30",),
                after=lambda r: _status(out, "failed"))


@case(130, r"^grounding: interrupted$")
def case_ctrl_c_while_a_replay_is_written(ctx):
    out = ctx.tmp / "x.rrd"
    return Call(["replay", str(ctx.run), "--out", str(out)], [ctx.run],
                faults=("sigint-in-replay",), after=lambda r: _absent(out))


@case(130, r"interrupted while teaching WAVE \(line 1\)")
def case_ctrl_c_while_a_talk_script_teaches(ctx):
    run = ctx.talk_run()
    script = ctx.script("WAVE is LIFT_LEFT_ARM and MOVE_BACKWARD", ":words")
    return Call(["talk", str(run), "--script", script, "--epochs", "2", "--no-log"], [run],
                faults=("sigint-at-teach",), after=lambda r: _not_in(":words", r.stdout))


# ---------------------------------------------------------------------- full disks
@case(2, r"cannot write .*config\.toml: No space left on device")
def case_run_onto_a_full_disk(ctx):
    disk, faults = ctx.disk(0)
    return Call(["run", *SMOKE, "--out", str(disk / "r")], [ctx.tmp], faults=faults)


@case(1, r"^grounding run: error: replication 0: cannot (write|create) log .*rep-000\.mcap: No")
def case_run_whose_log_fills_the_disk(ctx):
    disk, faults = ctx.disk(24, only="rep-000.mcap")  # the folder's first files fit, the log not
    out = disk / "r"

    def after(r: Result) -> None:
        assert _manifest(out)["status"] == "failed"
        assert re.match("cannot (write|create) log", _summary(out)["replications"][0]["error"])

    return Call(["run", *SMOKE, "--out", str(out)], [ctx.tmp], faults=faults, after=after)


@case(2, r"cannot write .*x\.rrd: No space left on device")
def case_replay_onto_a_full_disk(ctx):
    disk, faults = ctx.disk(0)
    return Call(["replay", str(ctx.run), "--out", str(disk / "x.rrd")], [ctx.run, ctx.tmp],
                faults=faults, after=lambda r: _absent(disk / "x.rrd"))


@case(2, r"cannot .*report.*: No space left on device")
def case_analyze_onto_a_full_disk(ctx):
    if not ctx.mount:
        pytest.skip("a report's figures are written by matplotlib: only a real full disk")
    disk, faults = ctx.disk(0)
    return Call(["analyze", str(ctx.run), "--out", str(disk / "report")], [ctx.run, ctx.tmp],
                faults=faults, after=lambda r: _absent(disk / "report"))


@case(1, r"line 1: error: cannot write .*wave\.npz: No space left on device")
def case_talk_save_onto_a_full_disk(ctx):
    run = ctx.talk_run()
    disk, faults = ctx.disk(0)
    return Call(["talk", str(run), "--script", ctx.script(f":save {disk / 'wave.npz'}"),
                 "--no-log"], [run, ctx.tmp], faults=faults)


# ---------------------------------------------------------------------- permission
@case(2, r"cannot create run .*ro/r: Permission denied")
def case_run_into_a_folder_without_write_permission(ctx):
    ro = ctx.read_only()
    return Call(["run", *SMOKE, "--out", str(ro / "r")], [ro], obey_modes=True)


@case(2, r"cannot write into folder .*ro \(Permission denied\)")
def case_replay_into_a_folder_without_write_permission(ctx):
    ro = ctx.read_only()
    return Call(["replay", str(ctx.run), "--out", str(ro / "x.rrd")], [ro, ctx.run],
                obey_modes=True)


@case(2, r"cannot create report .*run/report: Permission denied")
def case_analyze_into_a_folder_without_write_permission(ctx):
    run = ctx.copy_run()
    read_only(run)
    return Call(["analyze", str(run)], [run], obey_modes=True)


@case(1, r"line 1: error: cannot write .*ro/x\.npz: Permission denied")
def case_talk_save_into_a_folder_without_write_permission(ctx):
    run, ro = ctx.talk_run(), ctx.read_only()
    script = ctx.script(f":save {ro / 'x.npz'}")
    return Call(["talk", str(run), "--script", script, "--no-log"], [ro, run], obey_modes=True)


@case(2, r"cannot create sweep folder .*ro/s: Permission denied")
def case_sweep_into_a_folder_without_write_permission(ctx):
    ro = ctx.read_only()
    return Call(["sweep", "--preset", "smoke", "--grid", "imitation.alpha=0.5", "--log", "off",
                 "--quiet", "--out", str(ro / "s")], [ro], obey_modes=True)


# ---------------------------------------------------------------------- checks
def _absent(path: Path) -> None:
    assert not path.exists(), f"{path} was left behind"


def _empty(path: Path) -> None:
    assert path.is_dir() and not any(path.iterdir()), f"{path} was written into"


def _status(folder: Path, status: str) -> None:
    assert _manifest(folder)["status"] == status


def _not_running(folder: Path) -> None:
    if (folder / "manifest.json").exists():  # a full disk may refuse even the manifest
        assert _manifest(folder)["status"] != "running"


def _not_in(text: str, out: str) -> None:
    assert text not in out


def _no_pickle_advice(r: Result) -> None:
    assert "pickle" not in r.stderr


@pytest.fixture(scope="session")
def mountable():
    """A tmpfs can be mounted (GROUNDING_TEST_NO_TMPFS=1 tries the patched writer instead)."""
    return not os.environ.get("GROUNDING_TEST_NO_TMPFS") and can_mount()


@pytest.fixture(scope="session")
def fault_run(tmp_path_factory) -> Path:
    """A logged smoke run (steps and checkpoints, no report, no replay), once a session."""
    out = tmp_path_factory.mktemp("fault-run") / "run"
    r = grounding("run", *SMOKE, "--out", str(out))
    assert r.code == 0, r.stderr
    return out


@pytest.fixture(scope="session")
def fault_sweep(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("fault-sweep") / "sweep"
    r = grounding("sweep", "--preset", "smoke", "--grid", "imitation.alpha=0.5", "--seeds", "1",
                  "--log", "trials", "--quiet", "--out", str(out))
    assert r.code == 0, r.stderr
    return out


@pytest.mark.parametrize("name", list(CASES))
def test_fault(name, tmp_path, fault_run, fault_sweep, smoke_run, mountable):
    make, code, first = CASES[name]
    ctx = Ctx(tmp_path, fault_run, fault_sweep, smoke_run, mountable)
    try:
        call = make(ctx)
        before = snapshot(*call.watch)
        if call.here:
            result = grounding_here(*call.args)
        else:
            result = grounding(*call.args, faults=call.faults, obey_modes=call.obey_modes)
        assert "Traceback" not in result.stderr + result.stdout, result.stderr
        assert result.code == code, (result.code, result.stderr, result.stdout[-2000:])
        assert re.search(first, result.first_line), (first, result.stderr)
        assert not changed(before, snapshot(*call.watch)), "a file that existed changed"
        assert not temporaries(*call.watch), "a temporary file was left behind"
        if call.after is not None:
            call.after(result)
    finally:
        for disk in reversed(ctx.disks):
            disk.__exit__(None, None, None)


def test_there_are_enough_cases():
    assert len(CASES) >= 40
