"""`grounding export`: a run in another tool's own format: an episode as ROS 2 MCAP (rerun,
Foxglove), or the steps and trials as parquet (DuckDB, pandas)."""

from __future__ import annotations

import argparse

from grounding.cli.args import add_selection
from grounding.core.errors import UsageError

EPILOG = """\
--to parquet writes RUN/parquet/steps.parquet and trials.parquet: every step and every trial
of every replication (or those --replication, --stage and --word keep), with the columns of
grounding.analysis.scan_run and scan_trials, for DuckDB, pandas or any parquet reader
(docs/ANALYSIS.md).

--to ros2 writes an MCAP file that follows ROS 2 conventions, so that rerun
(`rerun FILE.mcap`) and Foxglove (3D panel) pose and animate both robots as it is:
  /<robot>/robot_description   std_msgs/String, the log's URDF, links named <robot>/<link>
  /<robot>/object/robot_description   the robot's box, a one-link URDF
  /<robot>/joint_states        sensor_msgs/JointState, all 12 joints by URDF name
  /tf, /tf_static              tf2_msgs/TFMessage: every link, the bases and the boxes, in
                               frame 'world' (as robot_state_publisher would publish them)
  /step, /trial                the log's own messages for the chosen steps
<robot> is demonstrator or imitator.  Time starts at the episode's first step; latched
topics are offered transient local (offered_qos_profiles, as rosbag2 writes them).  Beside
it, FILE.rrd is the same as rerun imports it, with a layout: both robots in 3D (their visual
geometry) and each robot's joint states plotted.  The training log itself stays as it is:
this is derived from it.  Nothing existing is overwritten.

examples:
  grounding export runs/first --to parquet
  grounding export runs/first --to parquet --stage TEST --out test-steps
  grounding export runs/first --to ros2
  grounding export runs/first --to ros2 --stage HG1 --epoch last --word CARRY --out carry.mcap
"""


def add(parser: argparse.ArgumentParser) -> None:
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = EPILOG
    add_selection(parser, out_metavar="PATH", everything="parquet",
                  out_help="where to write, which must not exist (default: ros2: "
                           "ros2-<selection>.mcap beside the log; parquet: the folder "
                           "RUN/parquet)")
    parser.add_argument("--to", required=True, choices=("ros2", "parquet"),
                        help="ros2: one episode as a ROS 2 MCAP file for rerun and Foxglove; "
                             "parquet: steps and trials as parquet files")


def run(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    start = time.perf_counter()
    if args.to == "parquet":
        return _parquet(args, start)
    from grounding.logging.ros2.export import write_ros2

    written = write_ros2(Path(args.run), args.out,
                         replication=0 if args.replication is None else args.replication,
                         stage=args.stage, epoch=args.epoch, word=args.word, every=args.every)
    size = written.stat().st_size / 1e6
    print(f"wrote {written} ({size:.1f} MB, {time.perf_counter() - start:.1f} s) for ROS 2 "
          f"tools and Foxglove, and {written.with_suffix('.rrd')}: open it with rerun "
          f"{written.with_suffix('.rrd')} (the same, laid out, time from the episode's start)")
    return 0


def _parquet(args: argparse.Namespace, start: float) -> int:
    import time

    from grounding.analysis.export import export_parquet

    if args.epoch is not None or args.every != 1:
        raise UsageError("--epoch and --every are for --to ros2; a parquet export keeps every "
                         "epoch and step of what it selects (filter them in your query)")
    stages = None if args.stage in (None, "all") else [args.stage.upper()]
    out = export_parquet(args.run, args.out,
                         replications=None if args.replication is None else [args.replication],
                         stages=stages, words=[args.word.upper()] if args.word else None)
    size = sum(p.stat().st_size for p in out.iterdir()) / 1e6
    print(f"wrote {out}/ (steps.parquet and trials.parquet, {size:.1f} MB, "
          f"{time.perf_counter() - start:.1f} s); e.g. duckdb -c \"SELECT count(*) FROM "
          f"'{out}/steps.parquet'\"")
    return 0
