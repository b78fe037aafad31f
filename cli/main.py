"""The `grounding` command: argument parsing and calls into the parts, nothing more.

Each subcommand lives in its own module with ``add(subparsers)`` and ``run(args)``; modules are
imported only when their subcommand runs, so ``grounding --help`` stays instant.

Bad input, and anything else a user can act on, is a GroundingError: one line on stderr and
exit status 2.  Any other exception is a bug, and shows as one (a traceback).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import warnings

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
    try:
        return int(module.run(args) or 0)
    except KeyboardInterrupt:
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


def _warnings_as_lines(command: str) -> None:
    """A warning (an unfinished log, a live view switched off) is one line, like an error."""
    def show(message, category, filename, lineno, file=None, line=None):
        print(f"grounding {command}: warning: {message}", file=file or sys.stderr)

    warnings.showwarning = show


if __name__ == "__main__":
    sys.exit(main())
