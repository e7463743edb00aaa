"""Viewer layouts stored in the recordings: 3D scene | signals | AR HUD, time panel on sim time."""

from __future__ import annotations

import rerun.blueprint as rrb

from cobot_drill.recording import hud

#: Timeline of every recording: simulated time since the start of the trial (after settling).
TIMELINE = "sim_time"

#: Signal plots: view name → entity sub-path under ``/plots``.
PLOT_VIEWS: tuple[tuple[str, str], ...] = (
    ("forces [N]", "force"),
    ("velocity [m/s]", "velocity"),
    ("depth [m]", "depth"),
    ("distance to workpiece [m]", "distance"),
    ("human effort E_h [J]", "effort"),
    ("phase", "phase"),
    ("joints: reference vs measured [rad]", "joints"),
)


def trial_blueprint() -> rrb.Blueprint:
    """3D world (left) | signal plots (middle) | HUD over the event log (right)."""
    plots = rrb.Vertical(
        *(rrb.TimeSeriesView(origin=f"/plots/{sub}", name=name) for name, sub in PLOT_VIEWS)
    )
    right = rrb.Vertical(
        rrb.Spatial2DView(
            origin="/hud",
            name="AR display",
            visual_bounds=rrb.VisualBounds2D(
                x_range=[0.0, hud.HUD_WIDTH], y_range=[0.0, hud.HUD_HEIGHT]
            ),
            background=[20, 20, 25],
        ),
        rrb.TextLogView(origin="/events", name="events"),
        row_shares=[2, 1],
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="/world", name="scene"),
            plots,
            right,
            column_shares=[2, 1.5, 1],
        ),
        rrb.TimePanel(timeline=TIMELINE),
        collapse_panels=True,
    )


def sweep_blueprint() -> rrb.Blueprint:
    """One time-series view per joint of a sweep recording, time on sim time."""
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.TimeSeriesView(origin="/sweep", name="reference vs response [rad]"),
            rrb.TextLogView(origin="/events", name="experiments"),
            row_shares=[4, 1],
        ),
        rrb.TimePanel(timeline=TIMELINE),
    )
