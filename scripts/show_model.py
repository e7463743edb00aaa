"""Print the model summary: bodies, joints, limits, sensors, sites, TCP pose at theta_nom, k_i.

Exit status: 0 done, 2 bad input (one line on stderr), 1 failed, 130 interrupted.
"""

# ruff: noqa: E402 (the heavy imports come after the command line is checked)
from __future__ import annotations

from cobot_drill.run.early import hold_signals

hold_signals(__name__)  # a signal while importing waits for cli.run

import argparse

from cobot_drill.run import cli


def build_parser() -> cli.Parser:
    p = cli.Parser(__file__, __doc__)
    cli.add_robot_argument(p, f"arm: {', '.join(cli.robot_names())}", listed=False)
    return p


@cli.script(build_parser)
def main(args: argparse.Namespace) -> int:
    robot = load_named_robot(args.robot)
    dyn = load_joint_dynamics(robot.joint_dynamics)
    if robot.elastic:  # integral action: statically held; the springs yield dynamically
        f = np.array(STIFFNESS_FREQS_HZ[1:])
        k = np.abs(model_tip_stiffness(robot, f))
        i = int(np.argmin(k))
        extra = {
            "JPC TCP stiffness along x at theta_nom (small-signal model, 1-20 Hz)": (
                f"lowest {k[i]:.3g} N/m at {f[i]:g} Hz, {k[-1]:.3g} N/m at {f[-1]:g} Hz; "
                "static: held (integral action on the link)"
            )
        }
    else:
        k = tcp_stiffness(robot, dyn, q=robot.q_nom)
        extra = {
            "JPC TCP stiffness along x at theta_nom (50 N at the TCP, simulated)": (
                f"{k:.3g} N/m (deflection {50.0 / k * 1e3:.3f} mm; servo omega "
                f"{dyn.servo.omega:g} rad/s)"
            )
        }
    print(model_summary(robot, extra))
    return 0


def check_robot(args: argparse.Namespace) -> None:
    """The robot's name, checked without the model layer."""
    cli.check_robot_name(args.robot, option="--robot")


if __name__ == "__main__":
    cli.answer_early(main, check_robot)

import numpy as np

from cobot_drill.control.jpc import load_joint_dynamics
from cobot_drill.experiments.stiffness import tcp_stiffness
from cobot_drill.identification.payload import STIFFNESS_FREQS_HZ, model_tip_stiffness
from cobot_drill.model.robots import load_named_robot
from cobot_drill.model.summary import model_summary

if __name__ == "__main__":
    cli.run(main)
