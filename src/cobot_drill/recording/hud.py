"""The paper's AR display as a 2D panel ``/hud`` [px, x right, y down]: distance, board bars,
depth and the controller's green circle (docs/recording.md)."""

from __future__ import annotations

import numpy as np
import rerun as rr

from cobot_drill.experiments.trial import TrialPhase
from cobot_drill.recording.palette import HUD_COLORS
from cobot_drill.recording.scene import TIMELINE, time_column

HUD_WIDTH = 400.0
HUD_HEIGHT = 200.0
#: Bar length per metre of board thickness [px/m] (30 px per mm).
HUD_PX_PER_M = 30_000.0
#: Right end of the bars: the board's front surface, where the bit enters [px].
BAR_RIGHT = 360.0
BAR_Y = 72.0  # top of the board bars [px]
BAR_H = 44.0  # height of the board bars [px]
BLUE_INSET = 8.0  # the blue bar is drawn inside the white/red bars [px]
X_MID = HUD_WIDTH / 2  # texts are centred here [px]

RED = (*HUD_COLORS["red"], 255)
WHITE = (*HUD_COLORS["white"], 255)
BLUE = (*HUD_COLORS["blue"], 255)
GREEN = (*HUD_COLORS["green"], 255)
TEXT = (*HUD_COLORS["text"], 255)
CANVAS = (*HUD_COLORS["canvas"], 255)
OUTLINE = (20, 20, 25, 255)
BLUE_OUTLINE = (15, 45, 120, 255)
ACTIVE_XY, ACTIVE_R = (28.0, 28.0), 13.0  # the green circle's centre and radius [px]
ACTIVE_TEXT_XY, STATUS_XY = (112.0, 28.0), (X_MID, 28.0)  # its label, the safety stop's [px]
DISTANCE_XY, DEPTH_TEXT_XY = (X_MID, HUD_HEIGHT / 2), (X_MID, BAR_Y + BAR_H + 34.0)

PATH_CANVAS = "/hud/canvas"
PATH_ACTIVE = "/hud/active"
PATH_ACTIVE_TEXT = "/hud/active_label"
PATH_DISTANCE = "/hud/distance"
PATH_RED = "/hud/board/red"
PATH_WHITE = "/hud/board/white"
PATH_BLUE = "/hud/board/blue"
PATH_RED_FILL = "/hud/board/red_fill"
PATH_WHITE_FILL = "/hud/board/white_fill"
PATH_BLUE_FILL = "/hud/board/blue_fill"
PATH_DEPTH_TEXT = "/hud/board/label"
PATH_STATUS = "/hud/status"
#: The display's texts: labels of invisible points, drawn above everything else.
_TEXT_STYLE = dict(radii=[0.0], show_labels=True, draw_order=10.0)


def _solid(rgba: tuple[int, int, int, int]) -> np.ndarray:
    """A 2 × 2 px RGBA image of one colour (Rerun reads a 1 × 1 × 4 array as 1 × 4 grey)."""
    return np.tile(np.array(rgba, np.uint8), (2, 2, 1))


def fill(mins: np.ndarray, sizes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(translation, scale)`` (N, 3) stretching a 2 × 2 px image over boxes (N, 2) [px]."""
    mins, sizes = np.atleast_2d(mins), np.atleast_2d(sizes)
    n = len(mins)
    return np.column_stack([mins, np.zeros(n)]), np.column_stack([sizes / 2, np.ones(n)])


def blue_bar(depth_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(mins, sizes)`` ``(N, 2)`` of the blue bar for hole depths [m] (grows right to left)."""
    w = np.asarray(depth_m, dtype=float) * HUD_PX_PER_M
    mins = np.column_stack([BAR_RIGHT - w, np.full(w.shape, BAR_Y + BLUE_INSET)])
    sizes = np.column_stack([w, np.full(w.shape, BAR_H - 2 * BLUE_INSET)])
    return mins, sizes


def board_bars(thickness_m: float, target_m: float) -> tuple[tuple[float, float, tuple], ...]:
    """``(x0, width [px], rgba)`` of the red bar (the board beyond the target) and the white."""
    w_total, w_white = thickness_m * HUD_PX_PER_M, target_m * HUD_PX_PER_M
    return (BAR_RIGHT - w_total, w_total - w_white, RED), (BAR_RIGHT - w_white, w_white, WHITE)


def distance_text(distance_m: float) -> str:
    return f"distance to workpiece {1e3 * distance_m:5.1f} mm"


def depth_text(shown_m: float, target_m: float, hole_m: float) -> str:
    hole = f"(hole {1e3 * hole_m:4.2f} mm)"
    return f"depth {1e3 * shown_m:4.2f} mm / target {1e3 * target_m:g} mm   {hole}"


def touching(phase: np.ndarray) -> np.ndarray:
    """Rows of ``phase`` (ints) with the bit in the board: the bars are shown from the first."""
    return (phase == TrialPhase.PENETRATION) | (phase == TrialPhase.WITHDRAWAL)


def _texts(rec, path: str, times: rr.TimeColumn, xy: list[float], labels: list[str]) -> None:
    """Text ``labels`` at ``xy`` [px], one per time, in the display's text style."""
    columns = rr.Points2D.columns(positions=np.tile(xy, (len(labels), 1)), labels=labels)
    rec.send_columns(path, indexes=[times], columns=columns)
    rec.log(path, rr.Points2D.from_fields(colors=[TEXT], **_TEXT_STYLE), static=True)


def _label(rec, path: str, xy, text: str, color=TEXT) -> None:
    rec.log(path, rr.Points2D(positions=[xy], colors=[color], labels=[text], **_TEXT_STYLE))


def log_hud(
    rec: rr.RecordingStream,
    times_ns: np.ndarray,
    log,
    thickness: float,
    target_depth: float,
    stop_text: str | None = None,
    label_every: int = 1,
) -> None:
    """The HUD of a trial's ``log`` (its ``phase``, ``depth``, ``display_depth``, ``distance``)
    at ``times_ns`` (N,) [ns], lengths [m]: texts every
    ``label_every`` rows (and at a phase's first), bars every row; ``stop_text`` from STOPPED."""
    n = len(times_ns)
    depth, shown_depth, distance = log["depth"], log["display_depth"], log["distance"]
    phase = np.asarray(log["phase"]).astype(int)
    stopped = phase == TrialPhase.STOPPED
    k_stop = int(np.argmax(stopped)) if stopped.any() else n
    touched = touching(phase)
    k_touch = int(np.argmax(touched)) if touched.any() else n

    def at(k: int) -> None:
        rec.set_time(TIMELINE, duration=np.timedelta64(int(times_ns[k]), "ns"))

    def panel(path: str, mins, sizes, rgba, draw_order: float, **static) -> None:
        tr, sc = fill(mins, sizes)
        pose = rr.Transform3D(translation=tr[0], scale=sc[0])
        rec.log(path, pose, rr.Image(_solid(rgba), draw_order=draw_order), **static)

    panel(PATH_CANVAS, np.zeros(2), np.array([HUD_WIDTH, HUD_HEIGHT]), CANVAS, 0.0, static=True)
    if n:  # the green circle from the start, cleared at the stop
        at(0)
        circle = rr.Points2D(
            positions=[ACTIVE_XY], radii=[ACTIVE_R], colors=[GREEN], draw_order=5.0
        )
        rec.log(PATH_ACTIVE, circle)
        _label(rec, PATH_ACTIVE_TEXT, ACTIVE_TEXT_XY, "controller active")
    if k_stop < n:
        at(k_stop)
        rec.log(PATH_ACTIVE, rr.Clear(recursive=False))
        rec.log(PATH_ACTIVE_TEXT, rr.Clear(recursive=False))
        _label(rec, PATH_STATUS, STATUS_XY, stop_text or "safety stop", RED)

    # Driving: distance to the workpiece, until the first contact.
    rows = np.arange(0, k_touch, label_every)
    if rows.size:
        labels = [distance_text(d) for d in distance[rows]]
        _texts(rec, PATH_DISTANCE, time_column(times_ns[rows]), DISTANCE_XY, labels)
    if k_touch >= n:
        return
    at(k_touch)
    rec.log(PATH_DISTANCE, rr.Clear(recursive=False))

    # From the first contact: the board's cross-section (red + white), the blue bar growing.
    paths = ((PATH_RED, PATH_RED_FILL), (PATH_WHITE, PATH_WHITE_FILL))
    for (path, path_fill), (x0, w, color) in zip(
        paths, board_bars(thickness, target_depth), strict=True
    ):
        mins, sizes = np.array([x0, BAR_Y]), np.array([w, BAR_H])
        style = dict(colors=[OUTLINE], radii=[0.75], draw_order=2.0)
        rec.log(path, rr.Boxes2D(mins=[mins], sizes=[sizes], **style))
        panel(path_fill, mins, sizes, color, 1.0)
    rows = np.arange(k_touch, n)
    mins, sizes = blue_bar(shown_depth[rows])
    half = sizes / 2
    boxes = rr.Boxes2D.columns(half_sizes=half, centers=mins + half)
    rec.send_columns(PATH_BLUE, indexes=[time_column(times_ns[rows])], columns=boxes)
    style = rr.Boxes2D.from_fields(colors=[BLUE_OUTLINE], radii=[0.75], draw_order=4.0)
    rec.log(PATH_BLUE, style, static=True)
    grown = sizes[:, 0] > 0  # a zero-width fill would be a singular transform: drawn from > 0
    if grown.any():
        k0 = int(np.argmax(grown))
        at(rows[k0])
        rec.log(PATH_BLUE_FILL, rr.Image(_solid(BLUE), draw_order=3.0))
        tr, sc = fill(mins[k0:], sizes[k0:])
        poses = rr.Transform3D.columns(translation=tr, scale=sc)
        rec.send_columns(PATH_BLUE_FILL, indexes=[time_column(times_ns[rows[k0:]])], columns=poses)
    rows = np.arange(k_touch, n, label_every)
    labels = [depth_text(shown_depth[k], target_depth, depth[k]) for k in rows]
    _texts(rec, PATH_DEPTH_TEXT, time_column(times_ns[rows]), DEPTH_TEXT_XY, labels)
