"""The `grounding` command: argument parsing and calls into the parts, nothing more.

Each subcommand lives in its own module with ``add(subparsers)`` and ``run(args)``; modules are
imported only when their subcommand runs, so ``grounding --help`` stays instant.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

SUBCOMMANDS = {
    "run": "run a logged experiment (the paper's curriculum) and write its report and replay",
    "demo": "let the demonstrator perform words and print what moved",
    "urdf": "print the robot's URDF (generated from the paper's body sizes)",
    "analyze": "write the report (figures, tables, report.md/html) of a run folder",
    "replay": "write a rerun .rrd replay of an episode of a run",
    "talk": "talk to a trained robot: commands make it act, descriptions teach new words",
    "sweep": "run a grid of configurations x seeds (local pool or Ray) and tabulate them",
}


class UserError(Exception):
    """Raised by a subcommand for bad input: printed as one line, exit status 2."""


def _user_errors() -> tuple[type[BaseException], ...]:
    """Every part's own 'bad input' exception: shown as one line, never a traceback."""
    errors: list[type[BaseException]] = [UserError]
    for module, names in (
        ("grounding.learner.lexicon", ["LexiconError"]),
        ("grounding.learner.config", ["ConfigError"]),
        ("grounding.learner.errors", ["TrainingError"]),
        ("grounding.experiment.runner", ["RunFolderError"]),
        ("grounding.learner.checkpoint", ["CheckpointError"]),
        ("grounding.talk.operator", ["OperatorError"]),
        ("grounding.sim.motor", ["MotorCommandError"]),
        ("grounding.sim.world", ["DisplayError"]),
        ("grounding.sim.demonstrator", ["UnknownWordError"]),
        ("grounding.logging.errors", ["LogError"]),
        ("grounding.analysis.errors", ["AnalysisError"]),
    ):
        try:
            mod = importlib.import_module(module)
        except ImportError:
            continue
        errors += [getattr(mod, n) for n in names if hasattr(mod, n)]
    return tuple(errors)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="grounding",
        description="Cangelosi & Riga (2006): robots that learn action names by imitation and "
                    "new words by grounding transfer, in pybullet, logged to MCAP.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, help_ in SUBCOMMANDS.items():
        try:
            module = importlib.import_module(f"grounding.cli.{name}")
        except ModuleNotFoundError as e:
            if e.name == f"grounding.cli.{name}":
                continue  # not built yet
            raise
        module.add(sub.add_parser(name, help=help_, description=help_))
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    module = importlib.import_module(f"grounding.cli.{args.command}")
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
    except _user_errors() as e:
        print(f"grounding {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    # Run the importable module's main, so that its UserError is the one subcommands raise
    # (under `python -m`, this file is __main__, a second copy of the module).
    from grounding.cli.main import main as _main

    sys.exit(_main())
