"""Fault cases: nothing planted beside an output takes a write, and no output makes a folder.

A planted symbolic link (to a file the user owns, or dangling) or a hard link, at an output's
final name or at the temporary name the writer once used (``.<name>.<pid>.tmp``, guessable),
for every kind of output: a replay, an export, a report, a run or sweep folder, a live view's
file, a `:save`d checkpoint, a talk log, the talk history, a sweep's state.  Each is refused in
one line naming the link, and the file it points at is left as it was (``victim``).  A folder
that an output lies in may be a link: that is the user's choice, and it is followed.
"""

from __future__ import annotations

import os
from pathlib import Path

from fault_registry import SMOKE, TRIALS, Call, Ctx, absent, case

VICTIM = b"the user's own file\n"


def _victim(ctx: Ctx):
    """A file of the user's in a folder of its own, watched (it must not change)."""
    home = ctx.tmp / "mine"
    home.mkdir(exist_ok=True)
    victim = home / "notes.txt"
    victim.write_bytes(VICTIM)
    return home, victim


def _planted(ctx: Ctx, name: str, dangling: bool = False):
    """A symbolic link at ``ctx.tmp / name``, to the victim or to nothing."""
    home, victim = _victim(ctx)
    link = ctx.tmp / name
    link.symlink_to(home / "nowhere" if dangling else victim)
    return link, home


def _unwritten(home):
    def check(r) -> None:
        assert (home / "notes.txt").read_bytes() == VICTIM
        absent(home / "nowhere")
    return check


# ---------------------------------------------------------------------- the case
@case(0, r"^$")
def case_replay_with_its_old_temporary_name_planted(ctx):
    """The writer's old temporary name was `.<name>.<pid>.tmp`: planted as a link, it took the
    replay and then became the replay's name.  This process is the writer here."""
    home, victim = _victim(ctx)
    out = ctx.tmp / "y.rrd"
    (ctx.tmp / f".y.rrd.{os.getpid()}.tmp").symlink_to(victim)

    def after(r) -> None:
        _unwritten(home)(r)
        assert out.is_file() and not out.is_symlink() and out.stat().st_size > 1000

    return Call(["replay", str(ctx.run), "--out", str(out)], [ctx.run, home], here=True,
                after=after)


# ---------------------------------------------------------------------- each kind of output
@case(2, r"refusing to write .*r\.rrd: it is a symbolic link \(to .*notes\.txt\)")
def case_replay_onto_a_planted_link(ctx):
    link, home = _planted(ctx, "r.rrd")
    return Call(["replay", str(ctx.run), "--out", str(link)], [ctx.run, home], here=True,
                after=_unwritten(home))


@case(2, r"refusing to write .*replay-rep000-TEST\.rrd: it is a symbolic link")
def case_replay_whose_default_name_is_a_dangling_link(ctx):
    run = ctx.copy_run()
    home, _ = _victim(ctx)
    (run / "replay-rep000-TEST.rrd").symlink_to(home / "nowhere")
    return Call(["replay", str(run)], [run, home], here=True, after=_unwritten(home))


@case(2, r"refusing to overwrite .*r\.rrd: nothing that exists is ever overwritten")
def case_replay_onto_a_hard_link(ctx):
    home, victim = _victim(ctx)
    os.link(victim, ctx.tmp / "r.rrd")
    return Call(["replay", str(ctx.run), "--out", str(ctx.tmp / "r.rrd")], [ctx.run, home],
                here=True, after=_unwritten(home))


@case(2, r"refusing to write .*e\.mcap: it is a symbolic link \(to .*nowhere\)")
def case_export_onto_a_dangling_link_is_refused_before_any_work(ctx):
    """It used to do all the work, then say the file "appeared while writing"."""
    link, home = _planted(ctx, "e.mcap", dangling=True)
    return Call(["export", str(ctx.run), "--to", "ros2", "--out", str(link)], [ctx.run, home],
                here=True, after=_unwritten(home))


@case(2, r"report already exists; a report is never overwritten")
def case_analyze_into_a_dangling_link(ctx):
    link, home = _planted(ctx, "report", dangling=True)
    return Call(["analyze", str(ctx.run), "--out", str(link)], [ctx.run, home], here=True,
                after=_unwritten(home))


@case(2, r"out already exists; a run is never overwritten")
def case_run_into_a_dangling_link(ctx):
    link, home = _planted(ctx, "out", dangling=True)
    return Call(["run", *SMOKE, "--out", str(link)], [home], here=True, after=_unwritten(home))


@case(2, r"live view: refusing to write .*live\.rrd: it is a symbolic link")
def case_run_whose_live_view_file_is_a_planted_link(ctx):
    link, home = _planted(ctx, "live.rrd")
    return Call(["run", *SMOKE, "--rerun", f"save={link}", "--out", str(ctx.tmp / "r")], [home],
                here=True, after=lambda r: (_unwritten(home)(r), absent(ctx.tmp / "r")))


@case(1, r"line 1: error: refusing to write .*wave\.npz: it is a symbolic link")
def case_talk_save_onto_a_planted_link(ctx):
    run = ctx.talk_run()
    link, home = _planted(ctx, "wave.npz")
    return Call(["talk", str(run), "--script", ctx.script(f":save {link}"), "--no-log"],
                [run, home], after=_unwritten(home))


@case(1, r"line 1: error: refusing to overwrite .*wave\.npz: nothing that exists")
def case_talk_save_onto_a_hard_link(ctx):
    run = ctx.talk_run()
    home, victim = _victim(ctx)
    os.link(victim, ctx.tmp / "wave.npz")
    return Call(["talk", str(run), "--script", ctx.script(f":save {ctx.tmp / 'wave.npz'}"),
                 "--no-log"], [run, home], after=_unwritten(home))


@case(0, r"^$")
def case_talk_whose_log_and_history_names_are_planted_links(ctx):
    """talk-000.mcap (dangling) and talk-history (to the victim), planted in the run folder:
    the session logs to talk-001.mcap, and its history goes nowhere near the victim."""
    run = ctx.talk_run()
    home, victim = _victim(ctx)
    (run / "talk-000.mcap").symlink_to(home / "nowhere")
    (run / "talk-history").symlink_to(victim)

    def after(r) -> None:
        _unwritten(home)(r)
        assert (run / "talk-001.mcap").is_file() and not (run / "talk-001.mcap").is_symlink()

    return Call(["talk", str(run), "--script", ctx.script("GRAB")], [run, home], after=after)


@case(2, r"refusing to write .*manifest\.json: it is a symbolic link")
def case_sweep_resumed_over_a_state_file_made_a_link(ctx):
    """Even a file the sweep replaces (a combination's manifest) is never written through a
    link put in its place."""
    import shutil

    sweep = ctx.tmp / "sweep"
    shutil.copytree(ctx.sweep, sweep)
    home, victim = _victim(ctx)
    manifest = sweep / "imitation.alpha=0.5" / "manifest.json"
    manifest.unlink()
    manifest.symlink_to(victim)
    return Call(["sweep", *TRIALS[:2], "--grid", "imitation.alpha=0.5", "--seeds", "1",
                 "--log", "trials", "--quiet", "--out", str(sweep)], [home], here=True,
                after=_unwritten(home))


@case(0, r"^$")
def case_replay_into_a_folder_that_is_a_link_follows_it(ctx):
    """A link among an output's folders is the user's choice (runs/ on another disk)."""
    real = ctx.tmp / "elsewhere"
    real.mkdir()
    (ctx.tmp / "linked").symlink_to(real)
    return Call(["replay", str(ctx.run), "--out", str(ctx.tmp / "linked" / "x.rrd")], [ctx.run],
                here=True, after=lambda r: (real / "x.rrd").stat())


# ---------------------------------------------------------------------- no folder is made
@case(2, r"cannot create run .*no/r: its folder .*no does not exist")
def case_run_into_a_missing_folder(ctx):
    return Call(["run", *SMOKE, "--out", str(ctx.tmp / "no" / "r")], [ctx.tmp], here=True,
                after=lambda r: absent(ctx.tmp / "no"))


@case(2, r"cannot create sweep folder .*no/s: its folder .*no does not exist")
def case_sweep_into_a_missing_folder(ctx):
    return Call(["sweep", *SMOKE[:2], "--grid", "imitation.alpha=0.5", "--quiet", "--out",
                 str(ctx.tmp / "no" / "s")], [ctx.tmp], here=True,
                after=lambda r: absent(ctx.tmp / "no"))


@case(2, r"cannot create report .*no/report: its folder .*no does not exist")
def case_analyze_into_a_missing_folder(ctx):
    return Call(["analyze", str(ctx.run), "--out", str(ctx.tmp / "no" / "report")],
                [ctx.run, ctx.tmp], here=True, after=lambda r: absent(ctx.tmp / "no"))


@case(1, r"line 1: error: cannot write .*no/wave\.npz: its folder .*no does not exist")
def case_talk_save_into_a_missing_folder(ctx):
    run = ctx.talk_run()
    return Call(["talk", str(run), "--script", ctx.script(f":save {ctx.tmp / 'no' / 'wave'}"),
                 "--no-log"], [run], after=lambda r: absent(ctx.tmp / "no"))


@case(0, r"^$")
def case_talk_save_under_a_tilde_goes_home(ctx):
    """`:save ~/x.npz` is the user's home, never a folder named ``~``."""
    run = ctx.talk_run()
    home = ctx.tmp / "home"
    home.mkdir()

    def after(r) -> None:
        assert (home / "x.npz").is_file(), r.stdout
        for where in (ctx.tmp, run, Path.cwd()):
            absent(where / "~")

    return Call(["talk", str(run), "--script", ctx.script(":save ~/x.npz"), "--no-log"], [run],
                env={"HOME": str(home)}, after=after)
