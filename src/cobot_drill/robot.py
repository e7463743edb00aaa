"""Load the one robot model: MuJoCo compiles the MJCF, Pinocchio is built from the same MJCF.

``models/iiwa7.xml`` (arm plus the drilling tool of ``drill_tool.xml``) is the robot;
``models/drilling_scene.xml`` includes it and adds floor, stage and workpiece. Pinocchio's MJCF
parser reads neither ``<include>`` nor MuJoCo's defaults, so it gets the file *as MuJoCo parsed it*:
:meth:`mujoco.MjSpec.to_xml` flattens ``iiwa7.xml`` (includes resolved, defaults applied) into one
MJCF document which ``pin.buildModelFromMJCF`` reads. No second description of kinematics or
inertias exists.

Pinocchio 4.1's MJCF parser places a site of a body that hangs on fixed bodies relative to the
wrong ancestor (it composes only the innermost body offset): :func:`load_pinocchio` therefore
re-derives every body and site frame placement from MuJoCo's compilation of the same file at the
zero configuration (``_align_frames``); a test checks the two libraries agree to 1e-9 m at random
configurations, so a silent parser change cannot slip through.

The operator's hand (body ``hand``) is massless in the file, so Pinocchio's model - which the joint
position controller uses as its internal model - knows the robot and the tool only.
"""

from __future__ import annotations

import dataclasses
import tempfile
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from cobot_drill import constants as C
from cobot_drill.errors import KinematicsError, ModelError
from cobot_drill.paths import models_dir


def _resolve(path: str | Path) -> Path:
    p = Path(path)
    if not p.is_absolute() and not p.exists():
        p = models_dir() / p
    if not p.is_file():
        raise ModelError(f"{p}: MJCF file not found")
    return p


def load_spec(path: str | Path) -> mujoco.MjSpec:
    """Parse an MJCF file into an editable :class:`mujoco.MjSpec`.

    Raises:
        ModelError: naming the file and MuJoCo's message when missing or malformed.
    """
    p = _resolve(path)
    try:
        return mujoco.MjSpec.from_file(str(p))
    except Exception as exc:  # MuJoCo raises ValueError with its parser message
        raise ModelError(f"{p}: MuJoCo could not parse the model: {exc}") from None


def load_mujoco(path: str | Path = C.SCENE_FILE) -> mujoco.MjModel:
    """Compile an MJCF file (default: the drilling scene) into an :class:`mujoco.MjModel`.

    Raises:
        ModelError: naming the file and MuJoCo's message when missing or malformed.
    """
    p = _resolve(path)
    try:
        return mujoco.MjModel.from_xml_path(str(p))
    except Exception as exc:
        raise ModelError(f"{p}: MuJoCo could not compile the model: {exc}") from None


def load_pinocchio(path: str | Path = C.ROBOT_FILE) -> pin.Model:
    """Build a Pinocchio model from the MJCF robot file (flattened by MuJoCo, see module doc).

    Raises:
        ModelError: when the file is missing/malformed or Pinocchio cannot read it.
    """
    spec = load_spec(path)
    try:
        xml = spec.to_xml()
    except Exception as exc:
        raise ModelError(f"{path}: MuJoCo could not flatten the model: {exc}") from None
    with tempfile.TemporaryDirectory() as tmp:
        flat = Path(tmp) / "flat_robot.xml"
        flat.write_text(xml)
        try:
            model = pin.buildModelFromMJCF(str(flat))
        except Exception as exc:
            raise ModelError(f"{path}: Pinocchio could not build the model: {exc}") from None
    _align_frames(model, spec.compile())
    return model


def _align_frames(model: pin.Model, mj_model: mujoco.MjModel) -> None:
    """Set each Pinocchio BODY/OP_FRAME placement (relative to its parent joint) from MuJoCo.

    Both come from one MJCF; this only mends the parser's placement of frames on fixed bodies.
    """
    mj_data = mujoco.MjData(mj_model)
    mujoco.mj_kinematics(mj_model, mj_data)  # qpos0 = zero configuration for hinge joints
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    for frame in model.frames:
        if frame.type == pin.FrameType.OP_FRAME:
            i = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_SITE, frame.name)
            if i < 0:
                continue
            R, p = mj_data.site_xmat[i].reshape(3, 3), mj_data.site_xpos[i]
        elif frame.type == pin.FrameType.BODY:
            i = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, frame.name)
            if i < 0:
                continue
            R, p = mj_data.xmat[i].reshape(3, 3), mj_data.xpos[i]
        else:
            continue
        frame.placement = data.oMi[frame.parentJoint].actInv(pin.SE3(R.copy(), p.copy()))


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


@dataclasses.dataclass(frozen=True, eq=False)
class RobotModel:
    """Read-only description of the simulated robot: MuJoCo scene + Pinocchio robot.

    Attributes:
        mj_model: compiled MuJoCo model of the scene (robot, tool, stage, workpiece).
        pin_model: Pinocchio model of the robot (arm + tool; no hand, no scene).
        scene_path: MJCF file of ``mj_model``.
        robot_path: MJCF file of ``pin_model``.
        qpos_adr: qpos addresses of j1..j7 in ``mj_model``.
        dof_adr: dof addresses of j1..j7 in ``mj_model``.
        actuator_ids: actuator ids of the joint torque motors.
        q_lower, q_upper: joint position limits [rad].
        tau_max: joint torque limits [N*m].
    """

    mj_model: mujoco.MjModel
    pin_model: pin.Model
    scene_path: Path
    robot_path: Path
    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    actuator_ids: np.ndarray
    q_lower: np.ndarray
    q_upper: np.ndarray
    tau_max: np.ndarray

    @property
    def joint_names(self) -> tuple[str, ...]:
        return C.ARM_JOINTS

    def check_configuration(self, q: np.ndarray) -> np.ndarray:
        """Return ``q`` as a float array of length 7, or raise for wrong shape, NaN or limits.

        Raises:
            KinematicsError: naming the offending joint, its value and its limits.
        """
        q = np.asarray(q, dtype=float)
        if q.shape != (C.N_ARM,):
            raise KinematicsError(
                f"a configuration has {C.N_ARM} joint angles, got shape {q.shape}"
            )
        # Fast path (hot loops): comparisons with NaN are False, so NaN falls through to the checks.
        if (self.q_lower <= q).all() and (q <= self.q_upper).all():
            return q
        if not np.all(np.isfinite(q)):
            raise KinematicsError(f"configuration has non-finite joint angles: {q}")
        i = int(np.flatnonzero((q < self.q_lower) | (q > self.q_upper))[0])
        raise KinematicsError(
            f"joint {C.ARM_JOINTS[i]} = {q[i]:.6f} rad is outside its limits "
            f"[{self.q_lower[i]:.5f}, {self.q_upper[i]:.5f}] rad"
        )
        return q


def load_robot(scene: str | Path = C.SCENE_FILE, robot: str | Path = C.ROBOT_FILE) -> RobotModel:
    """Load the scene into MuJoCo and the robot into Pinocchio, and check they describe one arm.

    Raises:
        ModelError: a file is missing/malformed, or the two models do not share the arm joints.
    """
    scene_path, robot_path = _resolve(scene), _resolve(robot)
    mj_model = load_mujoco(scene_path)
    pin_model = load_pinocchio(robot_path)
    jids = [name_id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, j, "joint") for j in C.ARM_JOINTS]
    pin_names = list(pin_model.names)[1:]
    if pin_names != list(C.ARM_JOINTS):
        raise ModelError(
            f"{robot_path}: Pinocchio joints {pin_names} are not the arm joints "
            f"{list(C.ARM_JOINTS)}"
        )
    acts = [name_id(mj_model, mujoco.mjtObj.mjOBJ_ACTUATOR, a, "actuator") for a in C.ARM_ACTUATORS]
    lower = mj_model.jnt_range[jids, 0].copy()
    upper = mj_model.jnt_range[jids, 1].copy()
    tau_max = mj_model.actuator_ctrlrange[acts, 1].copy()
    arrays = dict(
        qpos_adr=mj_model.jnt_qposadr[jids].copy(),
        dof_adr=mj_model.jnt_dofadr[jids].copy(),
        actuator_ids=np.array(acts),
        q_lower=lower,
        q_upper=upper,
        tau_max=tau_max,
    )
    for a in arrays.values():
        a.setflags(write=False)
    return RobotModel(
        mj_model=mj_model,
        pin_model=pin_model,
        scene_path=scene_path,
        robot_path=robot_path,
        **arrays,
    )
