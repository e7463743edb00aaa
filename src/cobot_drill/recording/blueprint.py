"""Viewer layouts stored in the recordings, sized for a 1600 × 1000 window (docs/recording.md)."""

from __future__ import annotations

import dataclasses

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from cobot_drill import constants as C
from cobot_drill.recording import hud
from cobot_drill.recording.scene import TIMELINE

#: Plots, grouped by tab: (tab name, ((view name, entity sub-path under /plots), ...)).
PLOT_TABS: tuple[tuple[str, tuple[tuple[str, str], ...]], ...] = (
    (
        "forces · velocity",
        (("forces [N]", "force"), ("velocity along the drilling axis [mm/s]", "velocity")),
    ),
    (
        "depth · distance",
        (("depth [mm]", "depth"), ("distance of the bit tip to the board [mm]", "distance")),
    ),
    ("effort", (("human effort E_h [J]", "effort"),)),
)
#: The hand-guiding task's tab: across the drilling direction d (task axes 1, 2).
GUIDE_TAB = ("across d", (("F_h across the drilling axis [N]", "lateral_force"),
                          ("the tip off the hole's axis [mm]", "lateral_offset")))  # fmt: skip
#: Joint plots: one view per joint (q solid, q_ref lighter) and the tracking errors.
JOINT_ERROR_VIEW = ("tracking error q − q_ref [mrad]", "joint_error")

#: Width of the left column (3D scene, close-up, AR display) against the right one (plots).
LEFT_SHARE = 1.12
#: Height of the bottom-left row (close-up, AR display) against the scene's (1).
BOTTOM_ROW_SHARE = 1 / 2.55
#: Width of the AR display against the close-up's (1) in the bottom-left row.
AR_COLUMN_SHARE = 1.25
#: Empty time after the trial on each plot's time axis, as a fraction of its duration.
LEGEND_MARGIN = 0.22
#: The AR display's panel background (the canvas itself is drawn in its own colour).
AR_BACKGROUND = (12, 12, 16)
SCENE_BACKGROUND = (26, 30, 38)


@dataclasses.dataclass(frozen=True)
class Eye:
    """A 3D view's default camera [m, world frame]: where it is and what it looks at."""

    position: tuple[float, float, float]
    look_target: tuple[float, float, float]

    def controls(self) -> rrb.EyeControls3D:
        return rrb.EyeControls3D(
            kind="Orbital",
            position=self.position,
            look_target=self.look_target,
            eye_up=(0.0, 0.0, 1.0),
        )


def scene_eye(base: np.ndarray, tool: np.ndarray, board: np.ndarray) -> Eye:
    """The scene's camera: on the arm's right (−y), a little towards its base and above, so that
    it sees the arm, the tool from the side and the board's front face [m]."""
    pts = np.array([base, tool, board], dtype=float)
    target = pts.T @ [0.3, 0.4, 0.3]
    target[2] = max(target[2], 0.35)
    span = float(np.ptp(pts, axis=0).max())
    direction = np.array([-0.3, -1.0, 0.5])
    position = target + direction / np.linalg.norm(direction) * (1.05 * span + 0.45)
    return Eye(tuple(position.round(4)), tuple(target.round(4)))


def closeup_eye(hole: np.ndarray) -> Eye:
    """The close-up's camera: facing the board's cut face at the hole from the side (−y), a
    little above, the bit entering from the left [m]."""
    hole = np.asarray(hole, dtype=float)
    return Eye(tuple((hole + [-0.014, -0.042, 0.018]).round(4)), tuple(hole + [0.002, 0.0, 0.002]))


def _plot(origin: str, name: str, duration_s: float, legend: bool = True):
    """A time series view over -1 % .. 100 % + :data:`LEGEND_MARGIN` of ``duration_s``."""
    start = rr.TimeRangeBoundary.absolute(seconds=-0.01 * duration_s)
    end = rr.TimeRangeBoundary.absolute(seconds=duration_s * (1 + LEGEND_MARGIN))
    return rrb.TimeSeriesView(
        origin=origin,
        name=name,
        axis_x=rrb.archetypes.TimeAxis(view_range=rr.TimeRange(start=start, end=end)),
        plot_legend=rrb.PlotLegend("RightTop", visible=legend),
    )


def _world_view(name: str, hide: tuple[str, ...], eye: Eye) -> rrb.Spatial3DView:
    """A 3D view of ``/world`` without the paths ``hide``, from ``eye``."""
    return rrb.Spatial3DView(
        origin="/world",
        contents=["+ $origin/**", *(f"- {p}" for p in hide)],
        name=name,
        background=SCENE_BACKGROUND,
        line_grid=rrb.LineGrid3D(visible=False),
        eye_controls=eye.controls(),
    )


def _events_view(name: str, time_and_level: bool) -> rrb.TextLogView:
    """The ``/events`` log: its messages, their time and level shown or not."""
    return rrb.TextLogView(
        origin="/events",
        name=name,
        columns=rrb.TextLogColumns(
            timeline_columns=[rrb.encodings.TimelineColumn(TIMELINE, visible=time_and_level)],
            text_log_columns=[
                rrb.encodings.TextLogColumn("loglevel", visible=time_and_level),
                rrb.encodings.TextLogColumn("body"),
                rrb.encodings.TextLogColumn("entitypath", visible=False),
            ],
        ),
    )


def trial_blueprint(
    duration_s: float,
    scene: Eye,
    closeup: Eye,
    scene_hide: tuple[str, ...] = (),
    closeup_hide: tuple[str, ...] = (),
    guided: bool = False,
) -> rrb.Blueprint:
    """The trial layout: plots over ``duration_s`` [s], the 3D views' cameras and hidden paths;
    ``guided``: the hand-guiding task's tab too."""
    tabs = [
        rrb.Vertical(*(_plot(f"/plots/{sub}", name, duration_s) for name, sub in views), name=tab)
        for tab, views in (*PLOT_TABS, *((GUIDE_TAB,) if guided else ()))
    ]
    joints = [
        _plot(f"/plots/joints/{j}", f"{j} [rad]: q solid, q_ref light", duration_s, legend=False)
        for j in C.ARM_JOINTS
    ]
    joints.append(_plot(f"/plots/{JOINT_ERROR_VIEW[1]}", JOINT_ERROR_VIEW[0], duration_s, False))
    tabs.append(rrb.Grid(*joints, grid_columns=2, name="joints"))
    bounds = rrb.VisualBounds2D(x_range=[0.0, hud.HUD_WIDTH], y_range=[0.0, hud.HUD_HEIGHT])
    ar = rrb.Spatial2DView(
        origin="/hud", name="AR display", visual_bounds=bounds, background=AR_BACKGROUND
    )
    closeup_view = _world_view("close-up: cut board, hole, target (white)", closeup_hide, closeup)
    bottom = rrb.Horizontal(closeup_view, ar, column_shares=[1.0, AR_COLUMN_SHARE])
    left = rrb.Vertical(
        _world_view("scene", scene_hide, scene), bottom, row_shares=[1.0, BOTTOM_ROW_SHARE]
    )
    events = _events_view("events", time_and_level=True)
    right = rrb.Vertical(rrb.Tabs(*tabs, active_tab=0), events, row_shares=[3.3, 1.0])
    return _blueprint(rrb.Horizontal(left, right, column_shares=[LEFT_SHARE, 1.0]))


def sweep_blueprint(joints: tuple[int, ...] | list[int] = ()) -> rrb.Blueprint:
    """A sweep recording: one tab per joint (1-based numbers; none given: one view of all),
    reference vs response deviations from q0 [rad] over sim time, above the experiments' log."""
    legend = rrb.PlotLegend("RightTop")
    names = {j: f"j{j}: reference (light) vs response [rad]" for j in joints}
    views = [
        rrb.TimeSeriesView(origin=f"/sweep/j{j}", name=names[j], plot_legend=legend) for j in joints
    ]
    whole = rrb.TimeSeriesView(origin="/sweep", name="reference vs response [rad]")
    plots = rrb.Tabs(*views, active_tab=0) if joints else whole
    events = _events_view("experiments: |H| and arg H per line", time_and_level=False)
    return _blueprint(rrb.Vertical(plots, events, row_shares=[3, 1]))


def _blueprint(root) -> rrb.Blueprint:
    """``root`` as a blueprint, the time panel and the side panels collapsed."""
    return rrb.Blueprint(
        root, rrb.TimePanel(timeline=TIMELINE, state="collapsed"), collapse_panels=True
    )
