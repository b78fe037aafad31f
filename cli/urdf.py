"""`grounding urdf`: the robot model every log carries, for other tools."""

from __future__ import annotations

import argparse
import sys


def add(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--wheel-collision", metavar="SHAPE",
                        help="wheel contact shape, sphere or cylinder (sim.wheel_collision; "
                             "default: the config's, sphere; see README 'Choices')")


def run(args: argparse.Namespace) -> int:
    from grounding.config.experiment import load_config
    from grounding.learner.replication import robot_description

    sim = {} if args.wheel_collision is None else {"wheel_collision": args.wheel_collision}
    sys.stdout.write(robot_description(load_config(overrides={"sim": sim})))
    return 0
