"""Frequency response θ_i/θ_i^ref of one joint of the simulated arm by stepped sines and a
multisine (the paper's Identification Method). Methods: docs/identification.md."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import mujoco
import numpy as np
import pinocchio as pin

from cobot_drill import constants as C
from cobot_drill.config import DEFAULT_ROBOT, check_params, param
from cobot_drill.control.jpc import RATE_HZ, ControlMode, JointDynamics, JointPositionController
from cobot_drill.errors import InputError
from cobot_drill.loop.blocks import Recorder, ReferenceTable
from cobot_drill.loop.diagram import Diagram
from cobot_drill.loop.scheduler import Rate
from cobot_drill.loop.world_blocks import HeldWrench
from cobot_drill.model.robot import RobotModel
from cobot_drill.model.robots import RobotSpec, build_robot, load_named_robot
from cobot_drill.run.backends import Backend, ProcessBackend
from cobot_drill.run.quantities import (
    MULTISINE_BELOW,
    SWEEP_AMPLITUDE,
    SWEEP_FREQUENCIES,
    SWEEP_FREQUENCY,
    SWEEP_PERIODS,
    check_sweep_band,
    check_sweep_joints,
)
from cobot_drill.world.human import set_hand_mass
from cobot_drill.world.sim import ArmSimulator

#: Gravity along base z [m/s²] (the hand's weight is held).
_G = 9.81
#: A stepped sine's fade-in on elastic joints [periods] (SweepConfig.ramp_periods = None).
ELASTIC_RAMP_PERIODS = 2


class IdentificationError(InputError):
    """Bad sweep settings (frequencies, amplitude, joints), detected before anything runs."""


@dataclasses.dataclass(frozen=True)
class SweepConfig:
    """Settings of a sine sweep (roles: docs/identification.md): ``amplitude_deg`` the reference's
    peak; ``periods``, ``multisine_periods`` measured per run (their spread is the error), the
    ``settle_*`` ones discarded before; ``ramp_periods`` a stepped sine's fade-in (None: 2 on
    elastic joints, else 0); ``torque_fraction`` of the headroom (limit minus gravity at q0) a
    stepped sine may use (0: never lowered); ``workers`` 0: all."""

    joints: tuple[int, ...] = param([2, 4, 6], lo=1, hi=C.N_ARM)
    amplitude_deg: float = param(0.5, **SWEEP_AMPLITUDE.meta)
    fmin: float = param(0.01, **SWEEP_FREQUENCY.meta)
    fmax: float = param(20.0, **SWEEP_FREQUENCY.meta)
    nfreq: int = param(25, **SWEEP_FREQUENCIES.meta)
    periods: int = param(3, **SWEEP_PERIODS.meta)
    multisine_periods: int = param(2, **SWEEP_PERIODS.meta)
    settle_periods: int = param(1, lo=1, hi=50)
    settle_time_constants: float = param(5.0, lo=5.0, hi=100.0)
    ramp_periods: int | None = param(None, lo=0, hi=50)
    saturation_retries: int = param(2, lo=0, hi=5)
    multisine_below_hz: float = param(1.0, **MULTISINE_BELOW.meta)
    distortion_limit: float = param(0.05, lo=0.0, lo_open=True, hi=1.0)
    torque_fraction: float = param(0.5, lo=0.0, hi=1.0)
    workers: int = param(0, lo=0, hi=64)

    def __post_init__(self) -> None:
        try:
            check_sweep_joints(self.joints, C.N_ARM)
            for name in ("fmin", "fmax"):
                f = getattr(self, name)
                if not SWEEP_FREQUENCY.within(f):
                    raise InputError(
                        f"{name} = {f!r} Hz is outside {SWEEP_FREQUENCY.bounds} (1 kHz sampling)"
                    )
            check_sweep_band(self.fmin, self.fmax)
            if not SWEEP_AMPLITUDE.within(self.amplitude_deg):
                raise InputError(
                    f"amplitude_deg = {self.amplitude_deg!r} must be a positive number of degrees "
                    f"within {SWEEP_AMPLITUDE.bounds}"
                )
            if not SWEEP_FREQUENCIES.within(self.nfreq):
                raise InputError(f"nfreq = {self.nfreq} must be {SWEEP_FREQUENCIES.bounds}")
            if (min(self.periods, self.multisine_periods) < SWEEP_PERIODS.lo
                    or self.settle_periods < 1 or self.settle_time_constants < 5.0):  # fmt: skip
                raise InputError(
                    f"need periods and multisine_periods ≥ {SWEEP_PERIODS.lo}, settle_periods ≥ 1 "
                    f"and settle_time_constants ≥ 5, got {self.periods}, {self.multisine_periods}, "
                    f"{self.settle_periods}, {self.settle_time_constants}"
                )
        except InputError as exc:
            raise IdentificationError(str(exc)) from None
        check_params(self)  # the other ranges: ConfigError naming the field

    @property
    def amplitude_rad(self) -> float:
        return float(np.deg2rad(self.amplitude_deg))


@dataclasses.dataclass(frozen=True)
class SweepRig:
    """What the sweep runs on beyond a named robot: a definition changed in code (``spec``;
    None: the file), a payload the controller does not know (``hand_kg`` at the handle, its weight
    held; ``tool_extra_kg`` at the drill, not compensated), whether the bit meets the board."""

    spec: RobotSpec | None = None
    hand_kg: float = param(0.0, lo=0.0, hi=20.0, unit="kg")
    tool_extra_kg: float = param(0.0, lo=0.0, hi=20.0, unit="kg")
    contact: bool = True

    def __post_init__(self) -> None:
        check_params(self)

    @property
    def payload(self) -> bool:
        return self.hand_kg > 0.0 or self.tool_extra_kg > 0.0


@dataclasses.dataclass(frozen=True)
class Experiment:
    """One run: ``joint`` excited at lines n·f0 (f0 = 1000/period_samples Hz; stepped sine: one
    line) with ``amps``, ``phases`` [rad]; ``settle_samples`` (whole periods) discarded after a
    ``ramp_samples`` fade-in; ``retries`` at half the amplitude on torque saturation."""

    joint: int
    period_samples: int
    lines: tuple[int, ...]
    amps: tuple[float, ...]
    phases: tuple[float, ...]
    settle_samples: int
    periods: int
    kind: str
    ramp_samples: int = 0
    retries: int = 0

    @property
    def f0(self) -> float:
        return RATE_HZ / self.period_samples

    @property
    def n_samples(self) -> int:
        return self.ramp_samples + self.settle_samples + self.periods * self.period_samples

    @property
    def measure_start(self) -> int:
        """First sample of the measurement window."""
        return self.ramp_samples + self.settle_samples

    @property
    def sim_seconds(self) -> float:
        return self.n_samples / RATE_HZ

    def excitation(self, t: np.ndarray) -> np.ndarray:
        """Reference deviation δθ_ref(t) [rad]."""
        t = np.asarray(t, dtype=float)
        w = 2 * np.pi * self.f0 * np.asarray(self.lines, dtype=float)
        t_ramp = self.ramp_samples / RATE_HZ
        x = np.sin(np.outer(t - t_ramp, w) + np.asarray(self.phases)) @ np.asarray(self.amps)
        if self.ramp_samples:
            x *= 0.5 * (1.0 - np.cos(np.pi * np.clip(t / t_ramp, 0.0, 1.0)))
        return x


@dataclasses.dataclass(frozen=True, eq=False)
class ExperimentResult:
    """Measured lines of one :class:`Experiment`: ``H`` θ_i/θ_i^ref, ``H_std`` std over periods
    / √P; ``u``, ``y`` reference and response deviation at 1 kHz [rad] (``keep_series``, else
    None); ``H_link`` the elastic joints' link; ``amplitude_rad`` (lower after a saturated run)."""

    joint: int
    freqs_hz: np.ndarray
    H: np.ndarray
    H_std: np.ndarray
    distortion: np.ndarray
    saturated: bool
    sim_seconds: float
    wall_seconds: float
    u: np.ndarray | None = None
    y: np.ndarray | None = None
    H_link: np.ndarray | None = None
    amplitude_rad: float = float("nan")


@dataclasses.dataclass(frozen=True, eq=False)
class JointFRF:
    """Measured θ_i/θ_i^ref of one joint (all its experiments, sorted); ``flagged``: not to be
    fitted (saturated or distorted); ``H_link``: elastic joints' links."""

    joint: int
    freqs_hz: np.ndarray
    H: np.ndarray
    H_std: np.ndarray
    distortion: np.ndarray
    saturated: np.ndarray
    flagged: np.ndarray
    H_link: np.ndarray | None = None

    @property
    def mag_db(self) -> np.ndarray:
        return 20.0 * np.log10(np.abs(self.H))

    @property
    def phase_deg(self) -> np.ndarray:
        return np.degrees(np.unwrap(np.angle(self.H)))

    def flag_reasons(self, distortion_limit: float) -> list[str | None]:
        out: list[str | None] = []
        for s, d in zip(self.saturated, self.distortion, strict=True):
            why = ["torque saturation"] if s else []
            why += [f"harmonic distortion {100 * d:.1f} %"] if d > distortion_limit else []
            out.append(", ".join(why) or None)
        return out


@dataclasses.dataclass(frozen=True, eq=False)
class SweepResult:
    """All joints' measured responses and the cost of measuring them."""

    config: SweepConfig
    q0: np.ndarray
    frf: dict[int, JointFRF]
    sim_seconds: float
    wall_seconds: float
    experiments: tuple[Experiment, ...] = ()
    runs: tuple[ExperimentResult, ...] = ()  # per experiment, in plan order


def _odd_lines(targets: np.ndarray) -> list[int]:
    lines: list[int] = []
    for x in targets:
        n = max(1, 2 * round((x - 1) / 2) + 1)
        if lines and n <= lines[-1]:
            n = lines[-1] + 2
        lines.append(n)
    return lines


def _slowest_time_constant(
    dynamics: JointDynamics, joint: int, budget: TorqueBudget | None = None
) -> float:
    tf = dynamics.tf(joint)
    poles = np.roots([1.0, tf.a1, tf.a0])
    tau_prefilter = 1.0 / np.min(-poles.real)
    tau_servo = 1.0 / (dynamics.servo.zeta * dynamics.servo.omega)
    decay = None if budget is None else budget.link_decay_s
    tau_link = 0.0 if decay is None else float(decay[joint - 1])
    return float(max(tau_prefilter, tau_servo, tau_link))


@dataclasses.dataclass(frozen=True)
class TorqueBudget:
    """What the motors can spend at q0 (n,): ``inertia`` M_ii [kg·m²] (+ rotor), ``gravity``,
    ``tau_max`` [N·m]; elastic: ``link_decay_s`` 2 M_ii / D, (B, K, D) ``elastic``, full M."""

    inertia: np.ndarray
    gravity: np.ndarray
    tau_max: np.ndarray
    link_decay_s: np.ndarray | None = None
    elastic: np.ndarray | None = None
    mass_matrix: np.ndarray | None = None

    def impedance(self, joint: int, f_hz: float) -> np.ndarray:
        """|τ_k/θ_i| [N·m/rad] (n,) of every motor k, joint i moving at ``f_hz``, the others held:
        M_ii ω² rigid; elastic |B s² δ_ki + Z_ki(s)|, Z = S − S (M s² + S)⁻¹ S, S = D s + K."""
        i = joint - 1
        w = 2 * np.pi * f_hz
        out = np.zeros(self.inertia.size)
        if self.elastic is None:
            out[i] = self.inertia[i] * w * w
            return out
        B, K, D = self.elastic
        s = 1j * w
        Sd = np.diag(D * s + K)
        Z = Sd - Sd @ np.linalg.solve(self.mass_matrix * s * s + Sd, Sd)
        col = Z[:, i].copy()
        col[i] += B[i] * s * s
        return np.abs(col)


def torque_budget(robot: RobotModel, q0: np.ndarray, simulated: bool = False) -> TorqueBudget:
    """The :class:`TorqueBudget` of ``robot`` at ``q0``: Pinocchio's CRBA and gravity (the
    controller's model), or with ``simulated`` the simulation model's (a known payload)."""
    model = robot.pin_model
    data = model.createData()
    q0 = np.asarray(q0, dtype=float)
    M = pin.crba(model, data, q0)
    g = pin.computeGeneralizedGravity(model, data, q0)
    if simulated:
        m = robot.mj_model
        d = mujoco.MjData(m)
        robot.place(d, q0)
        mujoco.mj_forward(m, d)
        Mf = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, Mf)
        dofs = robot.arm_dof_adr
        M = Mf[np.ix_(dofs, dofs)]
        hand = m.body(C.BODY_HAND).id
        jacp = np.zeros((3, m.nv))
        mujoco.mj_jacBodyCom(m, d, jacp, None, hand)
        held = jacp[2, dofs] * m.body_mass[hand] * _G  # the hand's weight, held
        g = d.qfrc_bias[dofs] - held
    inertia = np.diag(M).copy()
    decay = elastic = Mfull = None
    p = robot.joint_physics
    if robot.elastic and p is not None:
        decay = 2.0 * inertia / np.maximum(p.damping, 1e-9)
        elastic = np.vstack([p.rotor_inertia, p.stiffness, p.damping])
        Mfull = np.triu(M) + np.triu(M, 1).T
        inertia = inertia + p.rotor_inertia
    return TorqueBudget(inertia, np.asarray(g).copy(), np.asarray(robot.tau_max), decay, elastic,
                        Mfull)  # fmt: skip


def torque_limited_amplitude(
    amplitude_rad: float, f_hz: float, joint: int, dynamics: JointDynamics,
    budget: TorqueBudget | None, fraction: float,
) -> float:  # fmt: skip
    """The stepped sine's amplitude [rad] at ``f_hz``: ``amplitude_rad``, or less where a motor's
    expected torque |τ_k/θ_i| A |T_i(j2πf)| exceeds ``fraction`` of its headroom
    tau_max − |g(q0)| (docs/identification.md)."""
    if budget is None or fraction == 0:
        return amplitude_rad
    headroom = np.maximum(0.0, budget.tau_max - np.abs(budget.gravity))
    need = budget.impedance(joint, f_hz) * abs(complex(dynamics.tf(joint).freqresp(f_hz)))
    ok = need > 0
    if not ok.any():
        return amplitude_rad
    return float(min(amplitude_rad, np.min(fraction * headroom[ok] / need[ok])))


def plan_experiments(
    config: SweepConfig,
    q0: np.ndarray,
    dynamics: JointDynamics,
    q_lower,
    q_upper,
    budget: TorqueBudget | None = None,
) -> list[Experiment]:
    """The runs of a sweep; IdentificationError if one would leave the joint limits."""
    A = config.amplitude_rad
    for j in config.joints:
        i = j - 1
        if q0[i] - A < q_lower[i] or q0[i] + A > q_upper[i]:
            raise IdentificationError(
                f"amplitude {config.amplitude_deg}° about q0[{j}] = {np.degrees(q0[i]):.3f}° "
                f"leaves joint {j}'s limits [{np.degrees(q_lower[i]):.3f}, "
                f"{np.degrees(q_upper[i]):.3f}]°; lower --amplitude-deg"
            )
    ramp = config.ramp_periods
    if ramp is None:
        ramp = ELASTIC_RAMP_PERIODS if budget is not None and budget.elastic is not None else 0
    targets = np.geomspace(config.fmin, config.fmax, config.nfreq)
    low = targets[targets < config.multisine_below_hz]
    high = targets[targets >= config.multisine_below_hz]
    exps: list[Experiment] = []
    for j in config.joints:
        tau = _slowest_time_constant(dynamics, j, budget)

        def settle(f: float, tau=tau) -> int:  # ≥ settle_periods, ≥ settle_time_constants τ
            return max(config.settle_periods, int(np.ceil(config.settle_time_constants * tau * f)))

        if low.size:
            N0 = round(RATE_HZ / config.fmin)
            f0 = RATE_HZ / N0
            lines = _odd_lines(low / f0)
            k = np.arange(len(lines))
            phases = -np.pi * k * (k + 1) / len(lines) + np.pi / 2  # Schroeder (cosine → sine)
            t = np.arange(N0) / RATE_HZ
            unit = Experiment(j, N0, tuple(lines), (1.0,) * len(lines), tuple(phases), 0, 1, "")
            amps = (A / np.max(np.abs(unit.excitation(t))),) * len(lines)
            exps.append(Experiment(j, N0, unit.lines, amps, unit.phases, N0 * settle(f0),
                                   config.multisine_periods, "multisine",
                                   ramp_samples=N0 // 10))  # fmt: skip
        for f in high:
            Np = max(3, round(RATE_HZ / f))
            fa = RATE_HZ / Np
            Af = torque_limited_amplitude(A, fa, j, dynamics, budget, config.torque_fraction)
            exps.append(Experiment(j, Np, (1,), (Af,), (0.0,), settle(fa) * Np, config.periods,
                                   "sine", ramp_samples=ramp * Np,
                                   retries=config.saturation_retries))  # fmt: skip
    return exps


def analyse(exp: Experiment, y: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, ...]:
    """DFT over whole periods: (freqs, H, H_std, distortion) of the measured window's joint
    deviation ``y`` over the reference deviation ``u`` [rad] (periods·N samples)."""
    P, N = exp.periods, exp.period_samples
    Y = np.fft.rfft(y.reshape(P, N), axis=1)
    U = np.fft.rfft(u.reshape(P, N), axis=1)
    lines = np.asarray(exp.lines)
    Hp = Y[:, lines] / U[:, lines]
    Ysum, Usum = Y.sum(axis=0), U.sum(axis=0)
    H = Ysum[lines] / Usum[lines]
    spread = np.sqrt(np.sum(np.abs(Hp - Hp.mean(axis=0)) ** 2, axis=0) / (P - 1))
    H_std = spread / np.sqrt(P)
    excited = set(exp.lines)
    dist = np.zeros(len(lines))
    for k, n in enumerate(exp.lines):  # the harmonics 2n, 3n that are not excited themselves
        acc = sum(
            abs(Ysum[h * n]) ** 2 for h in (2, 3) if h * n < Ysum.size and h * n not in excited
        )
        dist[k] = np.sqrt(acc) / abs(Ysum[n])
    return exp.f0 * lines, H, H_std, dist


_WORKER: dict = {}


def _rig_robot(
    robot_name: str, rig: SweepRig | None, robot: RobotModel | None = None
) -> RobotModel:
    """``robot`` (None: the rig's definition, else ``robot_name``'s) with the rig's payload on a
    private copy of its scene (the controller's model unchanged)."""
    if robot is None:
        robots, spec = _WORKER.setdefault("robots", {}), None if rig is None else rig.spec
        key = (robot_name, spec)
        if key not in robots:
            robots[key] = load_named_robot(robot_name) if spec is None else build_robot(spec)
        robot = robots[key]
    if rig is None or not (rig.payload or not rig.contact):
        return robot
    model = robot.new_scene_model()
    if not rig.contact:
        g = model.geom(C.GEOM_BIT_TIP).id
        model.geom_contype[g] = 0
        model.geom_conaffinity[g] = 0
    if rig.hand_kg > 0.0:
        set_hand_mass(model, model.body(C.BODY_HAND).id, rig.hand_kg)
    if rig.tool_extra_kg > 0.0:
        b = model.body(C.BODY_DRILL).id
        m0 = float(model.body_mass[b])
        model.body_inertia[b] *= (m0 + rig.tool_extra_kg) / m0
        model.body_mass[b] = m0 + rig.tool_extra_kg
    return dataclasses.replace(robot, mj_model=model)


@dataclasses.dataclass(frozen=True, eq=False)
class SweepArm:
    """Where an experiment runs: from rest at ``q0`` [rad], the JPC of ``dynamics``."""

    q0: np.ndarray
    dynamics: JointDynamics
    mode: str = "computed_torque"
    robot_name: str = DEFAULT_ROBOT
    rig: SweepRig | None = None
    robot: RobotModel | None = None  # a model built in code (None: robot_name's or rig.spec's)


def _worker_sim(arm: SweepArm):
    key = (arm.dynamics, arm.mode, arm.robot_name, arm.rig, arm.robot)
    if _WORKER.get("key") != key:
        robot = _rig_robot(arm.robot_name, arm.rig, arm.robot)
        jpc = JointPositionController(robot, arm.dynamics, arm.mode)
        _WORKER.update(key=key, sim=ArmSimulator(robot, jpc, poses=False))
    return _WORKER["sim"]


def simulate_experiment(
    exp: Experiment, arm: SweepArm
) -> tuple[np.ndarray, np.ndarray, bool] | tuple[np.ndarray, np.ndarray, bool, np.ndarray]:
    """``(du, y, saturated)``: one experiment on ``arm``, the excited joint's reference and
    response deviation at 1 kHz [rad] and any torque saturation; elastic: also the link's."""
    sim = _worker_sim(arm)
    robot, i, q0, rig = sim.robot, exp.joint - 1, arm.q0, arm.rig
    sim.reset(q0)
    du = exp.excitation(np.arange(exp.n_samples) / RATE_HZ)
    ref = np.tile(q0, (exp.n_samples, 1))
    ref[:, i] += du
    world, wrenches = [], None
    if rig is not None and rig.hand_kg > 0.0:
        world = [HeldWrench("w_hand", [0.0, 0.0, rig.hand_kg * _G, 0.0, 0.0, 0.0])]
        wrenches = {"w_hand": sim.model.body(C.BODY_HAND).id}
    names = ("q_meas", "tau_abs", *(("qpos",) if robot.elastic else ()))
    rec = Recorder(names, exp.n_samples, Rate.TICK)
    loop = Diagram(
        sim, sim.jpc, reference=ReferenceTable(ref), world=world, recorder=rec, wrenches=wrenches
    )
    loop.start(q0)
    loop.run(exp.n_samples)
    y = rec.series("q_meas")[:, 0, i]
    sat = bool(np.any(rec.series("tau_abs") > sim.jpc.tau_max))
    if robot.elastic:
        return du, y - q0[i], sat, rec.series("qpos")[:, 0, robot.arm_qpos_adr[i]] - q0[i]
    return du, y - q0[i], sat


def run_experiment_task(task: tuple, threads: int) -> ExperimentResult:
    """A runner task: (experiment, arm, keep_series) measured; saturated sines at half amplitude."""
    exp, arm, keep_series = task
    t0 = time.perf_counter()
    out = simulate_experiment(exp, arm)
    for _ in range(exp.retries if exp.kind == "sine" else 0):
        if not out[2]:
            break
        exp = dataclasses.replace(exp, amps=tuple(0.5 * a for a in exp.amps))
        out = simulate_experiment(exp, arm)
    du, y, saturated = out[:3]
    s = exp.measure_start
    freqs, H, H_std, dist = analyse(exp, y[s:], du[s:])
    H_link = analyse(exp, out[3][s:], du[s:])[1] if len(out) > 3 else None
    return ExperimentResult(
        joint=exp.joint,
        freqs_hz=freqs,
        H=H,
        H_std=H_std,
        distortion=dist,
        saturated=saturated,
        sim_seconds=exp.sim_seconds,
        wall_seconds=time.perf_counter() - t0,
        u=du if keep_series else None,
        y=y if keep_series else None,
        H_link=H_link,
        amplitude_rad=float(max(exp.amps)),
    )


def run_sweep(
    config: SweepConfig,
    dynamics: JointDynamics,
    q0: np.ndarray = C.THETA_NOM,
    *,
    mode: ControlMode | str = ControlMode.COMPUTED_TORQUE,
    q_lower: np.ndarray | None = None,
    q_upper: np.ndarray | None = None,
    progress: Callable[[str], None] | None = None,
    robot_name: str = DEFAULT_ROBOT,
    backend: Backend | None = None,
    keep_series: bool = False,
    rig: SweepRig | None = None,
    robot: RobotModel | None = None,
) -> SweepResult:
    """θ_i/θ_i^ref of every configured joint, the runs on ``backend`` (default: ``config.workers``
    processes, longest first); IdentificationError before any run.
    ``robot``: the model to sweep (None: ``robot_name``'s, or ``rig.spec``'s), sent to workers."""
    mode = ControlMode(mode).value
    q0 = np.asarray(q0, dtype=float)
    given = robot
    robot = _rig_robot(robot_name, None if rig is None else SweepRig(spec=rig.spec), given)
    if q_lower is None or q_upper is None:
        robot.check_configuration(q0)
        q_lower, q_upper = robot.q_lower, robot.q_upper
    payload = rig is not None and rig.payload
    budget = torque_budget(_rig_robot(robot_name, rig, given) if payload else robot, q0, payload)
    exps = plan_experiments(config, q0, dynamics, q_lower, q_upper, budget)
    order = sorted(range(len(exps)), key=lambda k: -exps[k].n_samples)
    if backend is None:
        backend = ProcessBackend(workers=config.workers)
    t_start = time.perf_counter()

    def tell(done: int, total: int) -> None:
        if progress is not None and (done == total or done % max(1, total // 5) == 0):
            progress(f"{done}/{total} runs measured, {time.perf_counter() - t_start:.1f} s elapsed")

    arm = SweepArm(q0, dynamics, mode, robot_name, rig, given)
    tasks = [(exps[k], arm, keep_series) for k in order]
    out = backend.map(run_experiment_task, tasks, tell)
    by_exp = dict(zip(order, out, strict=True))
    runs = tuple(by_exp[k] for k in range(len(exps)))
    frf = {}
    for j in config.joints:
        rs = [r for r in runs if r.joint == j]
        idx = np.argsort(np.concatenate([r.freqs_hz for r in rs]))

        def cat(field: str, rs=rs, idx=idx) -> np.ndarray:
            return np.concatenate([getattr(r, field) for r in rs])[idx]

        sat = np.concatenate([np.full(len(r.freqs_hz), r.saturated) for r in rs])[idx]
        dist = cat("distortion")
        H_link = cat("H_link") if all(r.H_link is not None for r in rs) else None
        frf[j] = JointFRF(
            joint=j,
            freqs_hz=cat("freqs_hz"),
            H=cat("H"),
            H_std=cat("H_std"),
            distortion=dist,
            saturated=sat,
            flagged=sat | (dist > config.distortion_limit),
            H_link=H_link,
        )
    return SweepResult(
        config=config,
        q0=q0.copy(),
        frf=frf,
        experiments=tuple(exps),
        runs=runs,
        sim_seconds=float(sum(e.sim_seconds for e in exps)),
        wall_seconds=time.perf_counter() - t_start,
    )
