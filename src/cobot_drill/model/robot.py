"""The one robot model: MuJoCo compiles the MJCF, Pinocchio is built from the same MJCF with
MuJoCo's placements and inertias (docs/robot.md)."""

from __future__ import annotations

import copy
import dataclasses
import tempfile
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from cobot_drill import constants as C
from cobot_drill.config import check_params, param
from cobot_drill.errors import ConfigError, KinematicsError, ModelError
from cobot_drill.resources import models_dir


def _resolve(path: str | Path) -> Path:
    p = Path(path)
    if len(p.parts) == 1:  # a bare file name: a model of models/, whatever the working directory
        p = models_dir() / p
    if not p.is_file():
        raise ModelError(f"{p}: MJCF file not found")
    return p


def load_spec(path: str | Path) -> mujoco.MjSpec:
    """An MJCF file as an editable MjSpec; ModelError (file, MuJoCo's message) when bad."""
    p = _resolve(path)
    try:
        return mujoco.MjSpec.from_file(str(p))
    except Exception as exc:  # MuJoCo raises ValueError with its parser message
        raise ModelError(f"{p}: MuJoCo could not parse the model: {exc}") from None


def load_mujoco(path: str | Path = C.SCENE_FILE) -> mujoco.MjModel:
    """An MJCF file (default: the scene) compiled; ModelError (file, MuJoCo's message) when bad."""
    p = _resolve(path)
    try:
        return mujoco.MjModel.from_xml_path(str(p))
    except Exception as exc:
        raise ModelError(f"{p}: MuJoCo could not compile the model: {exc}") from None


def load_pinocchio(path: str | Path = C.ROBOT_FILE) -> pin.Model:
    """A Pinocchio model of the MJCF robot file (:func:`pinocchio_from_spec`)."""
    return pinocchio_from_spec(load_spec(path), str(path))


def pinocchio_from_spec(spec: mujoco.MjSpec, label: str) -> pin.Model:
    """Pinocchio model of ``spec``'s robot: structure from its XML, numbers from MuJoCo's;
    ModelError when unreadable."""
    try:
        xml = spec.to_xml()
        mj_model = spec.compile()
    except Exception as exc:
        raise ModelError(f"{label}: MuJoCo could not compile/flatten the model: {exc}") from None
    with tempfile.TemporaryDirectory() as tmp:
        flat = Path(tmp) / "flat_robot.xml"
        flat.write_text(xml)
        try:
            model = pin.buildModelFromMJCF(str(flat))
        except Exception as exc:
            raise ModelError(f"{label}: Pinocchio could not build the model: {exc}") from None
    _align(model, mj_model, label)
    return model


def _align(model: pin.Model, mj_model: mujoco.MjModel, label: str) -> None:
    """``model``'s joint, inertia and frame placements from MuJoCo at qpos0 (no rounding)."""
    d = mujoco.MjData(mj_model)
    mujoco.mj_kinematics(mj_model, d)  # qpos0: the zero configuration of hinge joints

    def pose(R: np.ndarray, p: np.ndarray) -> pin.SE3:
        return pin.SE3(np.array(R, dtype=float).reshape(3, 3), np.array(p, dtype=float))

    body_of_joint = {0: 0}  # pin joint id -> MuJoCo body id (universe -> world)
    for jid in range(1, model.njoints):
        name = model.names[jid]
        k = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if k < 0:
            raise ModelError(f"{label}: Pinocchio joint {name!r} has no MuJoCo joint")
        if np.any(mj_model.jnt_pos[k] != 0.0):
            raise ModelError(f"{label}: joint {name!r} has an offset pos; put it in its body")
        body_of_joint[jid] = int(mj_model.jnt_bodyid[k])
    oMi = {j: pose(d.xmat[b], d.xpos[b]) for j, b in body_of_joint.items()}
    for jid in range(1, model.njoints):
        model.jointPlacements[jid] = oMi[model.parents[jid]].actInv(oMi[jid])
    joint_of_body = {b: j for j, b in body_of_joint.items()}
    inertias = {j: pin.Inertia.Zero() for j in range(1, model.njoints)}
    for b in range(1, mj_model.nbody):
        a = b
        while a not in joint_of_body:  # nearest ancestor that carries a joint
            a = int(mj_model.body_parentid[a])
        j = joint_of_body[a]
        if j == 0 or mj_model.body_mass[b] == 0.0:
            continue
        R = oMi[j].rotation.T @ d.ximat[b].reshape(3, 3)
        c = oMi[j].actInv(d.xipos[b].copy())
        inertias[j] += pin.Inertia(
            float(mj_model.body_mass[b]), c, R @ np.diag(mj_model.body_inertia[b]) @ R.T
        )
    for j, inertia in inertias.items():
        model.inertias[j] = inertia
    poses = {
        pin.FrameType.OP_FRAME: (mujoco.mjtObj.mjOBJ_SITE, d.site_xmat, d.site_xpos),
        pin.FrameType.BODY: (mujoco.mjtObj.mjOBJ_BODY, d.xmat, d.xpos),
    }
    for frame in model.frames:
        obj, xmat, xpos = poses.get(frame.type, (None, None, None))
        i = -1 if obj is None else mujoco.mj_name2id(mj_model, obj, frame.name)
        if i >= 0:
            frame.placement = oMi[frame.parentJoint].actInv(pose(xmat[i], xpos[i]))


def name_id(model: mujoco.MjModel, obj: mujoco.mjtObj, name: str, kind: str) -> int:
    """MuJoCo id of a named object, or a ModelError listing the valid names."""
    i = mujoco.mj_name2id(model, obj, name)
    if i < 0:
        n = {
            mujoco.mjtObj.mjOBJ_SITE: model.nsite,
            mujoco.mjtObj.mjOBJ_JOINT: model.njnt,
            mujoco.mjtObj.mjOBJ_BODY: model.nbody,
            mujoco.mjtObj.mjOBJ_GEOM: model.ngeom,
            mujoco.mjtObj.mjOBJ_SENSOR: model.nsensor,
            mujoco.mjtObj.mjOBJ_ACTUATOR: model.nu,
        }[obj]
        names = [mujoco.mj_id2name(model, obj, k) for k in range(n)]
        valid = ", ".join(x for x in names if x)
        raise ModelError(f"unknown {kind} {name!r}; valid {kind}s: {valid}")
    return i


@dataclasses.dataclass(frozen=True)
class JointPhysicsSources:
    """Per quantity of :class:`JointPhysics`: a citation, or ``ASSUMPTION: ...`` and why."""

    coulomb: str = ""
    coulomb_transition: str = ""
    viscous: str = ""
    armature: str = ""
    stiffness: str = ""
    damping: str = ""


def _check_per_joint(obj, names, what: str) -> None:
    """ConfigError unless the fields ``names`` of ``obj`` have one length, not zero."""
    lens = {len(getattr(obj, k)) for k in names}
    if len(lens) != 1 or 0 in lens:
        got = ", ".join(f"{k}: {len(getattr(obj, k))}" for k in names)
        raise ConfigError(f"{type(obj).__name__} needs one value per joint in every {what} ({got})")


def _in_effect(switch: str, values: str, doc: str) -> property:
    """A read-only array property: the field ``values`` while ``switch`` is on, else zeros."""
    doc = f"{doc} in effect (zeros while ``{switch}`` is off)."

    def get(self) -> np.ndarray:
        on = getattr(self, switch)
        a = np.array(getattr(self, values), dtype=float) if on else np.zeros(self.n_joints)
        a.setflags(write=False)
        return a

    return property(get, doc=doc)


@dataclasses.dataclass(frozen=True)
class JointPhysics:
    """The joints beyond ideal hinges (``[joint_physics]``, link-referred, docs/robot.md):
    friction −sat(coulomb/v_s · q̇, coulomb) − viscous·q̇ on the motor side, armature I_m·N², Spong's
    rotor-link spring and damper; ``friction``, ``armature``, ``elasticity`` switch them (off: zero;
    elasticity needs the armature)."""

    friction: bool = True
    armature: bool = True
    elasticity: bool = True
    coulomb_N_m: tuple[float, ...] = param([], lo=0.0, hi=500.0, unit="N*m")
    coulomb_transition_rad_s: tuple[float, ...] = param([], lo=1e-3, hi=10.0, unit="rad/s")
    viscous_N_m_s_per_rad: tuple[float, ...] = param([], lo=0.0, hi=1e3, unit="N*m*s/rad")
    armature_kg_m2: tuple[float, ...] = param([], lo=0.0, hi=100.0, unit="kg*m^2")
    stiffness_N_m_per_rad: tuple[float, ...] = param([], lo=0.0, hi=1e8, unit="N*m/rad")
    damping_N_m_s_per_rad: tuple[float, ...] = param([], lo=0.0, hi=1e5, unit="N*m*s/rad")
    sources: JointPhysicsSources = dataclasses.field(default_factory=JointPhysicsSources)

    def __post_init__(self) -> None:
        check_params(self)
        names = ("coulomb_N_m", "coulomb_transition_rad_s", "viscous_N_m_s_per_rad",
                 "armature_kg_m2", "stiffness_N_m_per_rad", "damping_N_m_s_per_rad")  # fmt: skip
        _check_per_joint(self, names, "array")
        if self.elasticity:
            if self.armature is False or min(self.armature_kg_m2) <= 0.0:
                raise ConfigError(
                    "JointPhysics: elasticity needs the armature on and armature_kg_m2 > 0 on "
                    "every joint (the motor side of the spring needs an inertia)"
                )
            if min(self.stiffness_N_m_per_rad) <= 0.0:
                raise ConfigError("JointPhysics: elasticity needs stiffness_N_m_per_rad > 0")

    @property
    def n_joints(self) -> int:
        return len(self.coulomb_N_m)

    coulomb = _in_effect("friction", "coulomb_N_m", "Coulomb friction [N·m]")
    viscous = _in_effect("friction", "viscous_N_m_s_per_rad", "Viscous friction [N·m·s/rad]")
    rotor_inertia = _in_effect("armature", "armature_kg_m2", "Armature [kg·m²]")
    stiffness = _in_effect("elasticity", "stiffness_N_m_per_rad", "Joint stiffness [N·m/rad]")
    damping = _in_effect("elasticity", "damping_N_m_s_per_rad", "Spring damping [N·m·s/rad]")

    @property
    def coulomb_slope(self) -> np.ndarray:
        """Small-motion slope of the regularised Coulomb law, coulomb/v_s [N·m·s/rad]."""
        return self.coulomb / np.array(self.coulomb_transition_rad_s)

    @property
    def elastic(self) -> bool:
        """The joints have a motor side (elasticity on)."""
        return bool(self.elasticity)

    @property
    def ideal(self) -> bool:
        """Nothing in effect: the joints are today's ideal hinges."""
        return not (
            self.elastic or self.coulomb.any() or self.viscous.any() or self.rotor_inertia.any()
        )

    def replaced(self, **changes) -> JointPhysics:
        """A copy with fields changed (arrays may be given as numpy arrays)."""
        fixed = {k: tuple(float(x) for x in v) if isinstance(v, (np.ndarray, list)) else v
                 for k, v in changes.items()}  # fmt: skip
        return dataclasses.replace(self, **fixed)


#: The elastic joints' controller gains, in the order of :attr:`JointControl.matrix`.
JOINT_CONTROL_GAINS = ("k_q", "k_qd", "k_th", "k_thd", "k_i", "f1", "f2", "f3", "f4")


@dataclasses.dataclass(frozen=True)
class JointControl:
    """Per joint, the gains of the elastic joints' controller (``[joint_control]``, docs/jpc.md):
    feedback of the link through the torque sensor ``k_q`` [N·m/rad], ``k_qd`` [N·m·s/rad], of the
    motor ``k_th`` [N·m/rad], ``k_thd`` [N·m·s/rad], of the link error's integral ``k_i``
    [N·m/(rad·s)], feed-forward of the reference's derivatives 1-4 ``f1``..``f4`` [N·m·s^m/rad];
    ``calibration``: how they were found."""

    k_q: tuple[float, ...] = param([], lo=-1e9, hi=1e9)
    k_qd: tuple[float, ...] = param([], lo=-1e9, hi=1e9)
    k_th: tuple[float, ...] = param([], lo=-1e9, hi=1e9)
    k_thd: tuple[float, ...] = param([], lo=-1e9, hi=1e9)
    k_i: tuple[float, ...] = param([], lo=-1e12, hi=1e12)
    f1: tuple[float, ...] = param([], lo=-1e9, hi=1e9)
    f2: tuple[float, ...] = param([], lo=-1e9, hi=1e9)
    f3: tuple[float, ...] = param([], lo=-1e9, hi=1e9)
    f4: tuple[float, ...] = param([], lo=-1e9, hi=1e9)
    calibration: str = ""

    def __post_init__(self) -> None:
        check_params(self)
        _check_per_joint(self, JOINT_CONTROL_GAINS, "gain")

    @property
    def matrix(self) -> np.ndarray:
        """The gains as rows (9, n) in the order of :data:`JOINT_CONTROL_GAINS`."""
        return np.array([getattr(self, k) for k in JOINT_CONTROL_GAINS], dtype=float)


@dataclasses.dataclass(frozen=True, eq=False)
class RobotModel:
    """The simulated robot: MuJoCo scene, Pinocchio arm + tool; limits [rad], [N*m], [rad/s]
    (qd_max None: not enforced)."""

    mj_model: mujoco.MjModel
    pin_model: pin.Model
    scene_path: Path
    robot_path: Path
    # the measured arm joints (elastic: the links as the torque sensors estimate them, what FRI
    # reports; docs/robot.md)
    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    actuator_ids: np.ndarray
    q_lower: np.ndarray
    q_upper: np.ndarray
    tau_max: np.ndarray
    name: str = "iiwa7"
    joint_names: tuple[str, ...] = C.ARM_JOINTS
    tcp_site: str = C.SITE_TCP  # the tool point
    ref_site: str = C.SITE_PAPER_REF  # the Jacobian point of the k_i
    q_nom: np.ndarray = dataclasses.field(default_factory=lambda: C.THETA_NOM)
    drilling_axis: int = 0  # base axis of the tool motion
    joint_dynamics: str = "joint_dynamics"  # the JPC's reference-dynamics file in scenarios/
    qd_max: np.ndarray | None = None
    scene_xml: str | None = None  # the scene as one MJCF document for a [variant]; None: the file
    joint_physics: JointPhysics | None = None
    rotor_qpos_adr: np.ndarray | None = None  # elastic joints' motor rotors (None: rigid)
    rotor_dof_adr: np.ndarray | None = None
    # elastic joints' encoder offset K⁻¹ g(q_nom) [rad]: motors at q_nom hold the links at rest
    motor_offset: np.ndarray | None = None
    pristine_scene: mujoco.MjModel | None = None  # a compiled copy for new_scene_model
    joint_control: JointControl | None = None

    def new_scene_model(self) -> mujoco.MjModel:
        """A fresh, private compilation of the scene (for an experiment that edits its model)."""
        if self.pristine_scene is not None:
            return copy.deepcopy(self.pristine_scene)
        if self.scene_xml is not None:
            return mujoco.MjModel.from_xml_string(self.scene_xml)
        return mujoco.MjModel.from_xml_path(str(self.scene_path))

    @property
    def elastic(self) -> bool:
        """The joints are elastic: the JPC drives the motors, reads them and the torque sensors."""
        return self.joint_physics is not None and self.joint_physics.elastic

    arm_qpos_adr = property(lambda self: self.qpos_adr, doc="qpos addresses of the link joints")
    arm_dof_adr = property(lambda self: self.dof_adr, doc="dof addresses of the link joints")

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Gravity torques of arm and tool at link configuration ``q`` [N·m] (Pinocchio)."""
        q = np.asarray(q, dtype=float)
        g = pin.computeGeneralizedGravity(self.pin_model, self.pin_model.createData(), q)
        return np.asarray(g).copy()

    def motors_at_rest(self, q: np.ndarray) -> np.ndarray:
        """Elastic joints: the motor encoders [rad] at rest at link ``q``: q + K⁻¹ g(q) − offset."""
        q = np.asarray(q, dtype=float)
        K = self.joint_physics.stiffness
        return q + self.gravity(q) / K - self.motor_offset

    def place(self, data: mujoco.MjData, q: np.ndarray) -> None:
        """Put the arm at rest at link configuration ``q`` (qpos only); KinematicsError: bad q."""
        q = self.check_configuration(q)
        data.qpos[self.arm_qpos_adr] = q
        if self.elastic:
            data.qpos[self.rotor_qpos_adr] = self.motors_at_rest(q)

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    def check_configuration(self, q: np.ndarray) -> np.ndarray:
        """``q`` as a float array of the arm's size; KinematicsError for shape, NaN or limits."""
        q = np.asarray(q, dtype=float)
        n = self.n_joints
        if q.shape != (n,):
            raise KinematicsError(f"a configuration has {n} joint angles, got shape {q.shape}")
        # fast path: comparisons with NaN are False, so NaN falls through to the checks
        if (self.q_lower <= q).all() and (q <= self.q_upper).all():
            return q
        if not np.all(np.isfinite(q)):
            raise KinematicsError(f"configuration has non-finite joint angles: {q}")
        i = int(np.flatnonzero((q < self.q_lower) | (q > self.q_upper))[0])
        raise KinematicsError(
            f"joint {self.joint_names[i]} = {q[i]:.6f} rad is outside its limits "
            f"[{self.q_lower[i]:.5f}, {self.q_upper[i]:.5f}] rad"
        )


def build_robot_model(
    mj_model: mujoco.MjModel,
    pin_model: pin.Model,
    scene_path: Path,
    robot_path: Path,
    *,
    joints: tuple[str, ...] = C.ARM_JOINTS,
    q_nom: np.ndarray = C.THETA_NOM,
    qd_max: np.ndarray | None = None,
    motor_offset: np.ndarray | None = None,
    **fields,
) -> RobotModel:
    """The two models bundled (``fields``: :class:`RobotModel`'s); ModelError unless one arm."""
    physics = fields.get("joint_physics")
    elastic = physics is not None and physics.elastic
    JOINT, ACT = mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_ACTUATOR
    jids = [name_id(mj_model, JOINT, j, "joint") for j in joints]
    # elastic: joints <joint>_rotor are the motor encoders
    mids = [name_id(mj_model, JOINT, f"{j}_rotor", "joint") for j in joints] if elastic else jids
    pin_names = list(pin_model.names)[1:]
    if pin_names != list(joints):
        raise ModelError(
            f"{robot_path}: Pinocchio joints {pin_names} are not the arm joints {list(joints)}"
        )
    acts = [name_id(mj_model, ACT, f"{j}_motor", "actuator") for j in joints]
    arrays = dict(
        qpos_adr=mj_model.jnt_qposadr[jids].copy(),
        dof_adr=mj_model.jnt_dofadr[jids].copy(),
        actuator_ids=np.array(acts),
        q_lower=mj_model.jnt_range[jids, 0].copy(),
        q_upper=mj_model.jnt_range[jids, 1].copy(),
        tau_max=mj_model.actuator_ctrlrange[acts, 1].copy(),
        q_nom=np.array(q_nom, dtype=float),
    )
    if qd_max is not None:
        arrays["qd_max"] = np.array(qd_max, dtype=float)
        if arrays["qd_max"].shape != (len(joints),) or not np.all(arrays["qd_max"] > 0):
            raise ModelError(f"{robot_path}: qd_max needs {len(joints)} positive speed limits")
    if elastic:
        arrays["rotor_qpos_adr"] = mj_model.jnt_qposadr[mids].copy()
        arrays["rotor_dof_adr"] = mj_model.jnt_dofadr[mids].copy()
        arrays["motor_offset"] = np.array(motor_offset, dtype=float)
    if physics is not None and physics.n_joints != len(joints):
        raise ModelError(
            f"{robot_path}: joint physics for {physics.n_joints} joints, the arm has {len(joints)}"
        )
    for arr in arrays.values():
        arr.setflags(write=False)
    robot = RobotModel(
        mj_model, pin_model, scene_path, robot_path, joint_names=tuple(joints), **fields, **arrays
    )
    for site in (robot.tcp_site, robot.ref_site):
        name_id(mj_model, mujoco.mjtObj.mjOBJ_SITE, site, "site")
    robot.check_configuration(robot.q_nom)
    return robot


def load_robot_files(
    scene: str | Path = C.SCENE_FILE, robot: str | Path = C.ROBOT_FILE, **fields
) -> RobotModel:
    """A scene (MuJoCo) and a robot (Pinocchio) sharing the arm, ``fields`` as
    :func:`build_robot_model` (none: no speed limits; named robots: ``cobot_drill.load_robot``)."""
    scene_path, robot_path = _resolve(scene), _resolve(robot)
    mj_model, pin_model = load_mujoco(scene_path), load_pinocchio(robot_path)
    return build_robot_model(mj_model, pin_model, scene_path, robot_path, **fields)
