"""`grounding talk`: the operator's keyboard (section 2.3.2) on a trained run.

The terminal side only: arguments, the prompt (line editing, history and word completion from
the standard library's readline), a progress bar while a word is taught, Ctrl-C, and scripts.
What a line means is talk/conversation.py; what the robot does is talk/operator.py.
"""

from __future__ import annotations

import argparse
import signal
import sys
import traceback
from pathlib import Path

from grounding.core import inputs
from grounding.core.errors import UsageError
from grounding.core.names import STAGES
from grounding.core.signals import Terminated

HISTORY_LENGTH = 1000
PROMPT = "talk> "


def add(parser: argparse.ArgumentParser) -> None:
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = """\
examples:
  grounding talk runs/first                 talk to replication 0 at its last stage
  grounding talk runs/first --stage BG      ... as it was after basic grounding
  grounding talk runs/first --script lesson.txt --epochs 20
  grounding talk wave.npz                   go on from a checkpoint written by :save
  grounding talk runs/first --rerun spawn   watch it in the rerun viewer as it acts

At the prompt: a word (GRAB) is a command, "WAVE is ARMS_UP and MOVE_BACKWARD" teaches a new
word; :words, :test, :teach, :save PATH, :help, :quit.  Every session is logged to the run
folder as talk-NNN.mcap (a new file whenever a word is added), which `grounding analyze` and
`grounding replay` read like a training log."""
    parser.add_argument("run", metavar="RUN",
                        help="a run folder (from `grounding run`) or a checkpoint .npz")
    parser.add_argument("--replication", type=int, default=0, metavar="I",
                        help="which replication's imitator to talk to (default: 0)")
    parser.add_argument("--stage", metavar="S", type=str.upper,
                        choices=STAGES,
                        help="the checkpoint of stage S: BG, HG1, HG2 or TEST "
                             "(default: the last stage the replication reached)")
    parser.add_argument("--script", metavar="FILE",
                        help="run the lines of FILE ('-': standard input) without a prompt, "
                             "echoing each line and its answer; blank lines and lines "
                             "starting with # are skipped; exit status 1 if any line failed")
    parser.add_argument("--epochs", type=int, metavar="N",
                        help="teaching epochs per description (default: the config's "
                             "hg1_epochs for a first-order word, hg2_epochs for higher)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a value of the config's [talk] table for this session, e.g. "
                             "talk.transfer_learns=all (the paper's rule: every weight "
                             "learns, with rehearsal); the rest is the trained run's")
    parser.add_argument("--no-log", action="store_true",
                        help="write no talk-NNN.mcap log")
    parser.add_argument("--rerun", metavar="MODE",
                        help="live view of the session in rerun: spawn, connect[=URL] or "
                             "save=FILE.rrd")


def run(args: argparse.Namespace) -> int:
    from grounding.talk.conversation import Conversation
    from grounding.talk.operator import Operator

    if args.epochs is not None and args.epochs < 0:
        raise UsageError("--epochs must be >= 0")
    if args.replication < 0:
        raise UsageError("--replication must be >= 0")
    script = _read_script(args.script) if args.script else None
    operator = Operator.open(args.run, args.replication, args.stage, epochs=args.epochs,
                             log=not args.no_log, live=args.rerun,
                             talk=_talk_settings(args.set))
    interrupted: list[str] = []  # the words whose teaching a Ctrl-C stopped
    with operator:
        for note in operator.warnings:
            print(f"grounding talk: warning: {note}", file=sys.stderr, flush=True)
        conversation = Conversation(operator, teacher=lambda w: _teacher(w, interrupted))
        print(_banner(operator), flush=True)
        if script is not None:
            return _run_script(conversation, script, interrupted)
        return _interactive(conversation, operator)


def _talk_settings(items: list[str]) -> dict | None:
    """``--set talk.KEY=VALUE`` as the [talk] table's overrides (checked by the operator)."""
    from grounding.core.config import parse_overrides

    table = parse_overrides(items)
    other = sorted(set(table) - {"talk"})
    if other:
        raise UsageError(f"--set changes only talk.* at the prompt, not {other[0]}: the model "
                         "is the trained run's (change it with grounding run --set)")
    return table.get("talk")


# ---------------------------------------------------------------------- modes
def _read_script(name: str) -> list[str]:
    """The script's lines: a regular file, or standard input for ``-``, read alike (UTF-8
    text without control characters, of at most inputs.TEXT_LIMIT bytes)."""
    from grounding.core import inputs

    try:
        if name == "-":
            return inputs.read_stream(sys.stdin.buffer, "(standard input)", "script",
                                      plain=True).splitlines()
        return inputs.read_text(name, "script", plain=True).splitlines()
    except inputs.InputError as e:
        raise UsageError(str(e)) from None


def _run_script(conversation, lines: list[str], interrupted: list[str]) -> int:
    """The lines of a script; a Ctrl-C stops it (while teaching: after the current trial,
    keeping what was learned) with exit status 130, as an interrupted command does."""
    failed = []
    for number, line in enumerate(lines, 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        print(f"{PROMPT}{line}", flush=True)
        reply = conversation.handle(line)
        print(reply.text, flush=True)
        if not reply.ok:
            failed.append(number)
            print(f"grounding talk: line {number}: {reply.text.splitlines()[0]}",
                  file=sys.stderr, flush=True)
        if interrupted:
            print(f"grounding talk: interrupted while teaching {interrupted[0]} (line {number}): "
                  "it stopped after its current trial, and the rest of the script was not run",
                  file=sys.stderr, flush=True)
            return 130
        if conversation.done:
            break
    if failed:
        print(f"{len(failed)} line{'s' if len(failed) > 1 else ''} failed (line "
              f"{', '.join(map(str, failed))})", flush=True)
        return 1
    return 0


def _interactive(conversation, operator) -> int:
    history = _setup_readline(operator)
    try:
        while not conversation.done:
            try:
                line = input(PROMPT)
            except EOFError:
                print()
                break
            except Terminated:  # SIGTERM ends the session (its log is closed on the way out)
                raise
            except KeyboardInterrupt:
                print("\n(Ctrl-C: type :quit or Ctrl-D to leave)")
                continue
            try:
                reply = conversation.handle(line)
            except Terminated:
                raise
            except KeyboardInterrupt:
                print("\ninterrupted; what was learned so far is kept")
                continue
            except Exception as e:  # a bug: shown as one, but it must not take the learning
                traceback.print_exc()
                print(f"internal error: {type(e).__name__}: {e}; the session goes on "
                      "(:save PATH keeps what was learned)", flush=True)
                continue
            print(reply.text, flush=True)
    finally:
        _save_history(history)
    return 0


def _banner(op) -> str:
    log = (f"logging to {op.log_paths[0]}" if op.log_paths else "not logging")
    if op.log is not None and op.log.live_target:
        log += f", live view: {op.log.live_target}"
    cp = op.checkpoint
    return (f"talking to replication {cp.replication} at stage {cp.stage} ({op.source}): "
            f"{len(op.lexicon.words)} words, {op.free_units} free input units; {log}.\n"
            "Type a word, a description (NEW is WORD and WORD, or NEW is WORD then WORD) "
            "or :help.")


# ---------------------------------------------------------------------- readline
def _setup_readline(operator) -> Path | None:
    """Line editing, history in the run folder and Tab completion of words and :commands."""
    try:
        import readline
    except ImportError:  # not every Python has it; input() still works
        return None
    from grounding.core.runfolder import RunFolder
    from grounding.talk.conversation import META_COMMANDS

    def complete(text: str, state: int):
        fillers = list(operator.lexicon.filler_words)
        pool = list(META_COMMANDS) + list(operator.lexicon.words) + fillers
        matches = sorted(w for w in pool if w.upper().startswith(text.upper()))
        if text.islower():
            matches = [m if m.startswith(":") or m in fillers else m.lower() for m in matches]
        return matches[state] if state < len(matches) else None

    readline.set_completer(complete)
    readline.set_completer_delims(" \t[]")
    if "libedit" in (readline.__doc__ or ""):
        readline.parse_and_bind("bind ^I rl_complete")
    else:
        readline.parse_and_bind("tab: complete")
    readline.set_history_length(HISTORY_LENGTH)
    history = RunFolder.of_checkpoint(Path(operator.source)).talk_history
    try:
        if inputs.is_regular(history) and not history.is_symlink():
            readline.read_history_file(history)
    except OSError:
        pass
    return history


def _save_history(history: Path | None) -> None:
    """The history, written as every file is (grounding.core.files: never through a planted
    link); readline writes it to a private temporary folder first."""
    if history is None:
        return
    import readline
    import tempfile

    from grounding.core import files

    try:
        with tempfile.TemporaryDirectory(prefix="grounding-history-") as tmp:
            readline.write_history_file(Path(tmp) / "history")
            data = (Path(tmp) / "history").read_bytes()
        files.write_bytes(history, data, replace=True)
    except (OSError, files.WriteError):
        pass  # a read-only run folder keeps no history; the session itself worked


# ---------------------------------------------------------------------- teaching
def _teacher(word: str, interrupted: list[str]):
    """Progress bar and Ctrl-C for one teaching: the first Ctrl-C stops after the current
    trial (the word keeps what it learned; :teach goes on; ``interrupted`` gets the word), a
    second one interrupts."""
    from tqdm import tqdm

    state = {"bar": None, "stop": False}
    previous = signal.getsignal(signal.SIGINT)

    def on_sigint(signum, frame):
        if state["stop"]:
            signal.signal(signal.SIGINT, previous)
            raise KeyboardInterrupt
        state["stop"] = True
        interrupted.append(word)
        if state["bar"] is not None:
            state["bar"].write("stopping after the current trial (Ctrl-C again to interrupt)")

    def progress(done: int, total: int) -> None:
        if state["bar"] is None:
            state["bar"] = tqdm(total=total, desc=f"teaching {word}", unit="epoch",
                                file=sys.stderr, leave=False, dynamic_ncols=True,
                                disable=None)
        state["bar"].n = done
        state["bar"].refresh()

    def should_stop() -> bool:
        return state["stop"]

    def finish() -> None:
        if state["bar"] is not None:
            state["bar"].close()
        signal.signal(signal.SIGINT, previous)

    try:
        signal.signal(signal.SIGINT, on_sigint)
    except ValueError:  # not the main thread (an embedding program): no Ctrl-C handling
        pass
    return progress, should_stop, finish
