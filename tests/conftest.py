"""Shared fixtures: the robot model is loaded once per test session."""

from __future__ import annotations

import os

# One BLAS thread per test process (and the scripts it starts): the suite runs a worker per core
# (pytest-xdist), and OpenBLAS threads spinning against each other made numerical tests 5-40x
# slower (test_modal's coloured-noise case 3.4 s alone, 12-118 s beside a second worker). Set
# before NumPy loads OpenBLAS, which reads it once.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import pytest

from cobot_drill import Kinematics, load_robot
from cobot_drill.run.mujoco_log import restore_mujoco_log, route_mujoco_log


@pytest.fixture(scope="session", autouse=True)
def mujoco_log(tmp_path_factory):
    """MuJoCo's warnings of tests that provoke them go to a file of the session, never to
    MUJOCO_LOG.TXT in the working directory (the checkout)."""
    previous = route_mujoco_log(tmp_path_factory.mktemp("mujoco") / "MUJOCO_LOG.TXT")
    yield
    restore_mujoco_log(previous)


@pytest.fixture(scope="session")
def robot():
    """The ideal-joint iiwa ("the paper's assumptions": its T_i imposed), named explicitly: the
    tests written against the paper's T_i hold for it, whatever the default robot is."""
    return load_robot("iiwa7")


@pytest.fixture
def kin(robot):
    return Kinematics(robot)


#: The paper's identified T2, T4, T6 as (b1, b0, a1, a0) (paper eq. for T2, T4, T6), typed here
#: as the tests' independent reference (the package reads them from joint_dynamics.toml).
PAPER_T: dict[int, tuple[float, float, float, float]] = {
    2: (25.69, 749.3, 29.04, 752.7),
    4: (65.99, 1679.0, 72.97, 1723.0),
    6: (63.77, 6564.0, 95.39, 6513.0),
}
#: The paper's k2, k4, k6 (paper eq. G = kT).
PAPER_K: dict[int, float] = {2: -0.1896, 4: 1.6550, 6: -0.4654}

#: The time limit of a test's subprocess: a guard against a hang only, far above any expected run
#: time on a loaded 2-core machine (CI allows 90 minutes), never a speed check.
HANG_GUARD_S = 3600
