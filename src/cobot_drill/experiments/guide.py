"""The task's geometry beyond the paper's: a board tilted about base z, and the hand-guiding task
(``scenarios/guide.toml``): the operator guides the drill in 3-D from a start pose to the hole, then
drills it along the board's normal (docs/operator.md, "Hand guiding")."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from cobot_drill import constants as C
from cobot_drill.config import check_params, load_sectioned, param
from cobot_drill.control.spec import BASE_AXES, ControllerSpec
from cobot_drill.errors import ConfigError, InputError, KinematicsError
from cobot_drill.model.kinematics import Kinematics
from cobot_drill.run.quantities import ADMITTANCE_DAMPING, ADMITTANCE_MASS


@dataclasses.dataclass(frozen=True)
class GuideConfig:
    """The hand-guiding task (``[guide]``): the tip's start from its point on the hole's face in
    the board's frame (behind it along the drilling direction d, then across: along the board and
    up), the operator's tremor across d. Every value an assumption (docs/operator.md)."""

    start_back_m: float = param(0.15, lo=0.02, hi=0.3, unit="m")
    start_lateral_m: tuple[float, float] = param([0.10, 0.06], lo=-0.15, hi=0.15, unit="m")
    lateral_tremor_std_N: float = param(0.5, lo=0.0, hi=20.0, unit="N")
    #: (m [kg], b [N*s/m]) across d; empty: the pair's on every axis (M = m I, B = b I)
    lateral_pair: tuple[float, ...] = param([], lo=0.0, lo_open=True)

    def __post_init__(self) -> None:
        check_params(self)
        if len(self.start_lateral_m) != 2:
            raise ConfigError(
                f"start_lateral_m = {list(self.start_lateral_m)} must give 2 offsets [m] (along "
                "the board, up)"
            )
        object.__setattr__(self, "start_lateral_m", tuple(float(x) for x in self.start_lateral_m))
        if self.lateral_pair:
            if len(self.lateral_pair) != 2:
                raise ConfigError(
                    f"lateral_pair = {list(self.lateral_pair)} must be [m, b] (kg, N*s/m) or []"
                )
            try:
                m, b = self.lateral_pair
                pair = (ADMITTANCE_MASS.check(m, "lateral_pair m"),
                        ADMITTANCE_DAMPING.check(b, "lateral_pair b"))  # fmt: skip
            except InputError as exc:  # a configuration's error (its file named by the loader)
                raise ConfigError(str(exc)) from None
            object.__setattr__(self, "lateral_pair", pair)

    def admittance(self, m: float, b: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The diagonals of M [kg] and B [N*s/m] on the task axes (d, then across) for ``(m, b)``
        along d."""
        ml, bl = self.lateral_pair or (m, b)
        return (m, ml, ml), (b, bl, bl)


def load_guide_config(path: str = "guide") -> GuideConfig:
    """Read ``[guide]`` of a guide file (a name of ``scenarios/`` or a path); ConfigError."""
    return load_sectioned(GuideConfig, path, "guide")


@dataclasses.dataclass(frozen=True, eq=False)
class TaskGeometry:
    """Where a trial's task lies (base frame): the task axes (rows: d, the drilling direction,
    then along the board and up), the hole's point on the face [m] and the tip's start [m]."""

    frame: np.ndarray  # (3, 3)
    hole_point: np.ndarray  # (3,)
    tip_start: np.ndarray  # (3,)
    tilt_deg: float = 0.0
    guided: bool = False  # all three axes admittance-controlled, the operator guiding in 3-D

    @property
    def direction(self) -> np.ndarray:
        """The drilling direction d (3,)."""
        return self.frame[0]

    def planned_path(self, approach_gap_m: float) -> np.ndarray:
        """The operator's plan (3, 3) [m]: the straight reach from the tip's start to the point
        ``approach_gap_m`` before the hole on its axis, then along d to the hole."""
        p_app = self.hole_point - approach_gap_m * self.direction
        return np.array([self.tip_start, p_app, self.hole_point])

    def lateral(self, p: np.ndarray) -> np.ndarray:
        """Offsets [m] (..., 2) of points ``p`` (..., 3) from the hole's axis, lateral task axes."""
        return (np.asarray(p) - self.hole_point) @ self.frame[1:].T


def rotation_z(tilt_deg: float) -> np.ndarray:
    """R_z(θ) (3, 3): the identity at 0 exactly."""
    if tilt_deg == 0.0:
        return np.eye(3)
    c, s = math.cos(math.radians(tilt_deg)), math.sin(math.radians(tilt_deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def board_frame(tilt_deg: float, axis: int = 0) -> np.ndarray:
    """The task axes (rows) of the board turned by ``tilt_deg`` about base z: the base axes from
    the drilling ``axis`` on (cyclic), each turned."""
    rows = np.array([BASE_AXES[(axis + i) % 3] for i in range(3)])
    return rows if tilt_deg == 0.0 else rows @ rotation_z(tilt_deg).T


def check_drilling_frame(spec: ControllerSpec, source: str = "controller") -> None:
    """ConfigError (naming ``source``) unless a trial can run ``spec``: the operator and the board
    act along d, so the task axes must be the default ones (the trial puts them on the board)
    and the first, d, admittance-controlled."""
    base = ControllerSpec()
    if spec.task_axes != base.task_axes or spec.axis_modes[0] != "admittance":
        raise ConfigError(
            f"{source}: a drilling trial drives along the board's normal d: [controller].task_axes"
            f" must be {[list(a) for a in base.task_axes]} (the trial turns them with the board)"
            " and axis_modes[0] 'admittance' (the others 'admittance' or 'held'); got task_axes"
            f" = {[list(a) for a in spec.task_axes]}, axis_modes = {list(spec.axis_modes)}"
        )


def task_controller(spec: ControllerSpec, frame: np.ndarray, guided: bool) -> ControllerSpec:
    """``spec`` with the task's frame: admittance along d only (the paper's task on a tilted
    board) or along all three axes (``guided``); ``spec`` itself for the paper's task. ConfigError:
    a controller file with its own task frame (:func:`check_drilling_frame`)."""
    check_drilling_frame(spec)
    base = ControllerSpec()
    if not guided and np.array_equal(frame, np.asarray(base.task_axes)):
        return spec
    if spec.axis_modes != base.axis_modes:  # its task_axes are the defaults (checked above)
        raise ConfigError(
            "the tilted board and the hand-guiding task set the controller's task frame "
            f"themselves: give a controller without task_axes/axis_modes (got {spec.axis_modes})"
        )
    modes = ("admittance",) * 3 if guided else base.axis_modes
    axes = tuple(tuple(float(x) for x in r) for r in frame)
    return dataclasses.replace(spec, task_axes=axes, axis_modes=modes)


def task_geometry(
    kin: Kinematics, tilt_deg: float, guide: GuideConfig | None
) -> tuple[np.ndarray, np.ndarray, TaskGeometry]:
    """``(q_start [rad], R_tcp, geometry)``: the tip behind the hole (the paper's d =
    ``DRIVE_DISTANCE_M``, or the guide's start), the tool along d. ConfigError: unreachable."""
    robot = kin.robot
    frame = board_frame(tilt_deg, robot.drilling_axis)
    p_hole, R = kin.fk(robot.q_nom, robot.tcp_site)
    if tilt_deg != 0.0:
        R = rotation_z(tilt_deg) @ R
    if guide is None:
        p0 = p_hole - C.DRIVE_DISTANCE_M * frame[0]
    else:
        (a, b), back = guide.start_lateral_m, guide.start_back_m
        p0 = p_hole - back * frame[0] + a * frame[1] + b * frame[2]
    try:
        q0 = kin.ik(p0, R, robot.q_nom, robot.tcp_site)
        kin.ik(p_hole, R, q0, robot.tcp_site)
    except KinematicsError as exc:
        raise ConfigError(
            f"{robot.name} cannot reach the task (board tilt {tilt_deg:g} deg, tip start "
            f"{np.round(p0, 3).tolist()} m): {exc}"
        ) from None
    return q0, R, TaskGeometry(frame, p_hole, p0, float(tilt_deg), guide is not None)
