"""Calibrate the elastic joints' controller of a robot to its T_i (docs/jpc.md): prints the
[joint_control] table for scenarios/robots/<robot>.toml (paste it over the old one).

From the robot's current gains (default) or, with --from-scratch, from a stable start in the
torque-feedback form: the gains refined on the coupled arm's sampled small-signal model so that
each joint's reported response matches its T_i over 0.01-20 Hz, stable with a 5 kg hand and a
50000 N/m board with every mode damped, each link held at least as stiffly as its T_i's mode
implies (cobot_drill.identification.calibrate.calibrate_robust); the command's velocity and
acceleration fed forward. With --global N, first a bounded differential evolution of J2's, J4's
and J6's gains around the start (calibrate_global, N evaluations of about 20 ms each); with
--jerk the command's jerk is fed forward too (f3; the calibration of iiwa7_physical:
--global 8000 --jerk, about 5 min).

Exit status: 0 done, 2 bad input (one line on stderr), 1 failed, 130 interrupted.
"""

# ruff: noqa: E402 (the heavy imports come after the command line is checked)
from __future__ import annotations

from cobot_drill.run.early import hold_signals

hold_signals(__name__)  # a signal while importing waits for cli.run

import argparse

from cobot_drill.errors import InputError
from cobot_drill.run import cli


def build_parser() -> cli.Parser:
    p = cli.Parser(__file__, __doc__)
    cli.add_robot_argument(
        p, "robot definition with elastic joints (scenarios/robots/)", default="iiwa7_physical"
    )
    p.add_argument("--from-scratch", action="store_true", help="start from the passive gains")
    p.add_argument(
        "--evaluations", type=cli.integer(1, 1000), default=40,
        help="least-squares evaluations (each about 36 model solves)",
    )  # fmt: skip
    p.add_argument(
        "--global", dest="global_evaluations", type=cli.integer(0, 200000), default=0,
        help="evaluations of a global search of J2, J4, J6 before the refinement (0: none)",
    )  # fmt: skip
    p.add_argument(
        "--jerk", action="store_true",
        help="feed the command's jerk forward too (f3; the snap f4 stays 0)",
    )  # fmt: skip
    return p


@cli.script(build_parser)
def main(args: argparse.Namespace) -> int:
    robot = load_named_robot(args.robot)
    if not robot.elastic or (robot.joint_control is None and not args.from_scratch):
        raise InputError(
            f"--robot {args.robot!r}: needs elastic joints (and gains, or --from-scratch)"
        )
    dyn = load_joint_dynamics(robot.joint_dynamics, robot.n_joints)
    targets = {j: dyn.tf(j) for j in range(1, robot.n_joints + 1)}
    # the joints the paper identified count fully, the assumed ones at 0.2
    weights = {j: 1.0 if t.source == "paper" else 0.2 for j, t in targets.items()}
    start = passive_start(robot, targets) if args.from_scratch else robot.joint_control.matrix
    start[7:] = 0.0  # no jerk or snap feed-forward
    n_ff = 3 if args.jerk else 2
    if args.global_evaluations:
        cons = Constraints(n_ff=n_ff)
        start = calibrate_global(robot, start, targets, weights, cons=cons,
                                 max_evaluations=args.global_evaluations).gains  # fmt: skip
    G = calibrate_robust(robot, start, targets, weights, max_nfev=args.evaluations, n_ff=n_ff)
    how = "".join(
        f" {a}"
        for a, on in (
            ("--from-scratch", args.from_scratch),
            (f"--global {args.global_evaluations}", args.global_evaluations),
            ("--jerk", args.jerk),
        )
        if on
    )
    print(joint_control_table(G, coupled_deviation(robot, G, targets), how))
    return 0


if __name__ == "__main__":
    cli.answer_early(main)

from cobot_drill.control.joint_dynamics import load_joint_dynamics
from cobot_drill.identification.calibrate import (
    Constraints,
    calibrate_global,
    calibrate_robust,
    coupled_deviation,
    joint_control_table,
    passive_start,
)
from cobot_drill.model.robots import load_named_robot

if __name__ == "__main__":
    cli.run(main)
