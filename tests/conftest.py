"""Shared fixtures: the robot model is loaded once per test session."""

from __future__ import annotations

import pytest

from cobot_drill import Kinematics, load_robot


@pytest.fixture(scope="session")
def robot():
    return load_robot()


@pytest.fixture
def kin(robot):
    return Kinematics(robot)
