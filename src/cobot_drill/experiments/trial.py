"""One collaborative drilling trial: the paper's admittance loop around the simulated iiwa, the
operator and the board as its world; logged per sample: :data:`SIGNALS` (E_h = ∫ F_h v dt, the
display's depth: docs/episodes.md, "Trials")."""

from __future__ import annotations

import dataclasses
import enum
import types

import mujoco
import numpy as np

from cobot_drill import constants as C
from cobot_drill.analysis.switching import Schedule
from cobot_drill.config import check_params, load_sectioned, load_toml, param, toml_source
from cobot_drill.control.admittance import AdmittancePair
from cobot_drill.control.jpc import JointPositionController, load_joint_dynamics
from cobot_drill.control.safety import (
    SafetyLimits,
    Stop,
    StopReason,
    check_limits_within_the_arm,
)
from cobot_drill.control.spec import ControllerSpec, load_controller_spec
from cobot_drill.errors import ConfigError, SimulationError
from cobot_drill.loop.blocks import Recorder
from cobot_drill.loop.diagram import Controller, Diagram
from cobot_drill.loop.events import Event, EventKind
from cobot_drill.loop.scheduler import Block, Bus, Rate
from cobot_drill.loop.world_blocks import Board, Operator
from cobot_drill.model.kinematics import Kinematics
from cobot_drill.model.robot import RobotModel
from cobot_drill.world.excitation import DensityProfile, SpindleParams
from cobot_drill.world.faults import FaultConfig
from cobot_drill.world.human import Human, HumanParams, Phase, set_hand_mass
from cobot_drill.world.sim import ArmSimulator
from cobot_drill.world.workpiece import Material, Workpiece


class TrialPhase(enum.IntEnum):
    """Phase of the task as the system sees it (logged)."""

    DRIVING = 0
    PENETRATION = 1
    WITHDRAWAL = 2
    STOPPED = 3


#: The display's touch-off: the board's force estimate F_h - F_int beyond which the bit is taken to
#: touch the board [N] (above the tool's inertial force in driving, ~0.2 N), within this distance
#: of the board's nominal front face [m].
TOUCH_FORCE_N = 1.0
TOUCH_WINDOW_M = 0.002
#: Corner of the first-order low-pass on the display's board-force estimate [Hz] (the controller's
#: force filter H has its corner at 5 Hz too).
DISPLAY_FORCE_CUTOFF_HZ = 5.0


@dataclasses.dataclass(frozen=True)
class TrialConfig:
    """Trial settings (``scenarios/trial.toml`` ``[trial]`` and ``[safety]``); the controller's
    rates and filter are the :class:`~cobot_drill.control.spec.ControllerSpec`'s."""

    settle_s: float = param(0.3, lo=0.01, hi=5.0, unit="s")
    max_duration_s: float = param(25.0, lo=0.1, hi=600.0, unit="s")
    hold_after_stop_s: float = param(0.3, lo=0.0, hi=5.0, unit="s")
    stop_ramp_s: float = param(0.1, lo=0.0, hi=2.0, unit="s")
    stage_move_max_s: float = param(3.0, lo=0.1, hi=30.0, unit="s")
    material: str = "strand_board"
    display_depth: str = param("compensated", choices=("compensated", "tip_travel", "hole"))
    safety: SafetyLimits = dataclasses.field(default_factory=SafetyLimits)
    spindle: SpindleParams = dataclasses.field(default_factory=SpindleParams)

    def __post_init__(self) -> None:
        check_params(self)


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

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[:, list(SIGNALS).index(name)]

    def as_dict(self) -> dict[str, np.ndarray]:
        out = {name: self.data[:, i] for i, name in enumerate(SIGNALS)}
        out["q_ref"] = self.q_ref
        out["q"] = self.q
        out["qpos"] = self.qpos
        return out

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

    @property
    def safety_stop(self) -> StopReason | None:
        return None if self.stop is None else self.stop.reason


_DONE = int(Phase.DONE)


def start_configuration(kin: Kinematics) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(q_start, p_tcp_start, R_tcp)``: the tip ``DRIVE_DISTANCE_M`` behind its nominal
    position, the orientation kept."""
    robot = kin.robot
    p_nom, R = kin.fk(robot.q_nom, robot.tcp_site)
    p0 = p_nom.copy()
    p0[robot.drilling_axis] -= C.DRIVE_DISTANCE_M
    return kin.ik(p0, R, robot.q_nom, robot.tcp_site), p0, R


#: A phase code of the log -> the phase's name (a schedule's phase rule).
_PHASE_NAMES = types.MappingProxyType({int(p): p.name.lower() for p in TrialPhase})


class AdmittanceSchedule(Block):
    """A variable admittance (:class:`~cobot_drill.analysis.switching.Schedule`) after the
    admittance: the mode from F_filt [N], the phase and the dwell time, taken by the admittance at
    the next sample; ``admittance_mode`` (its state) is the index, 0 without a schedule."""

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
            self.emit(Event(k * self.dt, EventKind.ADMITTANCE_MODE, data))
        self.admittance_mode[0] = float(self.mode)


class TrialTask(Block):
    """The task as the system sees it, once per sample (one arm): the AR display's values, the
    phase, the operator's effort E_h, the events, and when the trial is over (units:
    :data:`SIGNALS`)."""

    rate = Rate.SAMPLE
    inputs = ("x", "v", "F_h", "F_int", "stopped", "human_phase", "target_reached", "tau_abs")
    outputs = (
        "t", "depth", "tip_depth", "display_depth", "distance", "F_contact", "in_contact", "E_h",
        "phase", "saturated",
    )  # fmt: skip

    def __init__(
        self,
        workpiece: Workpiece,
        data: mujoco.MjData,
        tau_max: np.ndarray,
        dt: float,
        hold_after_stop_s: float,
        emit,
        display: str = "compensated",
    ):
        self.wp, self.data = workpiece, data
        self.x_surface = 0.0  # the board's front face along the axis [m], set per run
        self.display = {"compensated": 0, "tip_travel": 1, "hole": 2}[display]
        self.inv_k_e = 1.0 / workpiece.material.k_e
        tau = 1.0 / (2.0 * np.pi * DISPLAY_FORCE_CUTOFF_HZ)
        self.alpha = float(dt) / (tau + float(dt))
        self.tau_max = np.asarray(tau_max)
        self.dt, self.hold_s = float(dt), float(hold_after_stop_s)
        self.emit = emit

    def connect(self, bus: Bus) -> None:
        for name in self.inputs:
            setattr(self, f"_{name}", bus[name])

    def declare(self, bus: Bus) -> None:
        for name in self.outputs:
            dtype = bool if name in ("in_contact", "saturated") else float
            setattr(self, name, bus.add(name, dtype=dtype))

    def reset(self) -> None:
        self.E_h[0] = 0.0
        self._phase = TrialPhase.DRIVING  # the phase, kept here as the member it is
        self.phase[0] = self._phase
        self._tau_over = np.zeros(self._tau_abs.shape, dtype=bool)
        self._tau_max_b = np.broadcast_to(self.tau_max, self._tau_abs.shape).copy()
        self.contact_seen = False
        self.x_touch: float | None = None  # the display's surface, found at touch-off [m]
        self.F_board_lp = 0.0
        self._F_b1 = self._F_b2 = 0.0  # the last two samples of F_board, for the median
        self.broke = False
        self.stop_k: int | None = None

    def update(self, k: int, j: int) -> None:
        t = k * self.dt
        x, wp, xs = self._x.item(0), self.wp, self.x_surface
        self.t[0] = t
        self.depth[0] = hole = wp.depth.item(wp.active)
        self.tip_depth[0] = travel = max(0.0, x - xs)
        if self.display == 0:  # travel from touch-off minus the board's give
            F_0, F_1, F_2 = self._F_h.item(0) - self._F_int.item(0), self._F_b1, self._F_b2
            self._F_b1, self._F_b2 = F_0, F_1
            F_b = max(min(F_0, F_1), min(max(F_0, F_1), F_2))  # median of three
            self.F_board_lp = F_lp = self.F_board_lp + self.alpha * (F_b - self.F_board_lp)
            if self.x_touch is None:
                if F_b > TOUCH_FORCE_N and x >= xs - TOUCH_WINDOW_M:
                    self.x_touch = x - F_b * self.inv_k_e
                self.display_depth[0] = 0.0
            else:
                shown = x - self.x_touch - F_lp * self.inv_k_e
                self.display_depth[0] = shown if shown > 0.0 else 0.0
        else:
            self.display_depth[0] = travel if self.display == 1 else hole
        self.distance[0] = max(0.0, xs - x)
        self.in_contact[0] = x >= xs - 2e-4
        F_c = wp.contact_force(self.data)
        self.F_contact[0] = F_c
        self.E_h[0] = self.E_h.item(0) + self._F_h.item(0) * self._v.item(0) * self.dt
        np.greater(self._tau_abs, self._tau_max_b, self._tau_over)
        self.saturated[0] = np.count_nonzero(self._tau_over) > 0
        phase = self._phase
        if self._stopped.item(0) and phase is not TrialPhase.STOPPED:
            phase = TrialPhase.STOPPED
            self.stop_k = k
        if self._target_reached.item(0) and phase is TrialPhase.PENETRATION:
            phase = TrialPhase.WITHDRAWAL
            self.emit(Event(t, EventKind.TARGET_REACHED))
        if not self.contact_seen and F_c > 0.5:
            self.contact_seen = True
            if phase is TrialPhase.DRIVING:
                phase = TrialPhase.PENETRATION
            self.emit(Event(t, EventKind.CONTACT))
        if not self.broke and wp.broke_through[wp.active]:
            self.broke = True
            self.emit(Event(t, EventKind.BREAK_THROUGH, {"hole": wp.active}))
        if phase is not self._phase:
            self._phase = phase
            self.phase[0] = phase

    def finished(self, k: int) -> bool:
        """The trial is over: the operator is done, or the hold after a safety stop has passed."""
        if self.stop_k is not None and (k - self.stop_k) * self.dt >= self.hold_s:
            return True
        if self._human_phase.item(0) == _DONE:
            self.emit(Event(k * self.dt, EventKind.COMPLETE))
            return True
        return False


class DrillingTrial:
    """Runs trials on its own copy of the scene (material and hand mass set on the copy), its
    diagram built once; ``schedule``: a variable admittance whose first mode replaces ``pair``
    (check it first, :func:`~cobot_drill.analysis.switching.require_stable`)."""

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
    ):
        model = robot.new_scene_model()  # private copy
        self.robot = dataclasses.replace(robot, mj_model=model)
        self.model = model
        self.schedule = schedule
        if schedule is not None:  # the admittance starts in the schedule's first mode
            first = schedule.modes[0]
            pair = AdmittancePair(first.m_kg, first.b_N_s_per_m)
        self.pair = pair
        self.human_params = human
        self.config = config
        self.controller = controller or load_controller_spec()
        self.faults = faults if faults is not None and faults.active else None
        self.kin = Kinematics(self.robot)
        self.workpiece = Workpiece(model, material)
        dyn = load_joint_dynamics(robot.joint_dynamics, robot.n_joints)
        self.jpc = JointPositionController(self.robot, dyn)
        self.sim = ArmSimulator(self.robot, self.jpc)
        self.q_start, self.p_start, self.R_tcp = start_configuration(self.kin)
        check_limits_within_the_arm(
            config.safety, self.kin.jacobian(self.q_start, self.robot.tcp_site),
            self.robot.drilling_axis, self.robot.tau_max, self.robot.qd_max,
            f"at the trial's start pose ({robot.name})",
        )  # fmt: skip
        self.hand_body = model.body(C.BODY_HAND).id
        self.board_site = model.site(C.SITE_BOARD_FRONT).id
        self.x_surface = 0.0  # board front face along the axis [m], read after the stage moved
        self.stage_y: float | None = None  # stage position at the end of the last trial [m]

        self._events: list[Event] = []  # the current run's
        self.diagram = self._diagram()

    @property
    def rate_hz(self) -> float:
        return self.controller.admittance_rate_hz

    def _diagram(self) -> Diagram:
        cfg, spec, ax, emit = (
            self.config,
            self.controller,
            self.robot.drilling_axis,
            self._events.append,
        )
        dt_t = self.jpc.dt
        self.task = TrialTask(
            self.workpiece,
            self.sim.data,
            self.robot.tau_max,
            spec.dt_s,
            cfg.hold_after_stop_s,
            emit,
            cfg.display_depth,
        )
        self.scheduled = AdmittanceSchedule(self.schedule, spec.dt_s, emit)
        self.operator = Operator(
            self.model, self.sim.data, ax, dt_t, spec.dt_s, self.human_params.m_h, emit
        )
        self.board = Board(self.workpiece, self.sim.data, dt_t, ax, cfg.spindle)
        n_max = round(cfg.max_duration_s / spec.dt_s)
        self.recorder = Recorder((*SIGNALS, "q_target", "q_meas", "qpos"), n_max)

        def on_stop(i: int, stop: Stop, t: float) -> None:
            emit(
                Event(
                    t, EventKind.SAFETY_STOP, {"reason": stop.reason.value, "detail": stop.detail}
                )
            )

        ctrl = Controller(
            spec,
            self.kin,
            self.p_start,
            self.R_tcp,
            [self.pair],
            cfg.safety,
            self.scheduled.pairs,
            on_stop,
            stop_ramp_s=cfg.stop_ramp_s,
            faults=self.faults,
        )
        return Diagram(
            self.sim,
            self.jpc,
            controller=ctrl,
            world=[self.operator, self.board],
            observers=[self.task, self.scheduled],
            recorder=self.recorder,
            wrenches={"w_hand": self.hand_body, "w_faces": self.board.bodies},
        )

    def run(self, hole: int, rng: np.random.Generator) -> TrialOutcome:
        """One trial at ``hole`` (the stage moves the board there first); SimulationError: the
        state went non-finite."""
        events, data, ax = self._events, self.sim.data, self.robot.drilling_axis
        events.clear()
        self._settle(hole)
        self.x_surface = self.task.x_surface = float(data.site_xpos[self.board_site][ax])
        human = Human(self.human_params, self.jpc.dt, rng)
        x_h = float(data.site_xpos[self.model.site(C.SITE_FT_H).id][ax])
        x_tip = float(data.site_xpos[self.model.site(self.robot.tcp_site).id][ax])
        human.reset(x_h, self.x_surface + (x_h - x_tip))
        human.prepare_tremor(round(self.config.max_duration_s / self.jpc.dt) + 1)
        exc_rng, fault_rng = rng.spawn(2)
        mat = self.workpiece.material
        self.workpiece.set_density(
            DensityProfile.draw(mat.density_std, mat.density_corr_length_m, mat.thickness, exc_rng)
        )
        self.board.phase = float(exc_rng.uniform(0.0, 2.0 * np.pi))
        self.operator.use(human)
        self.diagram.seed([fault_rng], self.q_start)
        self.diagram.start(self.q_start)
        events.append(Event(0.0, EventKind.DRIVING))
        self.diagram.run(self.recorder.n_max, self.task.finished)
        return self._outcome(hole, human)

    def _settle(self, hole: int) -> None:
        """Hold the start pose with the hand's weight supported while the stage brings the hole."""
        cfg, sim, data, wp, model = self.config, self.sim, self.sim.data, self.workpiece, self.model
        sim.reset(self.q_start)
        if self.stage_y is None:  # the first trial: the board is already in place
            wp.select_hole(data, hole, teleport=True)
        else:  # the stage slides the board from the last hole to this one (during the settle)
            data.qpos[wp.stage_qadr] = self.stage_y
            wp.select_hole(data, hole)
        set_hand_mass(model, self.hand_body, self.human_params.m_h)
        mujoco.mj_forward(model, data)
        dt = self.jpc.dt
        y_target, y_from = wp.stage_target(hole), float(data.qpos[wp.stage_qadr])
        stage_dof = model.jnt_dofadr[model.actuator_trnid[wp.stage_act, 0]]

        def arrived() -> bool:
            return not (
                abs(data.qpos[wp.stage_qadr] - y_target) > 1e-4 or abs(data.qvel[stage_dof]) > 1e-3
            )

        n_settle = round(cfg.settle_s / dt)
        n = self.diagram.settle(
            self.q_start, n_settle, arrived, n_settle + round(cfg.stage_move_max_s / dt)
        )
        if n is None:
            raise ConfigError(
                f"the stage did not reach hole {hole} within stage_move_max_s = "
                f"{cfg.stage_move_max_s} s"
            )
        slide_mm = abs(y_target - y_from) * 1e3
        if slide_mm > 1e-6:
            data_ev = {"hole": hole, "distance_mm": slide_mm, "duration_s": n * dt}
            self._events.append(Event(0.0, EventKind.STAGE_MOVED, data_ev))

    def _outcome(self, hole: int, human: Human) -> TrialOutcome:
        rec, spec, safety = self.recorder, self.controller, self.diagram.safety
        log = TrialLog(
            np.column_stack([rec.series(s)[:, 0].astype(float) for s in SIGNALS]),
            rec.series("q_target")[:, 0].copy(),
            rec.series("q_meas")[:, 0].copy(),
            rec.series("qpos")[:, 0].copy(),
            tuple(sorted(self._events, key=lambda e: e.t)),
        )
        keep = [i for i, s in enumerate(SIGNALS) if s != "x_plan"]
        if not (np.all(np.isfinite(log.data[:, keep])) and np.all(np.isfinite(log.qpos))):
            raise SimulationError(
                f"the trial's state went non-finite (m = {self.pair.m:g}, b = {self.pair.b:g})"
            )
        stop = safety.stops[0]
        self.stage_y = float(self.sim.data.qpos[self.workpiece.stage_qadr])
        return TrialOutcome(
            log=log,
            completed=stop is None and human.phase == Phase.DONE,
            stop=stop,
            stop_time=None if stop is None else float(safety.stop_time[0]),
            final_depth=float(self.workpiece.depth[hole]),
            target_depth=self.human_params.target_depth_m,
            hole=hole,
            rate_hz=spec.admittance_rate_hz,
            faults=self.faults,
            fault_counts=self._fault_counts(),
            force_filter_cutoff_hz=spec.filter_cutoff_hz,
        )

    def _fault_counts(self) -> tuple[tuple[str, int], ...]:
        out: list[tuple[str, int]] = []
        sf, cf = self.diagram.sensor_faults, self.diagram.command_faults
        if sf.faults is not None:
            inj = sf.injectors[0]
            out += [("spikes", inj.n_spikes), ("dropouts", inj.n_dropouts)]
        if cf.faults is not None:
            ch = cf.channels[0]
            out += [("lost_packets", ch.n_lost), ("stale_packets", ch.n_stale)]
        return tuple(out)
