"""A newcomer's first look at the model: bodies, joints, sensors, sites, TCP pose, k_i."""

from __future__ import annotations

import mujoco
import numpy as np

from cobot_drill.model.kinematics import Kinematics
from cobot_drill.model.robot import RobotModel


def model_summary(robot: RobotModel, extra: dict[str, str] | None = None) -> str:
    """Text summary of the scene and robot at the nominal configuration, then ``extra``'s lines."""
    m, kin, q = robot.mj_model, Kinematics(robot), robot.q_nom
    lines = [f"robot: {robot.name}", f"scene: {robot.scene_path}"]
    lines += [f"robot (Pinocchio): {robot.robot_path}", "", f"bodies ({m.nbody}):"]
    for i in range(m.nbody):
        parent = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, m.body_parentid[i])
        lines.append(f"  {m.body(i).name:<16} parent {parent:<16} mass {m.body_mass[i]:7.4f} kg")
    lines += ["", "arm joints (limits [rad], torque limit [N*m]):"]
    for k, name in enumerate(robot.joint_names):
        axis = np.array2string(m.jnt_axis[m.joint(name).id], precision=0)
        lines.append(
            f"  {name}: [{robot.q_lower[k]:+.5f}, {robot.q_upper[k]:+.5f}]  "
            f"axis {axis}  tau_max {robot.tau_max[k]:.0f}"
        )
    lines += ["", "sensors:"]
    for i in range(m.nsensor):
        site = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SITE, m.sensor_objid[i])
        kind = mujoco.mjtSensor(m.sensor_type[i]).name.removeprefix("mjSENS_").lower()
        lines.append(f"  {m.sensor(i).name:<16} {kind:<7} on site {site}")
    lines += ["sites: " + ", ".join(m.site(i).name for i in range(m.nsite)), ""]
    p, R = kin.fk(q, robot.tcp_site)
    p_ref, _ = kin.fk(q, robot.ref_site)
    axes = (np.array2string(np.round(R[:, i], 6) + 0.0, precision=3) for i in range(3))
    k = kin.jacobian_coefficients(q, robot.ref_site, robot.drilling_axis)
    moving = kin.moving_joints(q, robot.ref_site, robot.drilling_axis)
    lines += [
        f"nominal configuration (theta_nom) [rad]: {np.array2string(q, precision=4)}",
        f"TCP ({robot.tcp_site}) at theta_nom [m]: {np.array2string(p, precision=4)}",
        "TCP frame axes x, y, z (base frame): " + ", ".join(axes),
        f"{robot.ref_site} at theta_nom [m]: {np.array2string(p_ref, precision=4)}",
        f"k_i = J[a,i] J+[i,a] along base axis a = {robot.drilling_axis}, at theta_nom, "
        f"{robot.ref_site}: "
        + ", ".join(f"k{i + 1} = {v:+.4f}" for i, v in enumerate(k))
        + f"  (sum {k.sum():.6f})",
        f"joints moving the TCP along the axis (|k_i| > 1e-3): {list(moving)}",
        *(f"{label}: {value}" for label, value in (extra or {}).items()),
    ]
    return "\n".join(lines)
