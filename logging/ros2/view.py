"""The export as rerun opens it ready to read: a ``.rrd`` beside the ``.mcap``.

rerun opens the MCAP as it is (``rerun FILE.mcap``), but an MCAP carries no rerun layout, and
rerun's importer puts its log times on timestamp timelines, which the viewer shows as dates
(the export's time, which starts at the episode, reads as January 1st 1970).  So ``write_view``
has rerun's own importer (``rerun.chunk.McapReader``, the code behind ``rerun FILE.mcap``) read
the export onto duration timelines, seconds from the episode's first step, and saves that with
a blueprint: the 3D view of both robots and their boxes, with the URDFs' visual geometry (the
collision shapes, which the importer draws over them, left out), and each robot's joint
states plotted.  The MCAP stays the file for ROS tools and Foxglove.
"""

from __future__ import annotations

import uuid
from pathlib import Path

import rerun.blueprint as rrb
from rerun.chunk import McapReader

from grounding.logging.rerun.rrdfile import RrdFile

APPLICATION_ID = "grounding-ros2-export"
TIMELINE = "message_log_time"  # rerun's importer's: each message's log time
ROLES_PLOTTED = ("demonstrator", "imitator")


def blueprint() -> rrb.Blueprint:
    """The 3D scene on the left (visual geometry only), the joint states on the right."""
    scene = rrb.Spatial3DView(
        origin="/",
        name="demonstrator (+y) and imitator (-y)",
        contents=["+ /**", "- /**/collision_geometries/**", "- /**/robot_description",
                  "- /**/joint_states/**", "- /step/**", "- /trial/**", "- /__mcap*/**"],
        eye_controls=rrb.EyeControls3D(position=(8.5, -1.6, 4.2), look_target=(0.3, 0.0, 0.45),
                                       eye_up=(0, 0, 1)),
    )
    plots = rrb.Vertical(*[
        rrb.TimeSeriesView(origin=f"/{role}/joint_states/position",
                           name=f"{role}: joint positions (rad; hover a line for its joint)",
                           plot_legend=rrb.PlotLegend(visible=False))
        for role in ROLES_PLOTTED
    ])
    return rrb.Blueprint(
        rrb.Horizontal(scene, plots, column_shares=[1.3, 1]),
        rrb.TimePanel(timeline=TIMELINE, state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
    )


def view_path(mcap: Path) -> Path:
    return mcap.with_suffix(".rrd")


def write_view(mcap: Path, out: Path) -> Path:
    """``out``, the rerun file of the export ``mcap``; never over an existing file
    (LogWriteError)."""
    with RrdFile(out, APPLICATION_ID, uuid.uuid4()) as file:
        file.send_blueprint(blueprint())
        file.rec.send_chunks(McapReader(mcap, timeline_type="duration_ns").stream())
        return file.finish()
