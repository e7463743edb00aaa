"""A newcomer's first look at the model: bodies, joints, sensors, sites, TCP pose, k_i."""

from __future__ import annotations

import mujoco
import numpy as np

from cobot_drill import constants as C
from cobot_drill.kinematics import Kinematics
from cobot_drill.robot import RobotModel


def model_summary(robot: RobotModel, extra: dict[str, str] | None = None) -> str:
    """Text summary of the scene and robot at the paper's nominal configuration.

    Args:
        robot: the loaded model.
        extra: further ``label: value`` lines (e.g. the controller's TCP stiffness).
    """
    m = robot.mj_model
    kin = Kinematics(robot)
    lines = [f"scene: {robot.scene_path}", f"robot (Pinocchio): {robot.robot_path}", ""]
    lines.append(f"bodies ({m.nbody}):")
    for i in range(m.nbody):
        parent = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, m.body_parentid[i])
        lines.append(f"  {m.body(i).name:<16} parent {parent:<16} mass {m.body_mass[i]:7.4f} kg")
    lines.append("")
    lines.append("arm joints (limits [rad], torque limit [N*m]):")
    for k, name in enumerate(C.ARM_JOINTS):
        axis = m.jnt_axis[m.joint(name).id]
        lines.append(
            f"  {name}: [{robot.q_lower[k]:+.5f}, {robot.q_upper[k]:+.5f}]  "
            f"axis {np.array2string(axis, precision=0)}  tau_max {robot.tau_max[k]:.0f}"
        )
    lines.append("")
    lines.append("sensors:")
    for i in range(m.nsensor):
        site = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SITE, m.sensor_objid[i])
        kind = mujoco.mjtSensor(m.sensor_type[i]).name.removeprefix("mjSENS_").lower()
        lines.append(f"  {m.sensor(i).name:<16} {kind:<7} on site {site}")
    lines.append("sites: " + ", ".join(m.site(i).name for i in range(m.nsite)))
    lines.append("")
    p, R = kin.fk(C.THETA_NOM, C.SITE_TCP)
    lines.append(f"theta_nom [rad]: {np.array2string(C.THETA_NOM, precision=4)}")
    lines.append(f"TCP (bit tip) at theta_nom [m]: {np.array2string(p, precision=4)}")
    bit = np.round(-R[:, 0], 6) + 0.0
    lines.append(f"bit direction (base frame): {np.array2string(bit, precision=3)}")
    p_ref, _ = kin.fk(C.THETA_NOM, C.SITE_PAPER_REF)
    lines.append(f"paper_ref at theta_nom [m]: {np.array2string(p_ref, precision=4)}")
    k = kin.jacobian_coefficients(C.THETA_NOM, C.SITE_PAPER_REF)
    lines.append(
        "k_i = J[0,i] J+[i,0] at theta_nom, paper_ref: "
        + ", ".join(f"k{i + 1} = {v:+.4f}" for i, v in enumerate(k))
        + f"  (sum {k.sum():.6f}; paper: k2 = -0.1896, k4 = +1.6550, k6 = -0.4654)"
    )
    for label, value in (extra or {}).items():
        lines.append(f"{label}: {value}")
    return "\n".join(lines)
