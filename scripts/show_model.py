"""Print the model summary: bodies, joints, limits, sensors, sites, TCP pose at theta_nom, k_i."""

from __future__ import annotations

import argparse
import sys

from cobot_drill import CobotDrillError, load_robot
from cobot_drill import constants as C
from cobot_drill.summary import model_summary


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scene", default=C.SCENE_FILE, help="scene MJCF (default: %(default)s)")
    parser.add_argument("--robot", default=C.ROBOT_FILE, help="robot MJCF (default: %(default)s)")
    args = parser.parse_args(argv)
    try:
        robot = load_robot(args.scene, args.robot)
        print(model_summary(robot))
    except CobotDrillError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
