"""G(s) = Σ k_i T_i(s) along the drilling axis at a named point (paper eq. for G = K_11), and the
robot as simulated (:func:`sim_loop`, :func:`arm_model`). Methods: docs/identification.md."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pinocchio as pin

from cobot_drill import constants as C
from cobot_drill.analysis.arm_model import ArmModel, JointTerms, reduced_compliance
from cobot_drill.analysis.loop import LoopTerms
from cobot_drill.analysis.models import ArmLoop, LoopModel, ScalarLoop
from cobot_drill.analysis.plant import Plant, combine_joints, paper_plant
from cobot_drill.analysis.settings import FilterSettings, Sampling
from cobot_drill.control.jpc import JointDynamics, JointPositionController, load_joint_dynamics
from cobot_drill.control.spec import ControllerSpec, load_controller_spec
from cobot_drill.errors import ConfigError
from cobot_drill.experiments.stiffness import contact_stiffness
from cobot_drill.model.kinematics import Kinematics
from cobot_drill.model.robot import RobotModel
from cobot_drill.model.robots import load_named_robot, robot_names


def jacobian_k(
    robot: RobotModel, q: np.ndarray | None = None, site: str | None = None
) -> np.ndarray:
    """The n k_i at ``q`` (default θ_nom) and ``site`` (default ``ref_site``) along the axis."""
    q = robot.q_nom if q is None else q
    site = robot.ref_site if site is None else site
    return Kinematics(robot).jacobian_coefficients(q, site=site, axis=robot.drilling_axis)


def plant_from_fits(
    tfs: dict[int, tuple[tuple[float, ...], tuple[float, ...]]],
    k_all: np.ndarray,
    source: str,
    site: str,
) -> Plant:
    """G = Σ k_i T_i of the given joints' T_i = (num, den) and the n k_i of :func:`jacobian_k`."""
    if not tfs:
        raise ConfigError("no joint transfer functions given")
    k = {j: float(k_all[j - 1]) for j in sorted(tfs)}
    num, den = combine_joints(tfs, k)
    return Plant(num=num, den=den, source=source, joints=dict(tfs), k=k, site=site)


def unmodelled_k(k_all: np.ndarray, joints: set[int] | dict) -> float:
    """Σ |k_i| of the joints not in ``joints`` (0 at θ_nom for joints 2, 4, 6 of the iiwa)."""
    return float(sum(abs(k_all[i]) for i in range(len(k_all)) if (i + 1) not in joints))


def configured_plant(
    robot: RobotModel, dynamics: JointDynamics, q: np.ndarray | None = None, site: str | None = None
) -> Plant:
    """The G the configured JPC is built to give: Σ k_i T_i of the reference dynamics over the
    joints that move ``site`` along the axis, at ``q`` (default θ_nom); no simulation."""
    q = robot.q_nom if q is None else q
    site = robot.ref_site if site is None else site
    k_all = jacobian_k(robot, q, site)
    moving = Kinematics(robot).moving_joints(q, site, robot.drilling_axis)
    joints = {j: (dynamics.tf(j).num, dynamics.tf(j).den) for j in moving}
    return plant_from_fits(joints, k_all, f"{robot.name}: configured T_i at {site}", site)


def _tool_bodies(m: mujoco.MjModel) -> list[int]:
    """The F/T adapter's subtree (adapter, drill, handle), the operator's hand excluded."""
    sensor, hand = m.body(C.BODY_FT_ADAPTER).id, m.body(C.BODY_HAND).id
    out = []
    for b in range(1, m.nbody):
        a = b
        while a not in (0, sensor):
            a = int(m.body_parentid[a])
        if a == sensor and b != hand:
            out.append(b)
    return out


def tool_mass_beyond_sensor(robot: RobotModel) -> float:
    """Mass [kg] of :func:`_tool_bodies`: MuJoCo's force sensor reads the force on them minus
    their inertia."""
    m = robot.mj_model
    return sum(float(m.body_mass[b]) for b in _tool_bodies(m))


def arm_mobility(robot: RobotModel, q: np.ndarray, site: str) -> np.ndarray:
    """J M⁻¹ Jᵀ, translational, at ``site`` [1/kg] (rigid joints)."""
    J = Kinematics(robot).jacobian(q, site)[:3]
    M = pin.crba(robot.pin_model, robot.pin_model.createData(), q)
    M = np.triu(M) + np.triu(M, 1).T
    return J @ np.linalg.solve(M, J.T)


def arm_compliance(
    robot: RobotModel, dynamics: JointDynamics, q: np.ndarray | None = None, site: str | None = None
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(num, den) of the JPC-held arm's compliance C(s) = X/F [m/N] along the axis at ``site``:
    c/(s² + Kd s + Kp), c = (J M⁻¹ Jᵀ)_aa (rigid ideal joints), else the multibody model's
    reduced to two modes and a constant (docs/identification.md)."""
    q = robot.q_nom if q is None else np.asarray(q, dtype=float)
    site = robot.tcp_site if site is None else site
    if robot.joint_physics is not None and not robot.joint_physics.ideal:
        return reduced_compliance(arm_model(robot, dynamics, q, site))
    a = robot.drilling_axis
    c = float(arm_mobility(robot, q, site)[a, a])
    s = dynamics.servo
    return (c,), (1.0, s.kd, s.kp)


@dataclasses.dataclass(frozen=True)
class SimPlantOptions:
    """Which assumptions of the paper to drop; each True keeps that part as simulated."""

    point: str = "control"  # where G is taken: the tool point (the iiwa's bit tip) or "paper"
    tool_mass: bool = True  # the tool's mass beyond the F_int sensor in the force path
    arm_compliance: bool = True  # the JPC-held arm's compliance in series with the environment
    multibody: bool = True  # the small-signal multibody arm, tool and hand, not scalar terms
    contact: bool = True  # the bit-board contact's own stiffness (MuJoCo's soft contact)
    board_mass: bool = True  # the board's cutting face moving with the tip (Z_e = k_e/s has none)
    sampled: bool = True  # the controller specification's sampled loop (else continuous)
    sensor_timing: bool = True  # sampled: the force read one physics substep before the sample
    operating_point_m: float = 0.0  # tip beyond nominal along the axis (a feed force's preload)
    delay_samples: int = 0  # extra delay in whole controller samples (with sampled)

    def __post_init__(self) -> None:
        if self.point not in ("control", "paper"):
            raise ConfigError(f"point = {self.point!r} is not one of 'control', 'paper'")
        if isinstance(self.delay_samples, bool) or not 0 <= int(self.delay_samples) <= 100:
            raise ConfigError(f"delay_samples = {self.delay_samples!r} must be in [0, 100]")
        if not (math.isfinite(self.operating_point_m) and abs(self.operating_point_m) <= 0.05):
            raise ConfigError(f"operating_point_m = {self.operating_point_m!r} must be in ±0.05 m")


#: The paper's analysis: G at the paper's point, no tool mass, a rigid arm, continuous time.
PAPER_ASSUMPTIONS = SimPlantOptions(
    point="paper", tool_mass=False, arm_compliance=False, multibody=False, contact=False,
    board_mass=False, sampled=False, sensor_timing=False,
)  # fmt: skip


def board_face_mass(robot: RobotModel) -> float:
    """Mass [kg] of the board's cutting face the bit touches (moves with the tip)."""
    m = robot.mj_model
    return float(m.body_mass[m.body(C.hole_face_body(0)).id])


def operating_point(
    robot: RobotModel, offset_m: float, q0: np.ndarray | None = None, direction=None
) -> np.ndarray:
    """θ [rad] with the tip ``offset_m`` [m] along the unit ``direction`` (default the drilling
    axis) from its position at ``q0`` (default θ_nom), orientation held, by IK from ``q0``."""
    q0 = np.asarray(robot.q_nom if q0 is None else q0, dtype=float)
    if offset_m == 0.0:
        return q0.copy()
    kin = Kinematics(robot)
    p, R = kin.fk(q0, robot.tcp_site)
    u = np.eye(3)[robot.drilling_axis] if direction is None else np.asarray(direction, dtype=float)
    return kin.ik(p + offset_m * u, R, q0, robot.tcp_site)


_CONTACT: dict[tuple[str, float], float] = {}


def _contact_stiffness(robot: RobotModel, k_e: float) -> float:
    """The bit-board contact's own stiffness [N/m], measured once per robot definition."""
    key = (robot.name, float(k_e))
    if key not in _CONTACT:
        base = load_named_robot(robot.name) if robot.name in robot_names() else robot
        _CONTACT[key] = contact_stiffness(base, k_e)
    return _CONTACT[key]


def sim_loop(
    robot: RobotModel,
    options: SimPlantOptions | None = None,
    controller: ControllerSpec | None = None,
    dynamics: JointDynamics | None = None,
    k_e: float = 16599.0,
    label: str = "",
    k_h_max: float = 401.0,
    q0: np.ndarray | None = None,
) -> LoopModel:
    """The loop model of ``robot`` as simulated at the pose ``q0`` [rad] (default θ_nom), the
    assumptions of ``options`` dropped (default all; :data:`PAPER_ASSUMPTIONS`: the paper's
    analysis); ``k_e`` [N/m] the board's for the contact's measurement, the hand
    min(``k_h_max``, k_eq) [N/m]."""
    o = options or SimPlantOptions()
    controller = controller or load_controller_spec()
    dynamics = dynamics or load_joint_dynamics(robot.joint_dynamics, robot.n_joints)
    q0 = np.asarray(robot.q_nom if q0 is None else q0, dtype=float)
    q = operating_point(robot, o.operating_point_m, q0)
    site = robot.tcp_site if o.point == "control" else robot.ref_site
    k_c = _contact_stiffness(robot, k_e) if o.contact else math.inf
    m_env = board_face_mass(robot) if o.board_mass else 0.0
    lag = float(robot.mj_model.opt.timestep) if o.sensor_timing else 0.0
    sampling = Sampling.of(controller, o.delay_samples, lag) if o.sampled else None
    filt = FilterSettings.of(controller)
    if o.multibody:
        if o.point != "control":
            raise ConfigError("the multibody model acts at the robot's tool point")
        arm = arm_model(robot, dynamics, q, site, contact_stiffness_n_per_m=k_c, env_mass_kg=m_env,
                        q_ctrl=q0, feed_force_N=k_e * o.operating_point_m)  # fmt: skip
        return ArmLoop(arm, filt, sampling, k_h_max=k_h_max, label=label)
    plant = configured_plant(robot, dynamics, q, site)
    terms = LoopTerms(
        m_tool_kg=tool_mass_beyond_sensor(robot) if o.tool_mass else 0.0,
        compliance=arm_compliance(robot, dynamics, q, site) if o.arm_compliance else None,
        contact_stiffness_n_per_m=k_c,
        m_env_kg=m_env,
    )
    return ScalarLoop(plant, terms, filt, sampling, label=label)


def episode_loop_at(
    robot: RobotModel,
    q0: np.ndarray | None = None,
    k_eq: float = 17000.0,
    preload_N: float = 20.0,
    k_h_max: float = 401.0,
    controller: ControllerSpec | None = None,
    dynamics: JointDynamics | None = None,
    label: str = "",
    delay_samples: int = 0,
) -> LoopModel:
    """The loop of ``robot`` as the contact episodes run it at ``q0`` (default θ_nom): the hand
    k_h = min(k_h_max, k_eq), the board k_eq − k_h (if any) with the bit pressed
    ``preload_N``/k_eq into it, ``delay_samples`` of command latency."""
    k_e = k_eq - min(k_h_max, k_eq)
    opts = SimPlantOptions(contact=k_e > 0, board_mass=k_e > 0, delay_samples=delay_samples,
                           operating_point_m=preload_N / k_eq if k_e > 0 else 0.0)  # fmt: skip
    return sim_loop(robot, opts, controller, dynamics, k_e=k_e if k_e > 0 else 16599.0,
                    label=label, k_h_max=k_h_max, q0=q0)  # fmt: skip


def paper_loop(controller: ControllerSpec | None = None, label: str = "paper") -> ScalarLoop:
    """The paper's analysis: the paper's published G, continuous time, the controller's H."""
    return ScalarLoop(paper_plant(), filt=FilterSettings.of(controller), label=label)


def simulation_steps(
    robot: RobotModel,
    preload_N: float = 20.0,
    k_eq: float = 17000.0,
    controller: ControllerSpec | None = None,
) -> list[LoopModel]:
    """The steps from the paper's analysis to the robot as simulated, one at a time."""
    controller = controller or load_controller_spec()
    o = dataclasses.replace(PAPER_ASSUMPTIONS, point="control")
    steps = [("G at the control point", o)]
    for label, change in (
        ("+ tool mass beyond the sensor", {"tool_mass": True}),
        ("+ arm compliance (scalar)", {"arm_compliance": True}),
        ("multibody arm, tool and hand", {"multibody": True}),
        ("+ contact stiffness", {"contact": True}),
        ("+ the board face's mass", {"board_mass": True}),
        (
            f"+ sampled loop ({controller.admittance_rate_hz:g} Hz, 1 kHz JPC, sensor timing)",
            {"sampled": True, "sensor_timing": True},
        ),
        ("+ operating point", {"operating_point_m": preload_N / k_eq}),
    ):
        o = dataclasses.replace(o, **change)
        steps.append((label, o))
    return [paper_loop(controller)] + [
        sim_loop(robot, opt, controller, label=label) for label, opt in steps
    ]


def arm_model(
    robot: RobotModel,
    dynamics: JointDynamics | None = None,
    q: np.ndarray | None = None,
    site: str | None = None,
    contact_stiffness_n_per_m: float = math.inf,
    env_mass_kg: float = 0.0,
    q_ctrl: np.ndarray | None = None,
    feed_force_N: float = 0.0,
) -> ArmModel:
    """The :class:`~cobot_drill.analysis.arm_model.ArmModel` of ``robot`` at ``q`` (default θ_nom),
    tip at ``site`` (default the tool point), read from the simulation (docs/identification.md);
    the JPC linearised at ``q_ctrl`` (default θ_nom); ``feed_force_N``: :func:`load_stiffness`'s."""
    dynamics = dynamics or load_joint_dynamics(robot.joint_dynamics, robot.n_joints)
    q = robot.q_nom if q is None else np.asarray(q, dtype=float)
    site = robot.tcp_site if site is None else site
    kin = Kinematics(robot)
    J_tip = kin.jacobian(q, site)
    J_hand = kin.jacobian(q, C.SITE_FT_H)
    M = pin.crba(robot.pin_model, robot.pin_model.createData(), q)
    M = np.triu(M) + np.triu(M, 1).T
    m = robot.mj_model
    d = mujoco.MjData(m)
    a = robot.drilling_axis
    sensed = sensed_rows(robot, q, d)[a]
    tf = np.array([[t.b1, t.b0, t.a1, t.a0] for t in dynamics.tfs])
    h = float(m.opt.timestep)
    jpc = JointPositionController(robot, dynamics)
    common = dict(
        M=M, J_tip=J_tip, J_hand=J_hand, sensed=sensed, u=np.linalg.pinv(J_tip)[:, a], tf=tf,
        kp=dynamics.servo.kp, kd=dynamics.servo.kd, axis=a,
        contact_stiffness_n_per_m=contact_stiffness_n_per_m, env_mass_kg=env_mass_kg, site=site,
        substep_s=h, substeps=round(jpc.dt / h),
    )  # fmt: skip
    if jpc.physics is None:
        return ArmModel(jpc_map=jpc.linear_map(), **common)
    q_ctrl = robot.q_nom if q_ctrl is None else np.asarray(q_ctrl, dtype=float)
    terms = joint_terms(robot, q, d, feed_force_N)
    return ArmModel(joints=terms, ctrl=jpc.small_signal(q_ctrl), **common)


def sensed_rows(robot: RobotModel, q: np.ndarray, data: mujoco.MjData | None = None) -> np.ndarray:
    """Σ m_b J_b over the tool's bodies beyond the F_int sensor (hand excluded), per base axis
    (3, n) [kg·m, kg] at ``q``; ``data`` is left placed at ``q``."""
    m = robot.mj_model
    d = mujoco.MjData(m) if data is None else data
    robot.place(d, q)
    mujoco.mj_forward(m, d)
    rows = np.zeros((3, robot.n_joints))
    jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    for b in _tool_bodies(m):
        if m.body_mass[b] == 0:
            continue
        mujoco.mj_jacBodyCom(m, d, jacp, jacr, b)
        rows += m.body_mass[b] * jacp[:, robot.arm_dof_adr]
    return rows


def load_stiffness(
    robot: RobotModel, q: np.ndarray, feed_force_N: float, eps_rad: float = 1e-6
) -> np.ndarray:
    """The feed force's stiffness −∂Q/∂q [N·m/rad] (n, n) at ``q``, Q = J_handᵀ f − J_bitᵀ f with
    f = ``feed_force_N`` along the axis at the hand's centre of mass and the bit tip sphere's
    centre (docs/identification.md; central differences of ``eps_rad``)."""
    n = robot.n_joints
    if feed_force_N == 0.0:
        return np.zeros((n, n))
    m = robot.mj_model
    d = mujoco.MjData(m)
    hand, tip = m.body(C.BODY_HAND).id, m.geom(C.GEOM_BIT_TIP).id
    f = np.zeros(3)
    f[robot.drilling_axis] = feed_force_N
    jac = np.zeros((3, m.nv))

    def Q(qk: np.ndarray) -> np.ndarray:
        robot.place(d, qk)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_jac(m, d, jac, None, d.xipos[hand], hand)
        out = jac.T @ f
        mujoco.mj_jac(m, d, jac, None, d.geom_xpos[tip], int(m.geom_bodyid[tip]))
        return (out - jac.T @ f)[robot.arm_dof_adr]

    q = np.asarray(q, dtype=float)
    K = np.zeros((n, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = eps_rad
        K[:, j] = -(Q(q + e) - Q(q - e)) / (2.0 * eps_rad)
    return 0.5 * (K + K.T)


def joint_terms(
    robot: RobotModel, q: np.ndarray, data: mujoco.MjData, feed_force_N: float = 0.0
) -> JointTerms:
    """The joints' :class:`JointTerms` at ``q`` as simulated, with the feed force's stiffness."""
    m = robot.mj_model
    G0 = np.asarray(pin.computeGeneralizedGravityDerivatives(
        robot.pin_model, robot.pin_model.createData(), np.asarray(q, dtype=float)))  # fmt: skip
    G0 = 0.5 * (G0 + G0.T)
    c_dof = m.dof_damping.copy()
    for i in range(m.nu):
        name = m.actuator(i).name
        if name.endswith("_friction") and m.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_JOINT:
            c_dof[m.jnt_dofadr[m.actuator_trnid[i, 0]]] += -m.actuator_biasprm[i, 2]
    c_link = c_dof[robot.arm_dof_adr]
    if not robot.elastic:
        return JointTerms(G0=G0, c_link=c_link)
    Mfull = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, data, Mfull)
    rot = robot.rotor_dof_adr
    names = [f"{j}_transmission" for j in robot.joint_names]
    tids = [m.tendon(t).id for t in names]
    return JointTerms(
        G0=G0, c_link=c_link, rotor_inertia=np.diag(Mfull)[rot].copy(),
        stiffness=m.tendon_stiffness[tids].copy(), damping=m.tendon_damping[tids].copy(),
        c_rotor=c_dof[rot], K_load=load_stiffness(robot, q, feed_force_N),
    )  # fmt: skip
