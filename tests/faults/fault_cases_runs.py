"""Fault cases: inputs out of range, things outside that do not answer, dying and
interrupted processes, full disks, folders without write permission."""

from __future__ import annotations

import json
import re

import pytest
from fault_registry import (
    SMOKE,
    TRIALS,
    Call,
    Ctx,
    absent,
    case,
    free_port,
    not_in,
    read_manifest,
    read_summary,
    run_setting,
    status_is,
)
from fault_support import Result, read_only


# ---------------------------------------------------------------------- inputs in range
@case(2, r"network\.output_units must be 8, one per driven joint")
def case_a_network_without_an_output_per_joint(ctx):
    return run_setting(ctx, "network.output_units=7")


@case(2, r"network\.module_size must divide network\.output_units \(8\)")
def case_a_modular_network_that_cannot_be_built(ctx):
    return run_setting(ctx, "network.module_size=3")


@case(2, r"network\.hidden_units must be 8, got 16 \(or network\.architecture = \"full\"\)")
def case_a_modular_network_of_another_hidden_size(ctx):
    return run_setting(ctx, "network.hidden_units=16")


@case(2, r"sim\.object_mass must be > 0, got -1\.0")
def case_a_negative_mass(ctx):
    return run_setting(ctx, "sim.object_mass=-1")


@case(2, r"sim\.wheel_max_speed must be > 0, got -4\.0")
def case_a_negative_speed(ctx):
    return run_setting(ctx, "sim.wheel_max_speed=-4")


@case(2, r"scoring\.success_tolerance must be a finite number, got inf")
def case_an_infinite_tolerance(ctx):
    return run_setting(ctx, "scoring.success_tolerance=inf")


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
    url = f"rerun+http://127.0.0.1:{free_port()}/proxy"
    return Call(["run", *SMOKE, "--rerun", f"connect={url}", "--out", str(ctx.tmp / "r")],
                [ctx.tmp], here=True, after=lambda r: absent(ctx.tmp / "r"))


@case(2, r"cannot reach a rerun viewer at rerun\+http://127\.0\.0\.1:\d+/proxy")
def case_talk_with_an_unreachable_live_viewer(ctx):
    run = ctx.talk_run()
    url = f"rerun+http://127.0.0.1:{free_port()}/proxy"
    return Call(["talk", str(run), "--script", ctx.script(":words"), "--rerun",
                 f"connect={url}"], [run])


# ---------------------------------------------------------------------- processes
@case(1, r"^grounding run: error: replication 1: the worker process died")
def case_a_worker_killed_by_the_os(ctx):
    out = ctx.tmp / "r"

    def after(r: Result) -> None:
        assert read_manifest(out)["status"] == "failed"
        reps = read_summary(out)["replications"]
        assert reps[0]["completed"] and not reps[0]["error"] and reps[1]["error"]
        assert read_summary(out)["replications_completed"] == 1
        assert r.stderr.count("error: replication") == 1

    return Call(["run", *TRIALS, "--replications", "2", "--jobs", "2", "--out", str(out)],
                [ctx.tmp], faults=("kill-worker@1",), after=after)


@case(1, r"^grounding run: error: replication 0: ZeroDivisionError: injected bug \(a bug")
def case_a_worker_that_raises_a_bug(ctx):
    out = ctx.tmp / "r"

    def after(r: Result) -> None:
        assert read_manifest(out)["status"] == "failed"
        assert "Traceback" in json.loads((out / "rep-000.json").read_text())["traceback"]
        assert read_summary(out)["replications"][1]["completed"]

    return Call(["run", *TRIALS, "--replications", "2", "--jobs", "2", "--out", str(out)],
                [ctx.tmp], faults=("raise-in-worker@0",), after=after)


@case(130, r"stopping after the current trials")
def case_ctrl_c_while_the_pool_shuts_down(ctx):
    out = ctx.tmp / "r"

    def after(r: Result) -> None:
        assert read_manifest(out)["status"] == "interrupted"
        assert read_summary(out)["replications_completed"] == 2

    return Call(["run", *TRIALS, "--replications", "2", "--jobs", "2", "--out", str(out)],
                [ctx.tmp], faults=("sigint-at-shutdown",), after=after)


@case(1, r"replication 0: a weight became NaN in stage BG, epoch 0, while learning")
def case_a_weight_that_becomes_nan(ctx):
    out = ctx.tmp / "r"
    return Call(["run", *TRIALS, "--out", str(out)], [ctx.tmp], faults=("nan-weight@0.05",),
                after=lambda r: status_is(out, "failed"))


@case(1, r"replication 0: the physics gave a non-finite joint angle .* not the network")
def case_a_nan_from_the_physics(ctx):
    out = ctx.tmp / "r"
    return Call(["run", *TRIALS, "--out", str(out)], [ctx.tmp], faults=("nan-physics@30",),
                after=lambda r: status_is(out, "failed"))


@case(130, r"^grounding: interrupted$")
def case_ctrl_c_while_a_replay_is_written(ctx):
    out = ctx.tmp / "x.rrd"
    return Call(["replay", str(ctx.run), "--out", str(out)], [ctx.run],
                faults=("sigint-in-replay",), after=lambda r: absent(out))


@case(130, r"interrupted while teaching WAVE \(line 1\)")
def case_ctrl_c_while_a_talk_script_teaches(ctx):
    run = ctx.talk_run()
    script = ctx.script("WAVE is LIFT_LEFT_ARM and MOVE_BACKWARD", ":words")
    return Call(["talk", str(run), "--script", script, "--epochs", "2", "--no-log"], [run],
                faults=("sigint-at-teach",), after=lambda r: not_in(":words", r.stdout))


# ---------------------------------------------------------------------- full disks
@case(2, r"cannot write .*config\.toml: No space left on device")
def case_run_onto_a_full_disk(ctx):
    disk, faults = ctx.disk(0)
    return Call(["run", *SMOKE, "--out", str(disk / "r")], [ctx.tmp], faults=faults)


@case(1, r"^grounding run: error: replication 0: cannot (write|create) log .*rep-000\.mcap: No")
def case_run_whose_log_fills_the_disk(ctx):
    disk, faults = ctx.disk(32, only="rep-000.mcap")  # the folder's first files fit, the log not
    out = disk / "r"

    def after(r: Result) -> None:
        assert read_manifest(out)["status"] == "failed"
        error = read_summary(out)["replications"][0]["error"]
        assert re.match("cannot (write|create) log", error)

    return Call(["run", *SMOKE, "--out", str(out)], [ctx.tmp], faults=faults, after=after)


@case(1, r"^grounding run: error: replay: cannot write .*replay\.rrd: No space left on device")
def case_run_whose_replay_fills_the_disk(ctx):
    disk, faults = ctx.disk(800, only="replay.rrd")  # the run fits (~500 KiB), its replay not
    out = disk / "r"

    def after(r: Result) -> None:
        status_is(out, "complete")  # the run itself is whole
        absent(out / "replay.rrd")

    return Call(["run", "--preset", "smoke", "--quiet", "--no-report", "--out", str(out)],
                [ctx.tmp], faults=faults, after=after)


@case(2, r"cannot write .*x\.rrd: No space left on device")
def case_replay_onto_a_full_disk(ctx):
    disk, faults = ctx.disk(0)
    return Call(["replay", str(ctx.run), "--out", str(disk / "x.rrd")], [ctx.run, ctx.tmp],
                faults=faults, after=lambda r: absent(disk / "x.rrd"))


@case(2, r"cannot .*report.*: No space left on device")
def case_analyze_onto_a_full_disk(ctx):
    if not ctx.mount:
        pytest.skip("a report's figures are written by matplotlib: only a real full disk")
    disk, faults = ctx.disk(0)
    return Call(["analyze", str(ctx.run), "--out", str(disk / "report")], [ctx.run, ctx.tmp],
                faults=faults, after=lambda r: absent(disk / "report"))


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
