"""Robot definitions ``scenarios/robots/<name>.toml`` (``mjcf`` or ``example-robot-data``) loaded
into one :class:`~cobot_drill.model.robot.RobotModel` (docs/robot.md, "Robot definitions")."""

from __future__ import annotations

import copy
import dataclasses
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from cobot_drill import constants as C
from cobot_drill.config import (
    DEFAULT_ROBOT,
    Checked,
    check_params,
    from_table,
    load_toml,
    param,
    require_tables,
    toml_source,
)
from cobot_drill.errors import ConfigError, ModelError
from cobot_drill.model.robot import (
    JointControl,
    JointPhysics,
    JointPhysicsSources,
    RobotModel,
    build_robot_model,
    load_robot_files,
    load_spec,
    pinocchio_from_spec,
)
from cobot_drill.resources import models_dir, scenarios_dir
from cobot_drill.run.converters import check_robot_name


@dataclasses.dataclass(frozen=True)
class SiteSpec(Checked):
    """A site added to a URDF-built model: ``pos`` [m] in the frame of ``body``."""

    name: str
    body: str
    pos: tuple[float, float, float] = param([0.0, 0.0, 0.0], lo=-5.0, hi=5.0, unit="m")


@dataclasses.dataclass(frozen=True)
class UrdfSource(Checked):
    """How to turn a URDF of ``example-robot-data`` into a simulation model."""

    path: str  # inside the package's robots/ folder
    drop_links: tuple[str, ...] = param([])
    geom_radius: float = param(0.04, lo=0.001, hi=0.5, unit="m")
    rgba: tuple[float, float, float, float] = param([0.9, 0.9, 0.9, 1.0], lo=0.0, hi=1.0)
    timestep: float = param(0.0005, lo=1e-5, hi=0.001, unit="s")
    sites: tuple[SiteSpec, ...] = param([])


@dataclasses.dataclass(frozen=True)
class VariantSpec:
    """Edits of an MJCF robot and its scene in code (``[variant]``); 0 or "": unchanged."""

    tool_point: str = ""  # a site to which the bit tip, the handle's line and the board move
    # the tool's mass beyond the F_int sensor: unchanged (the sensor reads its inertia too), moved
    # to the sensor's parent (the sensor reads contact only) or removed
    tool_mass: str = param("beyond_sensor", choices=("beyond_sensor", "before_sensor", "none"))
    timestep_s: float = param(0.0, lo=0.0, hi=0.001, unit="s")  # physics step, divides 1 ms
    # the bit-board solref time constant (at least two steps)
    contact_timeconst_s: float = param(0.0, lo=0.0, hi=0.01, unit="s")
    # at the drill's centre of mass (inertia scaled), simulation and controller alike; < 0 removes
    tool_extra_kg: float = param(0.0, lo=-1.5, hi=20.0, unit="kg")

    def __post_init__(self) -> None:
        check_params(self)
        if self.timestep_s:
            n = 1e-3 / self.timestep_s
            if abs(n - round(n)) > 1e-9 * n:
                raise ConfigError(
                    f"VariantSpec.timestep_s = {self.timestep_s!r} must divide the JPC's 1 ms tick"
                )


@dataclasses.dataclass(frozen=True)
class RobotSpec(Checked):
    """One robot (``scenarios/robots/<name>.toml``: ``[robot]`` and, for URDFs, ``[urdf]``)."""

    name: str
    source: str = param("mjcf", choices=("mjcf", "example-robot-data"))
    robot_file: str = ""  # mjcf: in models/
    scene_file: str = ""
    joints: tuple[str, ...] = param([])
    tcp_site: str = "tcp"
    ref_site: str = "tcp"  # the Jacobian point of the k_i
    q_nom: tuple[float, ...] = param([], lo=-6.3, hi=6.3, unit="rad")
    drilling_axis: int = param(0, lo=0, hi=2)  # 0 = x
    joint_dynamics: str = "joint_dynamics"
    # the maps' default G: the paper's (identified, the iiwa only) or Σ k_i T_i of joint_dynamics
    plant: str = param("model", choices=("paper", "model"))
    # the joints' speed limits (data sheet) the safety layer enforces
    qd_max_deg_s: tuple[float, ...] = param([], lo=1.0, hi=1000.0, unit="deg/s")
    urdf: UrdfSource | None = None
    variant: VariantSpec | None = None
    joint_physics: str = ""  # the robot whose [joint_physics] this one uses ("": its own, if any)
    physics: JointPhysics | None = None  # parsed (None: ideal)
    control: JointControl | None = None  # [joint_control] (docs/jpc.md)


def robots_dir() -> Path:
    return scenarios_dir() / "robots"


def robot_names() -> list[str]:
    """Names of the robots defined in ``scenarios/robots/``."""
    return sorted(p.stem for p in robots_dir().glob("*.toml"))


def load_robot_spec(name: str) -> RobotSpec:
    """The definition of robot ``name``; ConfigError (listing the valid names) when bad."""
    names = robot_names()
    path = robots_dir() / f"{check_robot_name(name, names)}.toml"
    data = load_toml(path)
    src = toml_source(path)
    tables = ("robot", "urdf", "variant", "joint_physics", "joint_control")
    require_tables(data, source=src, allowed=tables, required=("robot",))
    table = dict(data["robot"])
    if "name" in table:
        raise ConfigError(f"{src}: [robot]: the name is the file's stem; remove key 'name'")
    if "physics" in table:
        raise ConfigError(f"{src}: [robot]: unknown key 'physics'; the table is [joint_physics]")
    spec = from_table(RobotSpec, {"name": name, **table}, source=src, section="robot")
    if spec.source == "example-robot-data":
        if "urdf" not in data:
            raise ConfigError(f"{src}: source 'example-robot-data' needs a [urdf] table")
        u = dict(data["urdf"])
        sites = tuple(
            from_table(SiteSpec, s, source=src, section=f"urdf.sites[{i}]")
            for i, s in enumerate(u.pop("sites", []))
        )
        urdf = dataclasses.replace(
            from_table(UrdfSource, u, source=src, section="urdf"), sites=sites
        )
        spec = dataclasses.replace(spec, urdf=urdf)
    elif not spec.robot_file:
        raise ConfigError(f"{src}: [robot].robot_file is required for source 'mjcf'")
    if "variant" in data:
        if spec.source != "mjcf":
            raise ConfigError(f"{src}: [variant] needs source 'mjcf'")
        variant = from_table(VariantSpec, data["variant"], source=src, section="variant")
        spec = dataclasses.replace(spec, variant=variant)
    n = len(spec.joints)

    def per_joint(source: str, key: str, k: int, values: str) -> None:
        if k != n or not n:
            raise ConfigError(f"{source}: {key} has {k} {values} for {n} joints")

    per_joint(src, "[robot].q_nom", len(spec.q_nom), "angles")
    per_joint(src, "[robot].qd_max_deg_s", len(spec.qd_max_deg_s), "limits")
    pdata, psrc = _physics_file(spec, data, src, names)
    physics = _joint_physics(pdata.get("joint_physics"), psrc)
    if physics is not None:
        per_joint(src, "[joint_physics]", physics.n_joints, "values")
    cdata, csrc = (data, src) if "joint_control" in data else (pdata, psrc)  # with the joints
    control = cdata.get("joint_control")
    if control is not None:
        control = from_table(JointControl, control, source=csrc, section="joint_control")
        per_joint(csrc, "[joint_control]", len(control.k_q), "gains")
    return dataclasses.replace(spec, physics=physics, control=control)


def _physics_file(spec: RobotSpec, data: dict, src: str, names: list[str]) -> tuple[dict, str]:
    """(TOML data, source) whose ``[joint_physics]`` and ``[joint_control]`` the definition uses:
    its own, or those of the robot ``[robot].joint_physics`` names."""
    ref = spec.joint_physics
    if not ref or ref == spec.name:
        return data, src
    if "joint_physics" in data:
        raise ConfigError(
            f"{src}: [robot].joint_physics = {ref!r} and a [joint_physics] table: give one"
        )
    if ref not in names:
        raise ConfigError(
            f"{src}: [robot].joint_physics = {ref!r} is not a robot; valid robots: "
            f"{', '.join(names)}"
        )
    path = robots_dir() / f"{ref}.toml"
    other = load_toml(path)
    if "joint_physics" not in other:
        raise ConfigError(f"{src}: [robot].joint_physics = {ref!r}: {path.name} has no "
                          "[joint_physics] table")  # fmt: skip
    return other, toml_source(path)


def _joint_physics(table: dict | None, src: str) -> JointPhysics | None:
    """A ``[joint_physics]`` table parsed, its sources required (None: no table)."""
    if table is None:
        return None
    table = dict(table)
    sources = table.pop("sources", {})
    physics = from_table(JointPhysics, table, source=src, section="joint_physics")
    srcs = from_table(JointPhysicsSources, sources, source=src, section="joint_physics.sources")
    missing = [f.name for f in dataclasses.fields(srcs) if not getattr(srcs, f.name).strip()]
    if missing:
        raise ConfigError(
            f"{src}: [joint_physics.sources] must state a source or an assumption for every "
            f"quantity; missing: {', '.join(missing)}"
        )
    return dataclasses.replace(physics, sources=srcs)


def example_robot_data_dir() -> Path:
    """``example-robot-data``'s ``robots/`` folder; ModelError when it is not installed."""
    for base in map(Path, sys.path):
        cand = base / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if cand.is_dir():
            return cand
    own = [n for n in robot_names() if load_robot_spec(n).source == "mjcf"]
    raise ModelError(
        "the example-robot-data package is not installed (pip install -e '.[robots]'); "
        f"robots that need no extra package: {', '.join(own)}"
    )


def urdf_spec(spec: RobotSpec) -> mujoco.MjSpec:
    """MuJoCo spec of a URDF robot (what is changed and why: docs/robot.md)."""
    u = spec.urdf
    assert u is not None
    path = example_robot_data_dir() / u.path
    if not path.is_file():
        raise ModelError(f"{path}: URDF not found in example-robot-data")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ModelError(f"{path}: not a readable URDF: {exc}") from None
    drop = set(u.drop_links)
    for link in list(root.findall("link")):
        if link.get("name") in drop:
            root.remove(link)
            continue
        for tag in ("visual", "collision"):
            for e in link.findall(tag):
                link.remove(e)
    for joint in list(root.findall("joint")):
        child = joint.find("child")
        if child is None:
            raise ModelError(f"{path}: joint {joint.get('name')!r} has no <child> link")
        if child.get("link") in drop:
            root.remove(joint)
    ext = ET.SubElement(root, "mujoco")
    ET.SubElement(ext, "compiler", {"fusestatic": "false", "balanceinertia": "false"})
    with tempfile.TemporaryDirectory() as tmp:
        clean = Path(tmp) / path.name
        ET.ElementTree(root).write(clean)
        try:
            ms = mujoco.MjSpec.from_file(str(clean))
        except Exception as exc:
            raise ModelError(f"{path}: MuJoCo could not read the URDF: {exc}") from None
    ms.option.timestep = u.timestep
    ms.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    compiled = ms.compile()
    # primitive geoms: a capsule from each body's origin to each child's, a sphere at a leaf
    children: dict[int, list[int]] = {}
    for b in range(1, compiled.nbody):
        children.setdefault(int(compiled.body_parentid[b]), []).append(b)
    visual = dict(rgba=list(u.rgba), contype=0, conaffinity=0, group=1, density=0.0)
    for b in range(1, compiled.nbody):
        body = ms.body(compiled.body(b).name)
        kids = children.get(b, [])
        for c in kids:
            p = np.array(compiled.body_pos[c])
            if np.linalg.norm(p) >= 1e-6:
                body.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, *p],
                              size=[u.geom_radius, 0, 0], **visual)  # fmt: skip
        if not kids:
            body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[u.geom_radius, 0, 0], **visual)
    for s in u.sites:
        body = ms.body(s.body)
        if body is None:
            raise ModelError(f"{spec.name}: site {s.name!r}: no body {s.body!r} in {path.name}")
        body.add_site(name=s.name, pos=list(s.pos), size=[0.005, 0, 0])
    motor = dict(trntype=mujoco.mjtTrn.mjTRN_JOINT, ctrllimited=True)
    for j in spec.joints:
        lim = float(compiled.jnt_actfrcrange[compiled.joint(j).id, 1])
        if not lim > 0:
            raise ModelError(f"{path}: joint {j!r} has no effort limit")
        ms.add_actuator(name=f"{j}_motor", target=j, ctrlrange=[-lim, lim], **motor)
    floor = dict(size=[3, 3, 0.05], contype=0, conaffinity=0, rgba=[0.2, 0.3, 0.4, 1])
    ms.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, **floor)
    ms.worldbody.add_light(name="top", pos=[0, 0, 3], dir=[0, 0, -1])
    return ms


def check_drilling_robot(name: str) -> None:
    """ConfigError unless ``name`` has the drilling tool and scene (an MJCF robot)."""
    spec = load_robot_spec(name)
    if spec.source != "mjcf":
        raise ConfigError(
            f"robot {name!r} has no drilling tool and scene (its definition's source is "
            f"{spec.source!r}); the trials need an MJCF robot such as iiwa7"
        )


def load_named_robot(name: str = DEFAULT_ROBOT) -> RobotModel:
    """Robot ``name`` of ``scenarios/robots/`` in MuJoCo and Pinocchio (:func:`build_robot`)."""
    return build_robot(load_robot_spec(name))


def build_robot(spec: RobotSpec) -> RobotModel:
    """The :class:`RobotModel` of a (possibly edited) definition; ModelError for bad files."""
    same = ("name", "joints", "tcp_site", "ref_site", "drilling_axis", "joint_dynamics")
    fields = {k: getattr(spec, k) for k in same}
    fields |= dict(q_nom=np.array(spec.q_nom), qd_max=np.deg2rad(spec.qd_max_deg_s))
    physics = _physics(spec)
    mjcf = spec.source == "mjcf"
    if mjcf:
        robot_path, scene_path = _mjcf_paths(spec)
        if spec.variant is None and physics is None:
            return load_robot_files(scene_path, robot_path, **fields)
        ms, pin_model, extra = mjcf_scene_spec(spec)
    else:
        ms = urdf_spec(spec)
        pin_model = pinocchio_from_spec(ms, spec.name)
        extra = {} if physics is None else apply_joint_physics(ms, spec, physics, pin_model)
        robot_path = scene_path = example_robot_data_dir() / spec.urdf.path
    try:
        mj_model = ms.compile()
        if mjcf:
            extra["scene_xml"] = ms.to_xml()
    except Exception as exc:
        what = "the variant" if mjcf else "the model"
        raise ModelError(f"{spec.name}: MuJoCo could not compile {what}: {exc}") from None
    if physics is not None:
        extra["pristine_scene"] = copy.deepcopy(mj_model)
    return build_robot_model(mj_model, pin_model, scene_path, robot_path, **fields, **extra)


def _physics(spec: RobotSpec) -> JointPhysics | None:
    """The definition's joint physics, None when ideal."""
    return None if spec.physics is None or spec.physics.ideal else spec.physics


def _mjcf_paths(spec: RobotSpec) -> tuple[Path, Path]:
    """``(robot file, scene file)`` of an MJCF definition, bare names in models/."""

    def in_models(name: str) -> Path:
        p = Path(name)
        return p if p.is_absolute() else models_dir() / p

    return in_models(spec.robot_file), in_models(spec.scene_file or spec.robot_file)


def mjcf_scene_spec(spec: RobotSpec) -> tuple[mujoco.MjSpec, pin.Model, dict]:
    """(scene MjSpec, Pinocchio robot, extra :func:`build_robot_model` arguments) of an MJCF
    definition with ``[variant]`` and ``[joint_physics]`` applied, as :func:`build_robot` has."""
    if spec.source != "mjcf":
        raise ConfigError(f"robot {spec.name!r}: source {spec.source!r} has no MJCF scene")
    robot_path, scene_path = _mjcf_paths(spec)
    robot_spec, scene_spec = load_spec(robot_path), load_spec(scene_path)
    if spec.variant is not None:
        for s in (robot_spec, scene_spec):
            apply_variant(s, spec.variant, spec, is_scene=s is scene_spec)
    pin_model = pinocchio_from_spec(robot_spec, spec.name)
    physics = _physics(spec)
    extra = {} if physics is None else apply_joint_physics(scene_spec, spec, physics, pin_model)
    return scene_spec, pin_model, extra


def model_differences(a: mujoco.MjModel, b: mujoco.MjModel) -> list[str]:
    """The MjModel sizes, arrays and options in which ``a`` and ``b`` differ (NaN = NaN)."""
    out = [n for n in ("nq", "nv", "nu", "nbody", "njnt", "ngeom", "nsite", "ntendon", "nsensor")
           if getattr(a, n) != getattr(b, n)]  # fmt: skip
    if out:
        return out
    for name in dir(a):
        if name.startswith("_"):
            continue
        x = getattr(a, name)
        if isinstance(x, np.ndarray):
            y = getattr(b, name)
            if x.shape != y.shape or not np.array_equal(x, y, equal_nan=x.dtype.kind == "f"):
                out.append(name)
    for name in dir(a.opt):
        x = getattr(a.opt, name)
        if not name.startswith("_") and isinstance(x, (int, float, np.ndarray)):
            if not np.array_equal(x, getattr(b.opt, name)):
                out.append(f"opt.{name}")
    return out


def apply_joint_physics(
    ms: mujoco.MjSpec, robot: RobotSpec, physics: JointPhysics, pin_model: pin.Model
) -> dict:
    """Give the spec's arm joints ``physics`` (rigid: also ``pin_model``'s armature; docs/robot.md);
    returns the extra :func:`build_robot_model` arguments."""
    data = pin_model.createData()
    q_nom = np.array(robot.q_nom, dtype=float)
    g_nom = np.asarray(pin.computeGeneralizedGravity(pin_model, data, q_nom)).copy()
    B, Fv = physics.rotor_inertia, physics.viscous
    Fc, kc = physics.coulomb, physics.coulomb_slope

    def motor_side(i: int, joint: str) -> None:
        """Joint ``joint`` of spec ``ms`` with arm joint i's rotor inertia and friction."""
        js = ms.joint(joint)
        js.armature, js.damping = float(B[i]), _poly(Fv[i])
        _add_friction(ms, joint, float(Fc[i]), float(kc[i]))

    if not physics.elastic:
        for i, j in enumerate(robot.joints):
            motor_side(i, j)
        pin_model.armature[:] = B
        return {"joint_physics": physics}
    K, D = physics.stiffness, physics.damping
    model = ms.compile()
    first = model.joint(robot.joints[0]).id
    base = ms.body(model.body(int(model.body_parentid[model.jnt_bodyid[first]])).name)
    offset = g_nom / K
    for i, j in enumerate(robot.joints):
        js = ms.joint(j)
        body = ms.body(model.body(int(model.jnt_bodyid[model.joint(j).id])).name)
        axis = np.array(js.axis, dtype=float)
        axis /= np.linalg.norm(axis)
        turn = np.concatenate([[np.cos(q_nom[i] / 2)], np.sin(q_nom[i] / 2) * axis])
        quat = np.empty(4)
        mujoco.mju_mulQuat(quat, model.body_quat[model.body(body.name).id], turn)
        body.quat = quat
        if hasattr(body, "alt"):
            body.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT
        js.ref = float(q_nom[i])
        rotor = base.add_body(name=f"{j}_rotor")
        rotor.explicitinertial, rotor.mass, rotor.inertia = True, 1e-6, np.full(3, 1e-9)
        rj = rotor.add_joint(name=f"{j}_rotor", type=mujoco.mjtJoint.mjJNT_HINGE,
                             axis=[0.0, 0.0, 1.0])  # fmt: skip
        rj.ref = float(q_nom[i])
        rj.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        tendon = ms.add_tendon(name=f"{j}_transmission")
        tendon.stiffness, tendon.damping = _poly(K[i]), _poly(D[i])
        tendon.springlength = np.array([-offset[i], -offset[i]])
        tendon.wrap_joint(f"{j}_rotor", 1.0)
        tendon.wrap_joint(j, -1.0)
        ms.actuator(f"{j}_motor").target = f"{j}_rotor"
        motor_side(i, f"{j}_rotor")
    return {"joint_physics": physics, "motor_offset": offset, "joint_control": robot.control}


def _poly(c: float) -> np.ndarray:
    """A linear coefficient in MuJoCo's polynomial (stiffness, damping) attributes."""
    return np.array([float(c), 0.0, 0.0])


def _add_friction(ms: mujoco.MjSpec, joint: str, coulomb: float, slope: float) -> None:
    """Coulomb friction on ``joint``: a velocity actuator (gain ``slope``) limited to ±coulomb."""
    if coulomb <= 0.0:
        return
    a = ms.add_actuator(name=f"{joint}_friction", target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    a.set_to_velocity(kv=slope)
    a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    a.forcerange = np.array([-coulomb, coulomb])
    a.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE


def apply_variant(ms: mujoco.MjSpec, v: VariantSpec, robot: RobotSpec, is_scene: bool) -> None:
    """Edit an MJCF spec (robot's or scene's) as :class:`VariantSpec` says."""
    if v.timestep_s:
        ms.option.timestep = v.timestep_s
    if v.contact_timeconst_s and v.contact_timeconst_s < 2.0 * ms.option.timestep:
        raise ConfigError(
            f"{robot.name}: [variant].contact_timeconst_s = {v.contact_timeconst_s!r} is below two "
            f"physics steps ({2.0 * ms.option.timestep:g} s), which MuJoCo needs"
        )
    if v.tool_extra_kg:
        drill = ms.body(C.BODY_DRILL)
        m0 = float(drill.mass)
        drill.mass = m0 + v.tool_extra_kg
        drill.inertia = np.array(drill.inertia) * (m0 + v.tool_extra_kg) / m0
    model = ms.compile()
    data = mujoco.MjData(model)
    jids = [model.joint(j).id for j in robot.joints]
    data.qpos[model.jnt_qposadr[jids]] = robot.q_nom
    mujoco.mj_kinematics(model, data)
    if v.tool_point:
        tcp, target = model.site(robot.tcp_site), model.site(v.tool_point)
        shift_w = data.site_xpos[target.id] - data.site_xpos[tcp.id]
        body = model.site_bodyid[tcp.id]
        shift_b = data.xmat[body].reshape(3, 3).T @ shift_w
        bit = [g for g in (ms.geom(C.GEOM_BIT), ms.geom(C.GEOM_BIT_TIP)) if g is not None]
        for e in [ms.site(robot.tcp_site), ms.body(C.BODY_HANDLE), *bit]:
            e.pos = np.array(e.pos) + shift_b
        if is_scene:
            stage = ms.body(C.BODY_STAGE_BASE)
            stage.pos = np.array(stage.pos) + shift_w
    if v.tool_mass != "beyond_sensor":
        sensor = model.body(C.BODY_FT_ADAPTER).id
        mount = int(model.body_parentid[sensor])
        R_w_mount, p_w_mount = data.xmat[mount].reshape(3, 3), data.xpos[mount]
        for b in range(1, model.nbody):
            a = b
            while a not in (0, sensor):
                a = int(model.body_parentid[a])
            name = model.body(b).name
            if a != sensor or name == C.BODY_HAND or model.body_mass[b] == 0.0:
                continue
            if v.tool_mass == "before_sensor":
                R = R_w_mount.T @ data.ximat[b].reshape(3, 3)
                quat = np.empty(4)
                mujoco.mju_mat2Quat(quat, R.ravel())
                proxy = ms.body(model.body(mount).name).add_body(
                    name=f"{name}_mass", pos=R_w_mount.T @ (data.xipos[b] - p_w_mount), quat=quat,
                )  # fmt: skip
                proxy.explicitinertial, proxy.mass = True, float(model.body_mass[b])
                proxy.ipos, proxy.iquat = np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
                proxy.inertia = np.array(model.body_inertia[b])
            body = ms.body(name)
            body.explicitinertial, body.mass, body.inertia = True, 0.0, np.zeros(3)
    if v.contact_timeconst_s:
        for g in ms.geoms:
            if g.name == C.GEOM_BIT_TIP or g.name.startswith("hole_"):
                g.solref = [v.contact_timeconst_s, 1.0]
