"""Calibrate the elastic joints' controller of a robot to its T_i (docs/jpc.md): prints the
[joint_control] table for scenarios/robots/<robot>.toml. Exit status: 0 done, 2 bad input."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from cobot_drill.control.joint_dynamics import load_joint_dynamics
from cobot_drill.errors import InputError
from cobot_drill.identification.calibrate import (
    calibrate_coupled,
    calibrate_joint,
    coupled_deviation,
    joint_control_table,
    joint_plants,
)
from cobot_drill.model.robots import load_named_robot, robot_names


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--robot", default="iiwa7_physical")
    args = ap.parse_args()
    if args.robot not in robot_names():
        print(f"--robot {args.robot!r}: valid robots: {', '.join(robot_names())}", file=sys.stderr)
        return 2
    robot = load_named_robot(args.robot)
    if not robot.elastic:
        raise InputError(f"--robot {args.robot!r} has no elastic joints")
    dyn = load_joint_dynamics(robot.joint_dynamics, robot.n_joints)
    gains = []
    for i, plant in enumerate(joint_plants(robot)):
        g, db, deg = calibrate_joint(plant, dyn.tfs[i])
        print(f"# j{i + 1} alone: {db:.3f} dB, {deg:.2f} deg", file=sys.stderr, flush=True)
        gains.append(g.as_vector())
    targets = {j: dyn.tf(j) for j in range(1, robot.n_joints + 1)}
    # the joints the paper identified count fully, the assumed ones at 0.3
    weights = {j: 1.0 if t.source == "paper" else 0.3 for j, t in targets.items()}
    G = calibrate_coupled(robot, np.array(gains).T, targets, weights)
    res = coupled_deviation(robot, G, targets)
    print(joint_control_table(G, res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
