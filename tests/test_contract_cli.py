"""The CLI's contract for bad input (cli/main.py): every usage error exits with status 2 and
says what is wrong on stderr, without a traceback and before any work, and nothing that
exists is overwritten.

Two kinds of usage error: argparse's (an unknown subcommand or option, a missing or malformed
argument: its usage, then one ``grounding ...: error:`` line) and ours (a GroundingError: a
bad --set key or value, a non-finite number, an unknown preset, word or run folder, an
existing --out: exactly one line).  The cases run in this process through ``main`` (a
subprocess each would cost ~0.5 s); a few run as the installed command to hold the real exit
status.  Training is replaced by a tripwire, so a usage error that slipped through to the
work fails at once instead of running the paper for minutes.  The subcommands are read from
``grounding --help``, and every one of them must have cases here.
"""

from __future__ import annotations

import contextlib
import io
import re
import shutil
import sys
import warnings
from pathlib import Path

import pytest

from grounding.cli.main import SUBCOMMANDS, main
from grounding.experiment import engines


def _help_subcommands() -> list[str]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.suppress(SystemExit):
        main(["--help"])
    return re.findall(r"^    (\w+)(?:\s|$)", out.getvalue(), re.M)


COMMANDS = _help_subcommands()

# argparse's errors: (argv, what the error line says).  {RUN} is a real run folder.
PARSER_ERRORS = {
    "unknown-subcommand": (["bogus"], "invalid choice: 'bogus'"),
    "unknown-option": (["run", "--bogus"], "unrecognized arguments: --bogus"),
    "run-seed-not-int": (["run", "--seed", "x"], "--seed: invalid int value"),
    "run-replications-not-int": (["run", "--replications", "1.5"], "--replications: invalid"),
    "run-jobs-not-int": (["run", "--jobs", "x"], "--jobs: invalid int value"),
    "run-log-choice": (["run", "--log", "bogus"], "--log: invalid choice"),
    "run-set-no-value": (["run", "--set"], "--set: expected one argument"),
    "demo-no-word": (["demo"], "the following arguments are required: WORD"),
    "urdf-no-shape": (["urdf", "--wheel-collision"], "expected one argument"),
    "analyze-no-run": (["analyze"], "the following arguments are required: RUN"),
    "analyze-jobs-not-int": (["analyze", "{RUN}", "--jobs", "x"], "--jobs: invalid int"),
    "replay-no-run": (["replay"], "the following arguments are required: RUN"),
    "replay-replication-not-int": (["replay", "{RUN}", "--replication", "x"], "invalid int"),
    "replay-every-not-int": (["replay", "{RUN}", "--every", "x"], "--every: invalid int"),
    "export-nothing": (["export"], "the following arguments are required: RUN, --to"),
    "export-no-to": (["export", "{RUN}"], "the following arguments are required: --to"),
    "export-to-choice": (["export", "{RUN}", "--to", "ros1"], "--to: invalid choice"),
    "talk-no-run": (["talk"], "the following arguments are required: RUN"),
    "talk-stage-choice": (["talk", "{RUN}", "--stage", "BOGUS"], "--stage: invalid choice"),
    "talk-epochs-not-int": (["talk", "{RUN}", "--epochs", "x"], "--epochs: invalid int"),
    "sweep-no-out": (["sweep"], "the following arguments are required: --out"),
    "sweep-engine-choice": (["sweep", "--out", "s", "--engine", "bogus"], "invalid choice"),
    "sweep-seeds-not-int": (["sweep", "--out", "s", "--seeds", "x"], "--seeds: invalid int"),
}

# ours: one line ``grounding CMD: error: ...``.  {OLD} is an existing folder, {OLD.rrd} and
# {OLD.mcap} existing files, {NOTRUN} a folder that is not a run, {BAD.toml} a broken config.
USAGE_ERRORS = {
    "run-set-not-key-value": (["run", "--set", "nokey"], "must look like KEY=VALUE"),
    "run-set-unknown-key": (["run", "--set", "bogus=1"], "unknown config key bogus"),
    "run-set-unknown-nested-key": (["run", "--set", "curriculum.bogus=1"],
                                   "unknown config key curriculum.bogus"),
    "run-set-table-as-value": (["run", "--set", "curriculum=1"], "must be a table"),
    "run-set-int-from-text": (["run", "--set", "curriculum.bg_epochs=abc"], "must be an integer"),
    "run-set-int-from-float": (["run", "--set", "curriculum.bg_epochs=1.5"],
                               "must be an integer"),
    "run-set-int-from-nan": (["run", "--set", "curriculum.bg_epochs=nan"], "must be an integer"),
    "run-set-negative-epochs": (["run", "--set", "curriculum.bg_epochs=-1"],
                                "must be in [0, 65535]"),
    "run-set-nan": (["run", "--set", "curriculum.hg_learning_rate=nan"], "finite number"),
    "run-set-inf": (["run", "--set", "curriculum.hg_learning_rate=inf"], "finite number"),
    "run-set-minus-inf": (["run", "--set", "imitation.alpha=-inf"], "finite number"),
    "run-set-overflow": (["run", "--set", "imitation.alpha=1e999"], "finite number"),
    "run-set-out-of-range": (["run", "--set", "sim.deadband=1"], "must be in [0, 1)"),
    "run-set-bad-choice": (["run", "--set", "sim.motor=bogus"], "one of servo, torque"),
    "run-set-bad-bool": (["run", "--set", "run.report=maybe"], "must be true or false"),
    "run-set-unknown-lexicon": (["run", "--set", "lexicon=nope"], "unknown lexicon 'nope'"),
    "run-seed-negative": (["run", "--seed", "-1"], "seed must be in [0, 9223372036854775807]"),
    "run-no-replications": (["run", "--replications", "0"], "replications must be in (0, 32767]"),
    "run-jobs-negative": (["run", "--jobs", "-1"], "run.jobs must be in [0, 10000]"),
    "run-unknown-preset": (["run", "--preset", "nope"], "unknown preset 'nope'"),
    "run-missing-config": (["run", "--config", "missing.toml"], "cannot read config"),
    "run-broken-config": (["run", "--config", "{BAD.toml}"], "is not valid TOML"),
    "run-bad-live-view": (["run", "--rerun", "bogus"], "live view target 'bogus'"),
    "run-out-exists": (["run", "--preset", "smoke", "--out", "{OLD}"], "already exists"),
    "demo-unknown-word": (["demo", "NOTAWORD"], "unknown word NOTAWORD"),
    "demo-unknown-word-after-a-known-one": (["demo", "GRAB", "FLY"], "unknown word FLY"),
    "demo-missing-lexicon": (["demo", "GRAB", "--lexicon", "missing.toml"],
                             "cannot read lexicon"),
    "demo-missing-config": (["demo", "GRAB", "--config", "missing.toml"], "cannot read config"),
    "demo-set-nan": (["demo", "GRAB", "--set", "sim.time_step=nan"], "finite number"),
    "demo-set-unknown-key": (["demo", "GRAB", "--set", "bogus=1"], "unknown config key"),
    "urdf-bad-shape": (["urdf", "--wheel-collision", "bogus"], "one of sphere, cylinder"),
    "analyze-no-such-run": (["analyze", "missing"], "no such file or folder"),
    "analyze-not-a-run": (["analyze", "{NOTRUN}"], "is not a run folder"),
    "analyze-out-exists": (["analyze", "{RUN}", "--out", "{OLD}"], "already exists"),
    "analyze-no-jobs": (["analyze", "{RUN}", "--jobs", "0"], "--jobs must be >= 1"),
    "replay-no-such-run": (["replay", "missing"], "no such run folder or log file"),
    "replay-not-a-run": (["replay", "{NOTRUN}"], "no replication logs"),
    "replay-out-exists": (["replay", "{RUN}", "--out", "{OLD.rrd}"], "refusing to overwrite"),
    "replay-unknown-word": (["replay", "{RUN}", "--word", "FLY"], "no word 'FLY'"),
    "replay-unknown-stage": (["replay", "{RUN}", "--stage", "HG7"], "no stage 'HG7'"),
    "replay-no-such-epoch": (["replay", "{RUN}", "--epoch", "99"], "no epoch 99"),
    "replay-no-such-replication": (["replay", "{RUN}", "--replication", "3"],
                                   "has no replication 3"),
    "replay-every-zero": (["replay", "{RUN}", "--every", "0"], "every must be"),
    "export-no-such-run": (["export", "missing", "--to", "ros2"], "no such run folder"),
    "export-not-mcap": (["export", "{OLD.mcap}", "--to", "ros2"], "not an MCAP file"),
    "export-out-exists": (["export", "{RUN}", "--to", "ros2", "--out", "{OLD.mcap}"],
                          "refusing to overwrite"),
    "export-unknown-word": (["export", "{RUN}", "--to", "ros2", "--word", "FLY"],
                            "no word 'FLY'"),
    "talk-no-such-run": (["talk", "missing", "--no-log"], "no such run folder or checkpoint"),
    "talk-missing-script": (["talk", "{RUN}", "--no-log", "--script", "missing.txt"],
                            "cannot read script"),
    "talk-set-model-key": (["talk", "{RUN}", "--no-log", "--set", "bogus=1"],
                           "--set changes only talk.*"),
    "talk-set-bad-choice": (["talk", "{RUN}", "--no-log", "--set",
                             "talk.transfer_learns=bogus"], "one of all, word_input"),
    "talk-no-such-replication": (["talk", "{RUN}", "--no-log", "--replication", "5"],
                                 "no checkpoints of replication 5"),
    "talk-negative-epochs": (["talk", "{RUN}", "--no-log", "--epochs", "-1"],
                             "--epochs must be >= 0"),
    "talk-bad-live-view": (["talk", "{RUN}", "--no-log", "--rerun", "bogus"],
                           "live view target 'bogus'"),
    "sweep-out-not-a-sweep": (["sweep", "--out", "{OLD}", "--grid", "seed=1,2"],
                              "is not a sweep folder"),
    "sweep-no-grid": (["sweep", "--out", "s"], "needs at least one --grid"),
    "sweep-grid-not-key-values": (["sweep", "--out", "s", "--grid", "bogus"],
                                  "must look like KEY=V1,V2"),
    "sweep-grid-unknown-key": (["sweep", "--out", "s", "--grid", "curriculum.nope=1,2"],
                               "unknown config key"),
    "sweep-grid-bad-values": (["sweep", "--out", "s", "--grid", "curriculum.bg_epochs=a,b"],
                              "must be an integer"),
    "sweep-address-without-ray": (["sweep", "--out", "s", "--grid", "seed=1,2", "--address",
                                   "x"], "--address needs --engine ray"),
    "sweep-unknown-preset": (["sweep", "--out", "s", "--grid", "seed=1,2", "--preset", "nope"],
                             "unknown preset 'nope'"),
}


def _tripwire(*args, **kwargs):
    raise AssertionError("a usage error reached the work (training started)")


@pytest.fixture
def place(tmp_path, logged_run, monkeypatch):
    """A working folder with the things the cases name, and the work replaced by a tripwire
    (and warnings shown as main() shows them, put back afterwards)."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(warnings, "showwarning", warnings.showwarning)
    for name in ("run_local", "run_ray", "connect_ray"):
        monkeypatch.setattr(engines, name, _tripwire)
    old = tmp_path / "old"
    old.mkdir()
    (old / "mine.txt").write_text("keep")
    (tmp_path / "old.rrd").write_text("keep")
    (tmp_path / "old.mcap").write_text("keep")
    (tmp_path / "notrun").mkdir()
    (tmp_path / "bad.toml").write_text("this is = = not toml\n")
    names = {"{RUN}": str(logged_run), "{OLD}": str(old), "{OLD.rrd}": "old.rrd",
             "{OLD.mcap}": "old.mcap", "{NOTRUN}": "notrun", "{BAD.toml}": "bad.toml"}
    return tmp_path, names


def _state(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() if p.is_file() else b"<dir>"
            for p in sorted(folder.rglob("*"))}


def _call(argv: list[str], capsys) -> tuple[int, str, str]:
    try:
        code = main(argv)
    except SystemExit as e:  # argparse's exits
        code = e.code
    out = capsys.readouterr()
    return code, out.out, out.err


def _check(case: str, table: dict, place, logged_run, capsys) -> list[str]:
    folder, names = place
    argv, says = table[case]
    argv = [names.get(a, a) for a in argv]
    before, run_before = _state(folder), _state(logged_run)
    code, out, err = _call(argv, capsys)
    assert code == 2, (code, out, err)
    assert "Traceback" not in err + out
    assert says in err, err
    # nothing existing was changed, and nothing was made: not the --out, not the run
    assert _state(folder) == before
    assert _state(logged_run) == run_before
    return err.strip().splitlines()


@pytest.mark.parametrize("case", list(PARSER_ERRORS))
def test_a_malformed_command_line_is_exit_2_with_its_usage(case, place, logged_run, capsys):
    lines = _check(case, PARSER_ERRORS, place, logged_run, capsys)
    assert lines[0].startswith("usage: grounding")
    assert re.match(r"grounding( \w+)?: error: ", lines[-1]), lines[-1]
    assert sum("error:" in line for line in lines) == 1


@pytest.mark.parametrize("case", list(USAGE_ERRORS))
def test_a_usage_error_is_exit_2_and_one_line(case, place, logged_run, capsys):
    lines = _check(case, USAGE_ERRORS, place, logged_run, capsys)
    command = USAGE_ERRORS[case][0][0]
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"grounding {command}: error: "), lines


def test_every_subcommand_is_listed_and_has_usage_error_cases():
    """The subcommands `grounding --help` lists are main's, and each has cases above: a new
    subcommand without them fails here."""
    assert COMMANDS == list(SUBCOMMANDS)
    covered = {argv[0] for argv, _ in [*PARSER_ERRORS.values(), *USAGE_ERRORS.values()]}
    assert covered >= set(COMMANDS)
    ours = {argv[0] for argv, _ in USAGE_ERRORS.values()}
    assert ours == set(COMMANDS)


@pytest.mark.parametrize("command", COMMANDS)
def test_help_of_every_subcommand_exits_0(command, capsys):
    code, out, err = _call([command, "--help"], capsys)
    assert code == 0 and err == ""
    assert out.startswith(f"usage: grounding {command}")


def test_bare_grounding_is_exit_2_with_its_usage(capsys):
    code, out, err = _call([], capsys)
    assert code == 2
    assert out.startswith("usage: grounding")
    assert _help_subcommands() == COMMANDS and all(f"    {c} " in out for c in COMMANDS)


def test_a_failing_talk_script_line_is_exit_1_not_a_usage_error(place, logged_run, capsys):
    """An unknown word typed at the prompt is the conversation's error, not the command
    line's: the script goes on, and the command ends with status 1 (cli/talk.py), naming the
    line in one line on stderr."""
    folder, names = place
    (folder / "script.txt").write_text("FLY\n")
    code, out, err = _call(["talk", str(logged_run), "--no-log", "--script", "script.txt"],
                           capsys)
    assert code == 1
    assert err.strip().splitlines() == ["grounding talk: line 1: error: unknown word FLY"]
    assert "1 line failed (line 1)" in out


# ------------------------------------------------------------------ as the installed command
def _installed() -> str:
    script = shutil.which("grounding", path=str(Path(sys.executable).parent))
    if script is None:
        pytest.skip("the grounding console script is not installed beside this python")
    return script


@pytest.mark.parametrize("argv, status, stderr_lines", [
    ([], 2, 0),  # its usage, on stdout
    (["bogus"], 2, 2),  # argparse: usage and error lines
    (["urdf", "--wheel-collision", "bogus"], 2, 1),  # ours: one line
])
def test_the_installed_command_exits_with_the_status(argv, status, stderr_lines, tmp_path):
    import subprocess

    done = subprocess.run([_installed(), *argv], capture_output=True, text=True, timeout=60,
                          cwd=tmp_path)
    assert done.returncode == status
    assert "Traceback" not in done.stderr
    assert len(done.stderr.strip().splitlines()) == stderr_lines, done.stderr
    assert list(tmp_path.iterdir()) == []  # no runs/ folder made
