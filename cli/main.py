"""The `grounding` command: argument parsing and calls into the parts, nothing more.

Each subcommand lives in its own module with ``add(subparsers)`` and ``run(args)``; modules are
imported only when their subcommand runs, so ``grounding --help`` stays instant.

Bad input, and anything else a user can act on, is a GroundingError: one line on stderr and
exit status 2.  Running out of file descriptors is one too (``ulimit -n``).  Any other
exception is a bug, and shows as one (a traceback).  Ctrl-C ends in exit status 130, SIGTERM
(grounding.core.signals) in 143, each after the command's orderly stop and one line.
"""

from __future__ import annotations

import argparse
import atexit
import errno
import importlib
import os
import sys
import threading
import warnings

from grounding.core import signals
from grounding.core.errors import GroundingError

SUBCOMMANDS = {
    "run": "run a logged experiment (the paper's curriculum) and write its report and replay",
    "demo": "let the demonstrator perform words and print what moved",
    "urdf": "print the robot's URDF (generated from the paper's body sizes)",
    "analyze": "write the report (figures, tables, report.md/html) of a run folder",
    "replay": "write a rerun .rrd replay of an episode of a run",
    "export": "write an episode of a run as ROS 2 MCAP (/tf, joint states, URDFs) for "
              "rerun and Foxglove",
    "talk": "talk to a trained robot: commands make it act, descriptions teach new words",
    "sweep": "run a grid of configurations x seeds (local pool or Ray) and tabulate them",
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="grounding",
        description="Cangelosi & Riga (2006): robots that learn action names by imitation and "
                    "new words by grounding transfer, in pybullet, logged to MCAP.",
    )
    parser.add_argument("--version", action=_Version, nargs=0,
                        help="the version, and the commit when run from a git checkout")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, help_ in SUBCOMMANDS.items():
        module = importlib.import_module(f"grounding.cli.{name}")
        module.add(sub.add_parser(name, help=help_, description=help_))
    return parser


class _Version(argparse.Action):
    """``--version``: asks git only when given (argparse's own would at every parse)."""

    def __call__(self, parser, namespace, values, option_string=None):
        from grounding.core.provenance import version_line

        print(version_line())
        parser.exit()


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    module = importlib.import_module(f"grounding.cli.{args.command}")
    _warnings_as_lines(args.command)
    signals.on_sigterm()
    try:
        _check_descriptors()
        code = int(module.run(args) or 0)
    except KeyboardInterrupt:
        if signals.terminated():
            return _terminated(args.command)
        print("grounding: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader went away (`grounding demo ... | head`): not an error of ours; point
        # stdout at nothing so that the exit's flush does not raise again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except GroundingError as e:
        print(f"grounding {args.command}: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # after BrokenPipeError, an OSError too
        if e.errno not in (errno.EMFILE, errno.ENFILE):
            raise
        print(f"grounding {args.command}: error: too many open files ({e.strerror}; "
              f"{e.filename or 'no file name'}): raise the limit (ulimit -n, now "
              f"{_descriptor_limit()})", file=sys.stderr)
        return 2
    if signals.terminated():  # the command stopped in order, as after a Ctrl-C
        return _terminated(args.command)
    return code


def _terminated(command: str) -> int:
    print(f"grounding {command}: terminated (SIGTERM): stopped as Ctrl-C stops, every log "
          f"closed; exit status {signals.EXIT_SIGTERM}", file=sys.stderr)
    return signals.EXIT_SIGTERM


# Below this many file descriptors rerun's import aborts the process (a Rust panic, no Python
# error to catch), so the command is refused before any work; above it, running out is one line
MIN_DESCRIPTORS = 16


def _check_descriptors() -> None:
    import resource

    soft, _ = resource.getrlimit(resource.RLIMIT_NOFILE)
    if soft != resource.RLIM_INFINITY and soft < MIN_DESCRIPTORS:
        raise GroundingError(f"too few open files allowed (ulimit -n is {soft}): grounding "
                             f"needs at least {MIN_DESCRIPTORS}; raise the limit")


def _descriptor_limit() -> str:
    import resource

    soft, _ = resource.getrlimit(resource.RLIMIT_NOFILE)
    return "unlimited" if soft == resource.RLIM_INFINITY else str(soft)


def _warnings_as_lines(command: str) -> None:
    """A warning (an unfinished log, a live view switched off) is one line, like an error."""
    def show(message, category, filename, lineno, file=None, line=None):
        print(f"grounding {command}: warning: {message}", file=file or sys.stderr)

    warnings.showwarning = show


def entry() -> None:
    """The console script: ``main``, then an exit without the interpreter's teardown.  By
    then every output is closed and renamed into place, and the teardown (freeing each of
    the thousand modules polars, matplotlib and numba bring, and the memory a read held) costs
    about half a second, a tenth of a report's time.  The exit handlers still run (rerun's
    and multiprocessing's among them); with any thread still alive, or a stream that cannot
    be flushed, the exit is the interpreter's own."""
    code = main()
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except OSError:
        sys.exit(code)
    atexit._run_exitfuncs()
    if threading.active_count() == 1:
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":
    entry()
