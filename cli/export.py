"""`grounding export`: an episode of a run in another tool's own format (today: ROS 2 MCAP)."""

from __future__ import annotations

import argparse

from grounding.cli.args import add_selection, say_written

EPILOG = """\
--to ros2 writes an MCAP file that follows ROS 2 conventions, so that rerun
(`rerun FILE.mcap`) and Foxglove (3D panel) pose and animate both robots as it is:
  /<robot>/robot_description   std_msgs/String, the log's URDF, links named <robot>/<link>
  /<robot>/object/robot_description   the robot's box, a one-link URDF
  /<robot>/joint_states        sensor_msgs/JointState, all 12 joints by URDF name
  /tf, /tf_static              tf2_msgs/TFMessage: every link, the bases and the boxes, in
                               frame 'world' (as robot_state_publisher would publish them)
  /step, /trial                the log's own messages for the chosen steps
<robot> is demonstrator or imitator.  The training log itself stays as it is: this is
derived from it.  Nothing existing is overwritten.

examples:
  grounding export runs/first --to ros2
  grounding export runs/first --to ros2 --stage HG1 --epoch last --word CARRY --out carry.mcap
"""


def add(parser: argparse.ArgumentParser) -> None:
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = EPILOG
    add_selection(parser, out_metavar="FILE.mcap",
                  out_help="where to write (default: ros2-<selection>.mcap beside the log); "
                           "must not exist")
    parser.add_argument("--to", required=True, choices=("ros2",),
                        help="the format: ros2 (the only one so far)")


def run(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    from grounding.logging.ros2.export import write_ros2

    start = time.perf_counter()
    written = write_ros2(Path(args.run), args.out, replication=args.replication,
                         stage=args.stage, epoch=args.epoch, word=args.word, every=args.every)
    say_written(written, time.perf_counter() - start, " (or in Foxglove)")
    return 0
