"""The iiwa 7's limits enforced on the simulated arm (issue 14, item 1): a command that drives one
joint past its torque or speed limit stops the arm with the joint, the value and the limit named
(the safety monitor fed, sample by sample, the JPC's commanded torques and the measured joint
speeds, as the loop's Servo and Safety blocks do) - with ideal joints and with elastic ones,
whose measured speed is the motor's."""

from __future__ import annotations

import numpy as np
import pytest

from cobot_drill.control.jpc import JointPositionController, load_joint_dynamics
from cobot_drill.control.safety import SafetyLimits, SafetyMonitor, StopReason
from cobot_drill.model.robots import load_named_robot
from cobot_drill.world.sim import ArmSimulator

FS_HZ = 500.0  # the admittance rate: two JPC ticks per sample


def _drive(robot, ref: np.ndarray) -> SafetyMonitor:
    """Run the references (ticks, n) on the arm and the monitor; return the monitor."""
    sim = ArmSimulator(robot, JointPositionController(robot, load_joint_dynamics()))
    sim.reset(robot.q_nom)
    mon = SafetyMonitor(SafetyLimits(), FS_HZ, robot.tau_max, robot.qd_max, robot.joint_names)
    ticks = round(1000.0 / FS_HZ)
    tau_abs, qd_abs = np.zeros((1, 7)), np.zeros((1, 7))
    for k, q_ref in enumerate(ref):
        sim.tick(q_ref)
        tau_abs = np.maximum(tau_abs, np.abs(sim.jpc.tau_cmd_buffer))
        qd_abs = np.maximum(qd_abs, np.abs(sim.qd_meas))
        if (k + 1) % ticks == 0:
            if mon.step(np.zeros(1), np.zeros(1), tau_abs, qd_abs)[0]:
                return mon
            tau_abs[:], qd_abs[:] = 0.0, 0.0
    return mon


@pytest.mark.parametrize("name", ["iiwa7", "iiwa7_physical"])
def test_a_joint_driven_past_its_speed_limit_stops_the_arm(name):
    robot = load_named_robot(name)
    n = 1500
    ref = np.tile(robot.q_nom, (n, 1))
    # J7 asked to turn at 1.5 times its 180 deg/s (reached smoothly within 0.5 s, well within
    # its torque): the arm follows until the monitor stops it.
    t = np.arange(n) * 1e-3
    v = 1.5 * robot.qd_max[6] * 0.5 * (1.0 - np.cos(np.pi * np.minimum(t / 0.5, 1.0)))
    ref[:, 6] += np.cumsum(v) * 1e-3
    mon = _drive(robot, ref)
    stop = mon.stops[0]
    assert stop is not None and stop.reason is StopReason.JOINT_SPEED
    assert "j7 speed" in stop.detail and f"limit {robot.qd_max[6]:.4g}" in stop.detail


@pytest.mark.parametrize("name", ["iiwa7", "iiwa7_physical"])
def test_a_joint_driven_past_its_torque_limit_stops_the_arm(name):
    robot = load_named_robot(name)
    ref = np.tile(robot.q_nom, (200, 1))
    ref[1:, 1] += 0.3  # a 0.3 rad step on J2: its servo asks for more than 176 N*m
    mon = _drive(robot, ref)
    stop = mon.stops[0]
    assert stop is not None and stop.reason is StopReason.TORQUE_LIMIT
    assert "j2 commanded torque" in stop.detail and "limit 176" in stop.detail
