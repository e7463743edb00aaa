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
    """TCP stiffness [N/m] of the arm holding ``q`` (default θ_nom): ``force_N`` along base
    ``axis`` (default the drilling axis) at the TCP over the deflection after ``settle_s``.
    SimulationError: the deflection has not settled, or is not along the force."""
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
    """Stiffness k_c [N/m] of MuJoCo's soft bit-board contact (solref 1 ms, in series with k_e;
    docs/analysis.md): the tip on ``hole``'s face at θ_nom, ``force_N`` on the hand, k_c =
    contact force / penetration once settled. SimulationError: not settled, or no load."""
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
