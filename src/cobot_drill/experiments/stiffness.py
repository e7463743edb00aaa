"""Stiffness [N/m] of the JPC-held arm at the tool, measured in simulation (static force, settled
deflection); in series with the workpiece in contact."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from cobot_drill import constants as C
from cobot_drill.control.jpc import DT, JointDynamics, JointPositionController, load_joint_dynamics
from cobot_drill.errors import SimulationError
from cobot_drill.model.kinematics import Kinematics
from cobot_drill.model.robot import RobotModel
from cobot_drill.world.sim import ArmSimulator
from cobot_drill.world.workpiece import Material, Workpiece


def tcp_stiffness(
    robot: RobotModel,
    dynamics: JointDynamics,
    q: np.ndarray | None = None,
    force_N: float = 50.0,
    axis: int | None = None,
    settle_s: float = 0.3,
) -> float:
    """TCP stiffness of the JPC-held arm along a base axis, measured in simulation [N/m].

    Holds ``q`` (reference = ``q``; default the robot's nominal configuration), applies
    ``force_N`` along base axis ``axis`` (default the drilling axis) at the ``tcp`` site through
    ``xfrc_applied`` and reads the TCP deflection along that axis after ``settle_s``.

    Raises:
        SimulationError: the deflection has not settled, or is not along the force.
    """
    q = robot.q_nom if q is None else q
    axis = robot.drilling_axis if axis is None else axis
    sim = ArmSimulator(robot, JointPositionController(robot, dynamics))
    sim.reset(q)
    n = round(settle_s / DT)
    for _ in range(n // 3):
        sim.tick(q)
    p0 = sim.site_pos(robot.tcp_site)
    F = np.zeros(3)
    F[axis] = force_N
    ds = []
    for _ in range(n):
        sim.apply_force_at_site(robot.tcp_site, F)
        sim.tick(q)
        ds.append(sim.site_pos(robot.tcp_site)[axis] - p0[axis])
    d_end = ds[-1]
    if abs(ds[-1] - ds[-n // 10]) > 1e-3 * abs(d_end) + 1e-9:
        raise SimulationError(f"TCP deflection did not settle in {settle_s} s: {ds[-n // 10 :]}")
    if d_end * force_N <= 0:
        raise SimulationError(f"TCP moved against the force ({d_end:.3g} m): unstable servo?")
    return float(force_N / d_end)


def contact_stiffness(
    robot: RobotModel, k_e: float = 16599.0, hole: int = 1, force_N: float = 20.0
) -> float:
    """Stiffness of the bit-board contact itself [N/m], measured in simulation.

    MuJoCo's contacts are soft (the board's cutting faces and the bit tip have solref = 1 ms,
    damping ratio 1): under load the tip sinks a little into the face, a spring in series with the
    board's k_e. The arm holds θ_nom with the tip on the face of ``hole``, a force pushes the hand
    towards the board (elastic joints, whose integral action holds the links against a push:
    also the reference is moved force/k_e into the board), and k_c = (contact force) /
    (penetration) once settled.

    Raises:
        SimulationError: the contact did not settle or carries no load.
    """
    model = robot.new_scene_model()
    r = dataclasses.replace(robot, mj_model=model)
    wp = Workpiece(model, Material(name="contact probe", k_e=k_e))
    sim = ArmSimulator(
        r, JointPositionController(r, load_joint_dynamics(r.joint_dynamics, r.n_joints))
    )
    sim.reset(r.q_nom)
    wp.select_hole(sim.data, hole, teleport=True)
    mujoco.mj_forward(model, sim.data)
    tcp, hand = model.site(r.tcp_site).id, model.body(C.BODY_HAND).id
    board = model.site(C.SITE_BOARD_FRONT).id
    a = r.drilling_axis
    q_ref = r.q_nom
    if r.elastic:  # integral action holds the links against a push: press by the reference
        u = np.linalg.pinv(Kinematics(r).jacobian(r.q_nom, r.tcp_site))[:, a]
        q_ref = r.q_nom + u * (force_N / k_e)
    k_vals = []
    for _ in range(3):
        for _ in range(500):
            sim.data.xfrc_applied[hand, a] = force_N
            sim.tick(q_ref)
        F_c = wp.contact_force(sim.data)
        pen = (sim.data.site_xpos[tcp][a] - sim.data.site_xpos[board][a]) - wp.face_x(sim.data)
        if not (F_c > 0 and pen > 0):
            raise SimulationError(f"the contact carries no load (force {F_c:.3g} N)")
        k_vals.append(F_c / pen)
    if abs(k_vals[-1] - k_vals[-2]) > 1e-3 * k_vals[-1]:
        raise SimulationError(f"the contact did not settle: {k_vals}")
    return float(k_vals[-1])
