"""Calibrate the elastic joints' controller of a robot to its T_i (docs/jpc.md): prints the
[joint_control] table for scenarios/robots/<robot>.toml (paste it over the old one).

From the robot's current gains (default) or, with --from-scratch, from a stable start in the
torque-feedback form: the gains refined on the coupled arm's sampled small-signal model so that
each joint's reported response matches its T_i over 0.01-20 Hz, stable with a 5 kg hand and a
50000 N/m board, each link held at least as stiffly as its T_i's mode implies
(cobot_drill.identification.calibrate.calibrate_robust); the command's velocity and acceleration
fed forward. Exit status: 0 done, 2 bad input.
"""

from __future__ import annotations

import argparse
import sys

from cobot_drill.control.joint_dynamics import load_joint_dynamics
from cobot_drill.identification.calibrate import (
    calibrate_robust,
    coupled_deviation,
    joint_control_table,
    passive_start,
)
from cobot_drill.model.robots import load_named_robot, robot_names


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--robot", default="iiwa7_physical")
    ap.add_argument("--from-scratch", action="store_true")
    ap.add_argument("--evaluations", type=int, default=40)
    args = ap.parse_args()
    if args.robot not in robot_names():
        print(f"--robot {args.robot!r}: valid robots: {', '.join(robot_names())}", file=sys.stderr)
        return 2
    robot = load_named_robot(args.robot)
    if not robot.elastic or (robot.joint_control is None and not args.from_scratch):
        print(f"--robot {args.robot!r}: needs elastic joints (and gains, or --from-scratch)",
              file=sys.stderr)  # fmt: skip
        return 2
    dyn = load_joint_dynamics(robot.joint_dynamics, robot.n_joints)
    targets = {j: dyn.tf(j) for j in range(1, robot.n_joints + 1)}
    # the joints the paper identified count fully, the assumed ones at 0.2
    weights = {j: 1.0 if t.source == "paper" else 0.2 for j, t in targets.items()}
    start = passive_start(robot, targets) if args.from_scratch else robot.joint_control.matrix
    start[7:] = 0.0  # no jerk or snap feed-forward
    G = calibrate_robust(robot, start, targets, weights, max_nfev=args.evaluations)
    print(joint_control_table(G, coupled_deviation(robot, G, targets)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
