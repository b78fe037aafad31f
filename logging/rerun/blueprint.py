"""The replay's layout (a rerun blueprint), saved in every replay and sent to a live viewer."""

from __future__ import annotations

import rerun as rr
import rerun.blueprint as rrb
import rerun.blueprint.encodings as rrbe

from .scene import STEP_TIMELINE, TIME_TIMELINE, Scene


def blueprint(
    scene: Scene, *, timeline: str = TIME_TIMELINE, live: bool = False, active_tab: int = 0
) -> rrb.Blueprint:
    """3D scene on the left; plots (tabs: angles, commands, hidden) and events on the right,
    one plot per output and module of ``scene``."""

    def grid(kind: str, name: str) -> rrb.Grid:
        views = [
            rrb.TimeSeriesView(
                origin=f"/signals/{kind}/{n}",
                name=n.replace("_", " "),
                plot_legend=rrb.PlotLegend(visible=(i == 0)),
            )
            for i, n in enumerate(scene.plots)
        ]
        return rrb.Grid(*views, grid_columns=2, name=name)

    hidden = rrb.Grid(
        *[
            rrb.TimeSeriesView(origin=f"/signals/hidden/{n}", name=f"hidden: {n.replace('_', ' ')}")
            for n in scene.modules
        ],
        grid_columns=2,
        name="hidden units by module",
    )
    errors = rrb.TimeSeriesView(
        name="posture error (rad)",
        origin="/signals",
        contents=["/signals/posture_error", "/signals/trial_error"],
    )
    world = rrb.Spatial3DView(
        origin="/world",
        name="demonstrator (+y) and imitator (-y)",
        # in front of both robots (they face +x), the demonstrator on the right
        eye_controls=rrb.EyeControls3D(
            position=(8.5, -1.6, 4.2), look_target=(0.3, 0.0, 0.45), eye_up=(0, 0, 1)
        ),
        defaults=[
            rr.Boxes3D.from_fields(fill_mode="solid"),
            rr.Cylinders3D.from_fields(fill_mode="solid"),
        ],
    )
    right = rrb.Vertical(
        rrb.Tabs(
            grid("angle", "joint angles: demonstrator vs imitator"),
            grid("command", "output, target, error"),
            hidden,
            active_tab=active_tab,
        ),
        errors,
        rrb.TextLogView(
            origin="/events",
            name="events",
            columns=rrb.TextLogColumns(
                timeline_columns=[
                    rrbe.TimelineColumn(STEP_TIMELINE),
                    rrbe.TimelineColumn(TIME_TIMELINE, visible=False),
                ],
                text_log_columns=[
                    rrbe.TextLogColumn("LogLevel"),
                    rrbe.TextLogColumn("Body"),
                    rrbe.TextLogColumn("EntityPath", visible=False),
                ],
            ),
        ),
        row_shares=[3, 1.2, 1],
    )
    return rrb.Blueprint(
        rrb.Horizontal(world, right, column_shares=[1.1, 1]),
        rrb.TimePanel(
            timeline=timeline,
            play_state="following" if live else "playing",
            state="collapsed",
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
    )
