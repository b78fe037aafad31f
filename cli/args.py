"""The arguments several subcommands share, declared once: where the config comes from
(``--config``, ``--preset``, ``--set``, ``--seed``), how a run is carried out (``--jobs``,
``--log``, ``--rerun``: the config's ``[run]`` table), and which episode of a run a view of it
shows (``replay`` and ``export``).  A flag given on the command line wins over ``--set``, which
wins over the config file."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from grounding.core.names import LOG_LEVELS


def add_config(parser: argparse.ArgumentParser, *, preset: bool = True,
               seed: bool = True) -> None:
    parser.add_argument("--config", metavar="FILE",
                        help="experiment config TOML (default: configs/paper.toml, the paper)")
    if preset:
        parser.add_argument("--preset", metavar="NAME",
                            help="a built-in preset applied before --config (e.g. smoke)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override one config value, e.g. curriculum.transfer=sequential "
                             "or sim.motor=torque (repeatable)")
    if seed:
        parser.add_argument("--seed", type=int, metavar="S",
                            help="run seed; replication i uses a seed derived from (S, i)")


def add_run(parser: argparse.ArgumentParser, *, live: bool = True) -> None:
    parser.add_argument("--jobs", type=int, metavar="J",
                        help="processes to run replications on (run.jobs; default: all cores)")
    parser.add_argument("--log", choices=LOG_LEVELS,
                        help="what goes to MCAP (run.log): every step (default), trials only, "
                             "nothing")
    if live:
        parser.add_argument("--rerun", metavar="MODE",
                            help="live view while training (run.live): spawn, connect[=URL] or "
                                 "save=FILE")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def add_selection(parser: argparse.ArgumentParser, *, out_metavar: str, out_help: str,
                  everything: str = "") -> None:
    """RUN and the episode choice of ``grounding replay`` and ``grounding export``, which
    logging/select.py carries out.  ``everything`` names a mode in which no choice means the
    whole run (``export --to parquet``): --replication is then None unless given."""
    also = f"; {everything}: all" if everything else ""
    parser.add_argument("run", metavar="RUN",
                        help="a run folder (with manifest.json) or one replication's .mcap log")
    parser.add_argument("--replication", type=int, default=None if everything else 0,
                        metavar="I", help=f"which replication of the run (default 0{also})")
    parser.add_argument("--stage", metavar="S",
                        help=f"BG, HG1, HG2, TEST or all (default TEST{also})")
    parser.add_argument("--epoch", metavar="E",
                        help="an epoch of the stage, or 'last' (default: all of its epochs)")
    parser.add_argument("--word", metavar="W", help="only the trials of this word, e.g. GRAB")
    parser.add_argument("--every", type=int, default=1, metavar="K",
                        help="keep one step in K (default 1: every step)")
    parser.add_argument("--out", metavar=out_metavar, help=out_help)


def say_written(path, seconds: float, also: str = "") -> float:
    """Print what a view command wrote and how to open it; returns its size in MB."""
    size = path.stat().st_size / 1e6
    print(f"wrote {path} ({size:.1f} MB, {seconds:.1f} s); open it with: rerun {path}{also}")
    return size


NO_VERIFY_HELP = ("do not check the logs' CRCs (the data section, which covers the metadata "
                  "and every chunk, the summary, and the chunks of an unfinished log): read a "
                  "damaged log as far as it parses")


def add_verify(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--no-verify", action="store_true", help=NO_VERIFY_HELP)


def verify(args: argparse.Namespace, command: str) -> bool:
    """Whether to check the logs' CRCs; says on stderr what --no-verify skips."""
    if getattr(args, "no_verify", False):
        print(f"grounding {command}: --no-verify: the logs' CRCs are not checked (data "
              "section, metadata, summary, chunks)", file=sys.stderr)
        return False
    return True


def overrides(args: argparse.Namespace, **more: Any) -> dict[str, Any]:
    """One nested override table from ``--set`` and the flags that name config values
    (``more``: further ``key=value`` of the subcommand's own, ``None`` meaning not given)."""
    from grounding.core.config import deep_update, nested, parse_overrides

    out = parse_overrides(getattr(args, "set", []))
    flags = {"seed": getattr(args, "seed", None), "run.jobs": getattr(args, "jobs", None),
             "run.log": getattr(args, "log", None), "run.live": getattr(args, "rerun", None),
             **more}
    for key, value in flags.items():
        if value is not None:
            deep_update(out, nested(key, value))
    return out


def load(args: argparse.Namespace, **more: Any):
    """The config the arguments ask for: defaults, preset, file, then ``--set`` and flags."""
    from grounding.config.experiment import load_config

    return load_config(args.config, getattr(args, "preset", None), overrides(args, **more))
