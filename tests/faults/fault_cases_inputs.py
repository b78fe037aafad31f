"""Fault cases: inputs that are not regular files, integers past the columns they land in, and
too few file descriptors.

``/dev/zero`` and ``/dev/urandom`` were read until memory ran out, a FIFO with no writer blocked
for good: each input is now refused in one line that says what it is.  Random bytes on
``--script -`` get the same "not a text file" as in a file.  Config integers are bounded by the
log fields and analysis columns they land in (uint16 epochs, an Int16 replication, a uint32
step counter), and running out of descriptors is one line, in a run or a replay.
"""

from __future__ import annotations

import os

from fault_registry import SMOKE, Call, Ctx, absent, case, run_setting


def _fifo(ctx: Ctx, name: str = "fifo"):
    path = ctx.tmp / name
    os.mkfifo(path)
    return path


# ---------------------------------------------------------------------- not regular files
@case(2, r"cannot read config /dev/zero: it is a character device, not a regular file")
def case_run_with_dev_zero_as_its_config(ctx):
    return Call(["run", *SMOKE, "--config", "/dev/zero", "--out", str(ctx.tmp / "r")],
                [ctx.tmp], here=True, after=lambda r: absent(ctx.tmp / "r"))


@case(2, r"cannot read config .*fifo: it is a FIFO \(named pipe\), not a regular file")
def case_run_with_a_fifo_without_a_writer_as_its_config(ctx):
    """Run in its own process: were it to block, the case's timeout fails it."""
    return Call(["run", *SMOKE, "--config", str(_fifo(ctx)), "--out", str(ctx.tmp / "r")],
                [ctx.tmp], after=lambda r: absent(ctx.tmp / "r"))


@case(2, r"cannot read lexicon /dev/urandom: it is a character device")
def case_run_with_dev_urandom_as_its_lexicon(ctx):
    return Call(["run", *SMOKE, "--set", "lexicon=/dev/urandom", "--out", str(ctx.tmp / "r")],
                [ctx.tmp], here=True)


@case(2, r"cannot read script /dev/urandom: it is a character device, not a regular file")
def case_talk_with_dev_urandom_as_its_script(ctx):
    run = ctx.talk_run()
    return Call(["talk", str(run), "--script", "/dev/urandom", "--no-log"], [run])


@case(2, r"cannot read script .*fifo: it is a FIFO")
def case_talk_with_a_fifo_without_a_writer_as_its_script(ctx):
    run = ctx.talk_run()
    return Call(["talk", str(run), "--script", str(_fifo(ctx)), "--no-log"], [run])


@case(2, r"cannot read script .*lessons: it is a folder, not a regular file")
def case_talk_with_a_folder_as_its_script(ctx):
    run = ctx.talk_run()
    (ctx.tmp / "lessons").mkdir()
    return Call(["talk", str(run), "--script", str(ctx.tmp / "lessons"), "--no-log"], [run])


@case(2, r"cannot read checkpoint /dev/zero: it is a character device")
def case_talk_to_dev_zero(ctx):
    return Call(["talk", "/dev/zero", "--no-log"], [ctx.tmp], here=True)


@case(2, r"cannot read log .*fifo\.mcap: it is a FIFO")
def case_replay_a_fifo(ctx):
    return Call(["replay", str(_fifo(ctx, "fifo.mcap")), "--out", str(ctx.tmp / "x.rrd")],
                [ctx.tmp], here=True)


@case(2, r"cannot read .*manifest\.json: it is a FIFO")
def case_analyze_a_run_whose_manifest_is_a_fifo(ctx):
    run = ctx.copy_run()
    (run / "manifest.json").unlink()
    os.mkfifo(run / "manifest.json")
    return Call(["analyze", str(run)], [run], here=True)


@case(2, r"script \(standard input\) is not a text file \(byte \d+ is not UTF-8\)")
def case_talk_with_random_bytes_on_standard_input(ctx):
    """They once echoed raw control bytes to the terminal across 90 lines; the same bytes in
    a file got "not a text file"."""
    run = ctx.talk_run()
    noise = bytes(range(256)) * 16

    def after(r) -> None:
        assert len(r.stdout.splitlines()) <= 1 and "\x1b" not in r.stdout + r.stderr

    return Call(["talk", str(run), "--script", "-", "--no-log"], [run], stdin=noise,
                after=after)


@case(2, r"script \(standard input\) is not a text file \(control character 0x1b on line 2\)")
def case_talk_with_terminal_escapes_on_standard_input(ctx):
    run = ctx.talk_run()
    return Call(["talk", str(run), "--script", "-", "--no-log"], [run],
                stdin=b":words\n\x1b]0;title\x07\x1b[2J\n")


@case(2, r"script .*noise\.txt is not a text file")
def case_talk_with_random_bytes_in_its_script_file(ctx):
    run = ctx.talk_run()
    (ctx.tmp / "noise.txt").write_bytes(bytes(range(256)) * 16)
    return Call(["talk", str(run), "--script", str(ctx.tmp / "noise.txt"), "--no-log"], [run])


# ---------------------------------------------------------------------- integers in range
@case(2, r"curriculum\.bg_epochs must be in \[0, 65535\], got 3000000000")
def case_epochs_beyond_the_logs_epoch_field(ctx):
    """Accepted once, until `analyze` failed with polars' OverflowError."""
    return run_setting(ctx, "curriculum.bg_epochs=3000000000")


@case(2, r"curriculum\.hg2_epochs must be in \[0, 65535\], got 1000000000000000000000")
def case_epochs_beyond_any_integer_type(ctx):
    return run_setting(ctx, "curriculum.hg2_epochs=1000000000000000000000")


@case(2, r"seed must be in \[0, 9223372036854775807\], got 18446744073709551616")
def case_a_seed_beyond_the_tables_integers(ctx):
    return run_setting(ctx, "seed=18446744073709551616")


@case(2, r"replications must be in \(0, 32767\], got 40000")
def case_more_replications_than_the_scans_column_holds(ctx):
    return run_setting(ctx, "replications=40000")


@case(2, r"network\.input_units must be in \(0, 256\], got 300")
def case_more_input_units_than_a_word_code_holds(ctx):
    return run_setting(ctx, "network.input_units=300")


@case(2, r"sim\.solver_iterations must be in \(0, 10000\], got 1000000000000")
def case_solver_iterations_beyond_a_c_int(ctx):
    return run_setting(ctx, "sim.solver_iterations=1000000000000")


@case(2, r"more than the log's step counter holds \(4,294,967,295, a uint32\)")
def case_a_curriculum_longer_than_the_step_counter(ctx):
    return run_setting(ctx, "curriculum.bg_epochs=65535", "curriculum.hg1_epochs=65535",
                "curriculum.steps_per_action=65535")


# ---------------------------------------------------------------------- file descriptors
@case(2, r"too (many open files|few open files allowed).*ulimit -n")
def case_replay_with_twelve_file_descriptors(ctx):
    return Call(["replay", str(ctx.run), "--out", str(ctx.tmp / "x.rrd")], [ctx.run],
                descriptors=12, after=lambda r: absent(ctx.tmp / "x.rrd"))


@case(2, r"too (many open files|few open files allowed).*ulimit -n")
def case_run_with_twelve_file_descriptors(ctx):
    return Call(["run", *SMOKE, "--replications", "2", "--jobs", "2", "--out",
                 str(ctx.tmp / "r")], [ctx.tmp], descriptors=12)


@case(2, r"too few open files allowed \(ulimit -n is 8\): grounding needs at least 16")
def case_replay_with_eight_file_descriptors(ctx):
    """Below 16, rerun's import aborts the process (a Rust panic): refused before it."""
    return Call(["replay", str(ctx.run), "--out", str(ctx.tmp / "x.rrd")], [ctx.run],
                descriptors=8)
