"""`grounding urdf`: the robot model every log carries, for other tools."""

from __future__ import annotations

import argparse
import sys


def add(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--wheel-collision", choices=("sphere", "cylinder"), default="sphere",
                        help="wheel contact shape (default: sphere, see README 'Choices')")


def run(args: argparse.Namespace) -> int:
    from grounding.sim.urdf import UrdfOptions, robot_urdf

    sys.stdout.write(robot_urdf(options=UrdfOptions(wheel_collision=args.wheel_collision)))
    return 0
