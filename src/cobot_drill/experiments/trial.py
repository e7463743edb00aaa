"""One collaborative drilling trial: the paper's admittance loop around the simulated iiwa, the
operator and the board as its world; logged per sample: :data:`SIGNALS` (E_h = ∫ F_h v dt, the
display's depth: docs/episodes.md, "Trials")."""

from __future__ import annotations

import dataclasses
import enum
import math
import types
from collections.abc import Callable, Sequence

import mujoco
import numpy as np

from cobot_drill import constants as C
from cobot_drill.analysis.switching import Schedule
from cobot_drill.config import Checked, load_sectioned, load_toml, param, toml_source
from cobot_drill.control.admittance import AdmittancePair, CartesianPair
from cobot_drill.control.jpc import JointPositionController, load_joint_dynamics
from cobot_drill.control.safety import (
    SafetyLimits,
    Stop,
    StopReason,
    check_limits_within_the_arm,
)
from cobot_drill.control.spec import ControllerSpec, load_controller_spec
from cobot_drill.errors import ConfigError, SimulationError
from cobot_drill.experiments.guide import (
    GuideConfig,
    TaskGeometry,
    rotation_z,
    task_controller,
    task_geometry,
)
from cobot_drill.loop.blocks import Recorder
from cobot_drill.loop.diagram import Controller, Diagram
from cobot_drill.loop.events import Event, EventKind
from cobot_drill.loop.scheduler import Block, Bus, Rate
from cobot_drill.loop.world_blocks import Board, GuideOperator, Operator
from cobot_drill.model.kinematics import Kinematics
from cobot_drill.model.robot import RobotModel
from cobot_drill.run.kernels import kernel
from cobot_drill.run.quantities import BOARD_TILT
from cobot_drill.world.arms import ArmBatch, side_by_side
from cobot_drill.world.excitation import DensityProfile, SpindleParams
from cobot_drill.world.faults import FaultConfig
from cobot_drill.world.human import Human, HumanParams, LateralHand, Phase, set_hand_mass
from cobot_drill.world.sim import ArmSimulator
from cobot_drill.world.workpiece import Material, Workpiece


class TrialPhase(enum.IntEnum):
    """Phase of the task as the system sees it (logged)."""

    DRIVING = 0
    PENETRATION = 1
    WITHDRAWAL = 2
    STOPPED = 3


#: The display's touch-off and board-force low-pass (docs/episodes.md, "Trials").
TOUCH_FORCE_N = 1.0  # F_h - F_int beyond it: touching (the tool's inertia in driving ~0.2 N)
TOUCH_WINDOW_M = 0.002  # ... within this of the board's nominal front face
DISPLAY_FORCE_CUTOFF_HZ = 5.0  # first order (H's corner is 5 Hz too)


@dataclasses.dataclass(frozen=True)
class TrialConfig(Checked):
    """Trial settings (``scenarios/trial.toml`` ``[trial]`` and ``[safety]``); the controller's
    rates and filter are the :class:`~cobot_drill.control.spec.ControllerSpec`'s."""

    settle_s: float = param(0.3, lo=0.01, hi=5.0, unit="s")
    max_duration_s: float = param(25.0, lo=0.1, hi=600.0, unit="s")
    hold_after_stop_s: float = param(0.3, lo=0.0, hi=5.0, unit="s")
    stop_ramp_s: float = param(0.1, lo=0.0, hi=2.0, unit="s")
    stage_move_max_s: float = param(3.0, lo=0.1, hi=30.0, unit="s")
    material: str = "strand_board"
    display_depth: str = param("compensated", choices=("compensated", "tip_travel", "hole"))
    board_tilt_deg: float = param(0.0, **BOARD_TILT.meta)
    safety: SafetyLimits = dataclasses.field(default_factory=SafetyLimits)
    spindle: SpindleParams = dataclasses.field(default_factory=SpindleParams)


def load_trial_config(path: str = "trial") -> TrialConfig:
    """Read ``scenarios/<path>.toml`` (``[trial]``, ``[safety]``, ``[spindle]``); ConfigError."""
    data = load_toml(path)
    if not data and path != "trial":
        raise ConfigError(f"{toml_source(path)}: the trial file is empty")
    if not isinstance(data.get("trial", {}), dict):
        raise ConfigError(f"{toml_source(path)}: [trial] must be a table")
    return load_sectioned(TrialConfig, path, "trial", ("safety", "spindle"))


#: Signals logged at the admittance rate, with units (column order of ``TrialLog.data``).
SIGNALS: dict[str, str] = {
    "t": "s",
    "F_int": "N",  # tared flange sensor along base x (force on the tool), as the controller sees it
    "F_filt": "N",  # after H
    "F_h": "N",  # tared handle sensor along base x (force of the hand on the handle)
    "F_contact": "N",  # bit-board contact normal force
    "v": "m/s",  # TCP velocity along x (differentiated position)
    "v_ref": "m/s",  # admittance output
    "x": "m",  # TCP x
    "x_ref": "m",
    "depth": "m",  # hole depth (material removed)
    "tip_depth": "m",  # the tip's travel beyond the original surface (>= 0)
    "display_depth": "m",  # the depth the AR display shows (TrialConfig.display_depth)
    "distance": "m",  # displayed distance of the tip to the surface (>= 0)
    "E_h": "J",  # human effort, cumulative work of F_h
    "phase": "",  # TrialPhase
    "human_phase": "",  # human.Phase
    "x_plan": "m",  # operator's intended position of the handle (NaN once released)
    "saturated": "",  # a commanded joint torque beyond its limit this sample
    "F_int_true": "N",  # F_int before injected sensor faults (equals F_int without faults)
    "admittance_mode": "",  # index of the scheduled admittance's active mode (0 without one)
}


@dataclasses.dataclass(frozen=True, eq=False)
class TrialLog:
    """Time series of one trial at the admittance rate."""

    data: np.ndarray  # (N, len(SIGNALS)), columns in SIGNALS order
    q_ref: np.ndarray  # (N, n) joint targets sent [rad]
    q: np.ndarray  # (N, n) measured [rad]
    qpos: np.ndarray  # (N, nq) the whole MuJoCo position: replays the scene (mj_kinematics)
    events: tuple[Event, ...]  # in time order
    #: with three admittance-controlled axes: AXIS_SIGNALS, each (N, 3) along the task axes
    axes: types.MappingProxyType = dataclasses.field(
        default_factory=lambda: types.MappingProxyType({})
    )

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[:, list(SIGNALS).index(name)]

    def as_dict(self) -> dict[str, np.ndarray]:
        out = {name: self.data[:, i] for i, name in enumerate(SIGNALS)}
        return {**out, "q_ref": self.q_ref, "q": self.q, "qpos": self.qpos, **self.axes}

    def has(self, kind: EventKind) -> bool:
        return any(e.kind is kind for e in self.events)


@dataclasses.dataclass(frozen=True, eq=False)
class TrialOutcome:
    """What happened in one trial (its metrics: :mod:`cobot_drill.experiments.metrics`)."""

    log: TrialLog
    completed: bool
    stop: Stop | None
    stop_time: float | None
    final_depth: float  # hole depth at the end [m]
    target_depth: float  # [m]
    hole: int
    rate_hz: float
    faults: FaultConfig | None = None
    #: counts of injected events: spikes, dropouts, lost and stale command packets
    fault_counts: tuple[tuple[str, int], ...] = ()
    #: corner of the controller's force filter H [Hz] (the loop's band for A_V)
    force_filter_cutoff_hz: float = 5.0
    geometry: TaskGeometry | None = None  # the task axes, the hole's point, the tip's start
    approach_gap_m: float = 0.0  # where the operator's reach ends, before the face along d [m]

    @property
    def safety_stop(self) -> StopReason | None:
        return None if self.stop is None else self.stop.reason


_DONE = int(Phase.DONE)


#: Signals along the three task axes logged by the hand-guiding task ((N, 3) each, units).
AXIS_SIGNALS: dict[str, str] = {
    "F_int_axes": "N", "F_h_axes": "N", "x_axes": "m", "v_axes": "m/s",
}  # fmt: skip


def start_configuration(kin: Kinematics) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(q_start, p_tcp_start, R_tcp)`` of the paper's task: the tip ``DRIVE_DISTANCE_M`` behind
    its nominal position, the orientation kept."""
    q0, R, geo = task_geometry(kin, 0.0, None)
    return q0, geo.tip_start, R


#: A phase code of the log -> the phase's name (a schedule's phase rule).
_PHASE_NAMES = types.MappingProxyType({int(p): p.name.lower() for p in TrialPhase})


class AdmittanceSchedule(Block):
    """A variable admittance (:class:`~cobot_drill.analysis.switching.Schedule`, one arm): the
    mode from F_filt [N], the phase and the dwell time, taken by the admittance next sample;
    ``admittance_mode`` (its state) the index, 0 without a schedule."""

    rate = Rate.SAMPLE
    inputs = ("F_filt", "phase")
    outputs = ("admittance_mode",)
    states = outputs

    def __init__(self, schedule: Schedule | None, dt: float, emit):
        self.schedule, self.dt, self.emit = schedule, float(dt), emit
        modes = () if schedule is None else schedule.modes
        self.pairs = tuple(AdmittancePair(m.m_kg, m.b_N_s_per_m) for m in modes)

    def connect(self, bus: Bus) -> None:
        self._F, self._phase = bus["F_filt"], bus["phase"]

    def declare(self, bus: Bus) -> None:
        self.admittance_mode = bus.add("admittance_mode")

    def reset(self) -> None:
        self.mode, self.k_switch = 0, 0
        self.admittance_mode[0] = 0.0

    def update(self, k: int, j: int) -> None:
        if self.schedule is None:
            return
        phase = _PHASE_NAMES.get(int(self._phase[0]), "")
        dwell_s = (k - self.k_switch) * self.dt
        nxt = self.schedule.next_mode(self.mode, float(self._F[0]), phase, dwell_s)
        if nxt != self.mode:
            self.mode, self.k_switch = nxt, k
            p = self.pairs[nxt]
            data = {"mode": self.schedule.modes[nxt].name, "m": p.m, "b": p.b}
            self.emit(0, Event(k * self.dt, EventKind.ADMITTANCE_MODE, data))
        self.admittance_mode[0] = float(self.mode)


class TrialTask(Block):
    """The task as the system sees it, per sample on B arms: the AR display, the phase, the
    operator's effort E_h, the events (``emit(i, event)``), the end (:meth:`finished`); units
    :data:`SIGNALS`, arithmetic :func:`_task_sample`."""

    rate = Rate.SAMPLE
    inputs = ("x", "v", "F_h", "F_int", "stopped", "human_phase", "target_reached", "tau_abs")
    #: the float outputs, rows of one array (the kernel's ``out``), then the two bool ones
    rows = ("t", "depth", "tip_depth", "display_depth", "distance", "F_contact", "E_h", "phase")
    outputs = (*rows, "in_contact", "saturated")

    def __init__(
        self,
        workpieces: Sequence[Workpiece],
        datas: Sequence[mujoco.MjData],
        tau_max: np.ndarray,
        dt: float,
        hold_after_stop_s: float,
        emit: Callable[[int, Event], None],
        display: str = "compensated",
        axes: int = 1,
    ):
        self.r = int(axes)
        if self.r > 1:  # E_h = ∫ F_h · v dt over every task axis
            self.inputs = (*TrialTask.inputs, "F_h_axes", "v_axes")
        self.wps, self.datas = tuple(workpieces), tuple(datas)
        B = len(self.wps)
        self.x_surface = np.zeros(B)  # the boards' front faces along the axis [m], set per run
        self.display = {"compensated": 0, "tip_travel": 1, "hole": 2}[display]
        self.inv_k_e = np.array([1.0 / wp.material.k_e for wp in self.wps])
        tau = 1.0 / (2.0 * np.pi * DISPLAY_FORCE_CUTOFF_HZ)
        self.alpha = float(dt) / (tau + float(dt))
        self.tau_max = np.asarray(tau_max)
        self.dt, self.hold_s = float(dt), float(hold_after_stop_s)
        self.emit = emit
        # per arm: F_board's last two samples, its low-pass [N], the display's surface found
        # at touch-off [m] (NaN: not yet); contact seen, broken through, phase, stop sample (-1)
        self._f = np.zeros((B, 4))
        self._s = np.zeros((B, 4), dtype=np.int64)
        self._world = np.zeros((B, 3))  # this sample's hole depth [m], F_contact [N], broken
        self._events = np.zeros(B, dtype=np.int64)

    def connect(self, bus: Bus) -> None:
        for name in self.inputs:
            setattr(self, f"_{name}", bus[name])
        self.mask, self.live = bus.elements.mask, bus.elements.live
        if self.r > 1:
            self._F_ax, self._v_ax = self._F_h_axes, self._v_axes
        else:
            self._F_ax, self._v_ax = self._F_h.reshape(-1, 1), self._v.reshape(-1, 1)

    def declare(self, bus: Bus) -> None:
        self._out = bus.add_rows(self.rows)
        for name, row in zip(self.rows, self._out, strict=True):
            setattr(self, name, row)
        self.in_contact = bus.add("in_contact", dtype=bool)
        self.saturated = bus.add("saturated", dtype=bool)

    def reset(self) -> None:
        self.E_h[:] = 0.0
        self._f[:] = 0.0
        self._f[:, 3] = np.nan
        self._s[:] = 0
        self._s[:, 2] = TrialPhase.DRIVING
        self._s[:, 3] = -1
        self.phase[:] = TrialPhase.DRIVING
        self._tau_max_b = np.broadcast_to(self.tau_max, self._tau_abs.shape).copy()

    def update(self, k: int, j: int) -> None:
        world, datas = self._world, self.datas
        for i in self.live:
            wp = self.wps[i]
            h = wp.active
            world[i, 0] = wp.depth.item(h)
            world[i, 1] = wp.contact_force(datas[i])
            world[i, 2] = wp.broke_through[h]
        events = self._events
        if _task_sample(
            self.mask, k * self.dt, k, self.dt, self.display, self.alpha, self._x, self._F_h,
            self._F_int, self._F_ax, self._v_ax, self.x_surface, self.inv_k_e, world,
            self._stopped, self._target_reached, self._tau_abs, self._tau_max_b, self._f, self._s,
            self._out, self.in_contact, self.saturated, events,
        ):  # fmt: skip
            t = k * self.dt
            for i in np.flatnonzero(events).tolist():
                e = int(events[i])
                if e & _TARGET_REACHED:
                    self.emit(i, Event(t, EventKind.TARGET_REACHED))
                if e & _CONTACT:
                    self.emit(i, Event(t, EventKind.CONTACT))
                if e & _BREAK_THROUGH:
                    self.emit(i, Event(t, EventKind.BREAK_THROUGH, {"hole": self.wps[i].active}))

    def finished(self, i: int, k: int) -> bool:
        """Trial ``i`` is over: the operator is done, or the hold after a safety stop has passed."""
        stop_k = int(self._s[i, 3])
        if stop_k >= 0 and (k - stop_k) * self.dt >= self.hold_s:
            return True
        if self._human_phase.item(i) == _DONE:
            self.emit(i, Event(k * self.dt, EventKind.COMPLETE))
            return True
        return False


#: The events of :func:`_task_sample`, bits of its ``events`` (B,).
_TARGET_REACHED, _CONTACT, _BREAK_THROUGH = 1, 2, 4
_DRIVING_P, _PENETRATION_P, _WITHDRAWAL_P, _STOPPED_P = (int(p) for p in TrialPhase)


@kernel
def _task_sample(
    mask, t, k, dt, display, alpha, x, F_h, F_int, F_ax, v_ax, x_surface, inv_k_e, world,
    stopped, reached, tau_abs, tau_max, f, s, out, in_contact, saturated, events,
):  # fmt: skip
    """One sample of :class:`TrialTask` on every arm of ``mask``: ``out`` rows t, hole depth,
    tip travel, displayed depth, distance [m], F_contact [N], E_h [J] (+= F_h · v dt), phase;
    ``f``, ``s`` its state; ``events`` bits of this sample (returns how many arms have any).
    The display ("compensated"): travel from touch-off minus the board's give F_board/k_e,
    F_board = F_h − F_int (median of three, first-order low-pass ``alpha``)."""
    n_events = 0
    for i in range(mask.shape[0]):
        events[i] = 0
        if not mask[i]:
            continue
        xi, xs = x[i], x_surface[i]
        out[0, i] = t
        out[1, i] = world[i, 0]
        travel = xi - xs
        out[2, i] = travel = travel if travel > 0.0 else 0.0
        if display == 0:
            F_0, F_1, F_2 = F_h[i] - F_int[i], f[i, 0], f[i, 1]
            f[i, 0], f[i, 1] = F_0, F_1
            F_b = max(min(F_0, F_1), min(max(F_0, F_1), F_2))  # median of three
            f[i, 2] = F_lp = f[i, 2] + alpha * (F_b - f[i, 2])
            if math.isnan(f[i, 3]):
                if F_b > TOUCH_FORCE_N and xi >= xs - TOUCH_WINDOW_M:
                    f[i, 3] = xi - F_b * inv_k_e[i]
                out[3, i] = 0.0
            else:
                shown = xi - f[i, 3] - F_lp * inv_k_e[i]
                out[3, i] = shown if shown > 0.0 else 0.0
        else:
            out[3, i] = travel if display == 1 else world[i, 0]
        gap = xs - xi
        out[4, i] = gap if gap > 0.0 else 0.0
        in_contact[i] = xi >= xs - 2e-4
        F_c = world[i, 1]
        out[5, i] = F_c
        power = 0.0
        for a in range(F_ax.shape[1]):
            power += F_ax[i, a] * v_ax[i, a]
        out[6, i] = out[6, i] + power * dt
        sat = False
        for jnt in range(tau_abs.shape[1]):
            if tau_abs[i, jnt] > tau_max[i, jnt]:
                sat = True
        saturated[i] = sat
        phase = s[i, 2]
        if stopped[i] and phase != _STOPPED_P:
            phase = _STOPPED_P
            s[i, 3] = k
        if reached[i] and phase == _PENETRATION_P:
            phase = _WITHDRAWAL_P
            events[i] |= _TARGET_REACHED
        if not s[i, 0] and F_c > 0.5:
            s[i, 0] = 1
            if phase == _DRIVING_P:
                phase = _PENETRATION_P
            events[i] |= _CONTACT
        if not s[i, 1] and world[i, 2]:
            s[i, 1] = 1
            events[i] |= _BREAK_THROUGH
        s[i, 2] = phase
        out[7, i] = phase
        n_events += events[i] != 0
    return n_events


class TrialBatch:
    """B trials through one diagram (built once), each on its own copy of the scene with its own
    arm, JPC, operator and board: each trial's numbers are those it has alone, each ends alone
    (:meth:`run_all`); ``schedule`` (B = 1): a variable admittance whose first mode replaces the
    pair (check it first: ``switching.require_stable``); ``guide``: the hand-guiding task."""

    def __init__(
        self,
        robot: RobotModel,
        pairs: Sequence[AdmittancePair],
        humans: Sequence[HumanParams],
        materials: Sequence[Material],
        config: TrialConfig,
        controller: ControllerSpec | None = None,
        faults: FaultConfig | None = None,
        schedule: Schedule | None = None,
        guide: GuideConfig | None = None,
    ):
        B = len(pairs)
        if B < 1 or len(humans) != B or len(materials) != B:
            raise ConfigError(
                f"a trial batch needs one pair, operator and material per trial, got "
                f"{len(pairs)}, {len(humans)}, {len(materials)}"
            )
        if schedule is not None and B > 1:
            raise ConfigError("a scheduled admittance runs one trial at a time (batch of 1)")
        if schedule is not None and guide is not None:
            raise ConfigError("a scheduled admittance acts along one axis: not in the guide task")
        self.batch = B
        self.models = [robot.new_scene_model() for _ in range(B)]  # private copies
        self.robots = [dataclasses.replace(robot, mj_model=m) for m in self.models]
        self.robot = self.robots[0]
        self.schedule = schedule
        if schedule is not None:  # the admittance starts in the schedule's first mode
            first = schedule.modes[0]
            pairs = [AdmittancePair(first.m_kg, first.b_N_s_per_m)]
        self.pairs = tuple(pairs)
        self.humans = tuple(humans)
        self.config = config
        self.guide = guide
        self.kin = Kinematics(self.robot)
        self.q_start, self.R_tcp, self.geometry = task_geometry(
            self.kin, config.board_tilt_deg, guide
        )
        self.p_start = self.geometry.tip_start
        self.controller = task_controller(
            controller or load_controller_spec(), self.geometry.frame, guide is not None
        )
        self.faults = faults if faults is not None and faults.active else None
        self.workpieces = [Workpiece(m, mat) for m, mat in zip(self.models, materials, strict=True)]
        dyn = load_joint_dynamics(robot.joint_dynamics, robot.n_joints)
        self.jpcs = [JointPositionController(r, dyn) for r in self.robots]
        self.sims = [ArmSimulator(r, j) for r, j in zip(self.robots, self.jpcs, strict=True)]
        self.physics, self.jpc = side_by_side(self.sims, self.jpcs)
        J = self.kin.jacobian(self.q_start, self.robot.tcp_site)
        free = [self.robot.drilling_axis] if self.controller.base_axis is not None else [
            np.asarray(u) for u in self.controller.directions]  # fmt: skip
        for u in free:  # along each admittance-controlled axis
            check_limits_within_the_arm(config.safety, J, u, self.robot.tau_max,
                                        self.robot.qd_max,
                                        f"at the trial's start pose ({robot.name})")  # fmt: skip
        m0 = self.models[0]
        self.hand_body = m0.body(C.BODY_HAND).id
        self.board_site = m0.site(C.SITE_BOARD_FRONT).id
        self.board_body = m0.body(C.BODY_WORKPIECE).id
        self._board_pos0 = m0.body_pos[self.board_body].copy()
        #: the stages' positions at the end of the last trials [m] (None: none run yet)
        self.stage_ys: list[float | None] = [None] * B
        self._events: list[list[Event]] = [[] for _ in range(B)]  # the current run's
        self.diagram = self._diagram()

    @property
    def rate_hz(self) -> float:
        return self.controller.admittance_rate_hz

    def _emit(self, i: int, event: Event) -> None:
        self._events[i].append(event)

    def _diagram(self) -> Diagram:
        cfg, spec, ax, emit = self.config, self.controller, self.robot.drilling_axis, self._emit
        dt_t, datas = self.jpcs[0].dt, [s.data for s in self.sims]
        self.task = TrialTask(
            self.workpieces, datas, self.robot.tau_max, spec.dt_s, cfg.hold_after_stop_s, emit,
            cfg.display_depth, len(spec.free_axes),
        )  # fmt: skip
        self.scheduled = AdmittanceSchedule(self.schedule, spec.dt_s, emit)
        m_h = [h.m_h for h in self.humans]
        frame = self.geometry.frame
        if spec.base_axis is not None:  # the paper's task
            self.operator = Operator(self.models, datas, ax, dt_t, spec.dt_s, m_h, emit)
            direction = None  # the ripple along the base axis
        else:
            self.operator = GuideOperator(
                self.models, datas, frame, self.geometry.hole_point, self.robot.tcp_site, dt_t,
                spec.dt_s, m_h, emit,
            )  # fmt: skip
            direction = frame[0]  # along d
        self.board = Board(self.workpieces, datas, dt_t, ax, cfg.spindle, direction)
        axes = tuple(AXIS_SIGNALS) if len(spec.free_axes) > 1 else ()
        n_max = round(cfg.max_duration_s / spec.dt_s)
        self.recorder = Recorder((*SIGNALS, "q_target", "q_meas", "qpos", *axes), n_max)

        def on_stop(i: int, stop: Stop, t: float) -> None:
            data = {"reason": stop.reason.value, "detail": stop.detail}
            emit(i, Event(t, EventKind.SAFETY_STOP, data))

        pairs = list(self.pairs)
        if self.guide is not None:  # M, B diagonal in the task frame
            pairs = [CartesianPair.diagonal(*self.guide.admittance(p.m, p.b)) for p in pairs]
        ctrl = Controller(
            spec, self.kin, self.p_start, self.R_tcp, pairs, cfg.safety,
            self.scheduled.pairs, on_stop, stop_ramp_s=cfg.stop_ramp_s, faults=self.faults,
        )  # fmt: skip
        return Diagram(
            self.physics,
            self.jpc,
            controller=ctrl,
            world=[self.operator, self.board],
            observers=[self.task, self.scheduled],
            recorder=self.recorder,
            wrenches={"w_hand": self.hand_body, "w_faces": self.board.bodies},
        )

    def run_all(
        self, holes: Sequence[int], rngs: Sequence[np.random.Generator]
    ) -> list[TrialOutcome]:
        """Trial ``i`` at ``holes[i]`` (its stage moves the board there first) drawing from
        ``rngs[i]``; each ends alone. SimulationError: a trial's state went non-finite."""
        B = self.batch
        if len(holes) != B or len(rngs) != B:
            raise ConfigError(f"{B} trials need {B} holes and generators")
        for ev in self._events:
            ev.clear()
        self._settle(holes)
        humans, laterals, fault_rngs = [], [], []
        m0 = self.models[0]
        site_h, site_tip = m0.site(C.SITE_FT_H).id, m0.site(self.robot.tcp_site).id
        geo, guided = self.geometry, self.guide is not None
        n_ticks = round(self.config.max_duration_s / self.jpcs[0].dt) + 1
        for i, (sim, wp, rng) in enumerate(zip(self.sims, self.workpieces, rngs, strict=True)):
            data = sim.data
            human = Human(self.humans[i], self.jpcs[i].dt, rng)
            # along d: the hole's point on the face (a turned board turns about it), handle, tip
            hole_at = data.xmat[self.board_body].reshape(3, 3) @ [0.0, wp.hole_y[holes[i]], 0.0]
            x_s = float((data.site_xpos[self.board_site] + hole_at) @ geo.direction)
            x_h, x_tip = (float(data.site_xpos[s] @ geo.direction) for s in (site_h, site_tip))
            self.task.x_surface[i] = x_s
            human.reset(x_h, x_s + (x_h - x_tip))
            human.prepare_tremor(n_ticks)
            exc_rng, fault_rng, lateral_rng = rng.spawn(3) if guided else (*rng.spawn(2), None)
            if guided:
                lateral = LateralHand(human.p, human.dt, lateral_rng,
                                      self.guide.lateral_tremor_std_N)  # fmt: skip
                e0 = geo.lateral(data.site_xpos[site_tip])
                lateral.reset((float(e0[0]), float(e0[1])), human.drive_T)
                lateral.prepare_tremor(n_ticks)
                laterals.append(lateral)
            m = wp.material
            rho = DensityProfile.draw(m.density_std, m.density_corr_length_m, m.thickness, exc_rng)
            wp.set_density(rho)
            self.board.phase[i] = float(exc_rng.uniform(0.0, 2.0 * np.pi))
            humans.append(human)
            fault_rngs.append(fault_rng)
        self.operator.use(humans, laterals)
        self.diagram.seed(fault_rngs, self.q_start)
        self.diagram.start(self.q_start)
        for ev in self._events:
            ev.append(Event(0.0, EventKind.DRIVING))
        outcomes: list[TrialOutcome | None] = [None] * B
        live = self.diagram.elements.live

        def done(k: int) -> bool:
            for i in [i for i in live if self.task.finished(i, k)]:
                outcomes[i] = self._outcome(i, holes[i], humans[i])
                self.diagram.retire(i)
            return not live

        self.diagram.run(self.recorder.n_max, done)
        for i in list(live):  # the trials that ran to max_duration_s
            outcomes[i] = self._outcome(i, holes[i], humans[i])
        bad = [o for o in outcomes if isinstance(o, SimulationError)]
        if bad:
            raise bad[0]
        return outcomes

    def _settle(self, holes: Sequence[int]) -> None:
        """Hold the start pose, the hands' weight supported, while the stages bring the holes."""
        cfg, dt, B = self.config, self.jpcs[0].dt, self.batch
        targets, froms, stage = [], [], []
        for i, (sim, wp, model) in enumerate(
            zip(self.sims, self.workpieces, self.models, strict=True)
        ):
            data, hole = sim.data, holes[i]
            sim.reset(self.q_start)
            if self.stage_ys[i] is None:  # the first trial: the board is already in place
                wp.select_hole(data, hole, teleport=True)
            else:  # the stage slides the board from the last hole to this one (during the settle)
                data.qpos[wp.stage_qadr] = self.stage_ys[i]
                wp.select_hole(data, hole)
            set_hand_mass(model, self.hand_body, self.humans[i].m_h)
            self._tilt_board(model, data, wp, hole)
            mujoco.mj_forward(model, data)
            targets.append(wp.stage_target(hole))
            froms.append(float(data.qpos[wp.stage_qadr]))
            stage.append((data, wp.stage_qadr, wp.stage_dadr))
        if isinstance(self.physics, ArmBatch):
            self.physics.pull()
        arrived = np.zeros(B, dtype=bool)

        def at_holes() -> np.ndarray:
            for i, (data, qadr, dadr) in enumerate(stage):
                arrived[i] = not (
                    abs(data.qpos[qadr] - targets[i]) > 1e-4 or abs(data.qvel[dadr]) > 1e-3
                )
            return arrived

        n_settle = round(cfg.settle_s / dt)
        clamp = self.geometry.tilt_deg != 0.0  # a turned board's thrust pushes along the rail
        for wp in self.workpieces if clamp else ():
            wp.clamp_stage(False)
        ticks = self.diagram.settle(
            self.q_start, n_settle, at_holes, n_settle + round(cfg.stage_move_max_s / dt)
        )
        for wp in self.workpieces if clamp else ():
            wp.clamp_stage(True)
        if ticks is None:
            late = [holes[i] for i in range(B) if not arrived[i]]
            raise ConfigError(
                f"the stage did not reach hole {late[0]} within stage_move_max_s = "
                f"{cfg.stage_move_max_s} s"
            )
        for i in range(B):
            mm = abs(targets[i] - froms[i]) * 1e3
            if mm > 1e-6:
                data = {"hole": holes[i], "distance_mm": mm, "duration_s": int(ticks[i]) * dt}
                self._events[i].append(Event(0.0, EventKind.STAGE_MOVED, data))

    def _tilt_board(
        self, model: mujoco.MjModel, data: mujoco.MjData, wp: Workpiece, hole: int
    ) -> None:
        """The board turned by ``board_tilt_deg`` about base z through ``hole``'s point on its
        front face (the stage brings that point in front of the bit), its faces at rest."""
        tilt = self.geometry.tilt_deg
        if tilt == 0.0:
            return
        R = rotation_z(tilt)
        c = self.models[0].body_pos[wp.face_bodies[hole]]  # the face's front, board frame
        model.body_pos[self.board_body] = self._board_pos0 + c - R @ c
        mujoco.mju_mat2Quat(model.body_quat[self.board_body], R.ravel())
        # turned, the faces' axes have a component along the stage's rail: a drilled face ringing
        # from qpos 0 (the reset) would shake the stage and the face to drill (docs/workpiece.md)
        wp.rest_faces(data)

    def _outcome(self, i: int, hole: int, human: Human) -> TrialOutcome | SimulationError:
        """Trial ``i``'s outcome as it ends (a SimulationError to raise: non-finite)."""
        rec, spec, safety, pair = self.recorder, self.controller, self.diagram.safety, self.pairs[i]
        axes = {s: rec.series(s)[:, i].copy() for s in AXIS_SIGNALS if s in rec.names}
        log = TrialLog(
            np.column_stack([rec.series(s)[:, i].astype(float) for s in SIGNALS]),
            rec.series("q_target")[:, i].copy(),
            rec.series("q_meas")[:, i].copy(),
            rec.series("qpos")[:, i].copy(),
            tuple(sorted(self._events[i], key=lambda e: e.t)),
            types.MappingProxyType(axes),
        )
        keep = [j for j, s in enumerate(SIGNALS) if s != "x_plan"]
        if not (np.all(np.isfinite(log.data[:, keep])) and np.all(np.isfinite(log.qpos))):
            return SimulationError(
                f"the trial's state went non-finite (m = {pair.m:g}, b = {pair.b:g})"
            )
        stop = safety.stops[i]
        wp = self.workpieces[i]
        self.stage_ys[i] = float(self.sims[i].data.qpos[wp.stage_qadr])
        return TrialOutcome(
            log=log,
            completed=stop is None and human.phase == Phase.DONE,
            stop=stop,
            stop_time=None if stop is None else float(safety.stop_time[i]),
            final_depth=float(wp.depth[hole]),
            target_depth=self.humans[i].target_depth_m,
            hole=hole,
            rate_hz=spec.admittance_rate_hz,
            faults=self.faults,
            fault_counts=self._fault_counts(i),
            force_filter_cutoff_hz=spec.filter_cutoff_hz,
            geometry=self.geometry,
            approach_gap_m=self.humans[i].approach_gap_m,
        )

    def _fault_counts(self, i: int) -> tuple[tuple[str, int], ...]:
        out: list[tuple[str, int]] = []
        sf, cf = self.diagram.sensor_faults, self.diagram.command_faults
        if sf.faults is not None:
            inj = sf.channels[i]
            out += [("spikes", inj.n_spikes), ("dropouts", inj.n_dropouts)]
        if cf.faults is not None:
            ch = cf.channels[i]
            out += [("lost_packets", ch.n_lost), ("stale_packets", ch.n_stale)]
        return tuple(out)


class DrillingTrial(TrialBatch):
    """One trial (a :class:`TrialBatch` of one) on its own copy of the scene, its diagram built
    once; ``schedule``: a variable admittance whose first mode replaces ``pair``; ``guide``: the
    hand-guiding task."""

    def __init__(
        self,
        robot: RobotModel,
        pair: AdmittancePair,
        human: HumanParams,
        material: Material,
        config: TrialConfig,
        controller: ControllerSpec | None = None,
        faults: FaultConfig | None = None,
        schedule: Schedule | None = None,
        guide: GuideConfig | None = None,
    ):
        super().__init__(
            robot, [pair], [human], [material], config, controller, faults, schedule, guide
        )
        self.model, self.workpiece, self.sim = self.models[0], self.workpieces[0], self.sims[0]

    def run(self, hole: int, rng: np.random.Generator) -> TrialOutcome:
        """One trial at ``hole`` (the stage moves the board there first); SimulationError: the
        state went non-finite."""
        return self.run_all([hole], [rng])[0]
