"""Kinematics against the paper's numbers and round trips."""

from __future__ import annotations

import numpy as np
import pytest

from cobot_drill import THETA_NOM, KinematicsError
from cobot_drill import constants as C


def test_jacobian_coefficients_match_paper(kin):
    """The paper's k2, k4, k6 (eq. G = k2 T2 + k4 T4 + k6 T6) at theta_nom and paper_ref."""
    k = kin.jacobian_coefficients(THETA_NOM, C.SITE_PAPER_REF)
    assert k[1] == pytest.approx(-0.1896, abs=5e-4)
    assert k[3] == pytest.approx(1.6550, abs=5e-4)
    assert k[5] == pytest.approx(-0.4654, abs=5e-4)
    np.testing.assert_allclose(k[[0, 2, 4, 6]], 0.0, atol=1e-9)
    assert k.sum() == pytest.approx(1.0, abs=1e-12)


def test_jacobian_coefficients_sum_to_one_anywhere(kin, robot):
    rng = np.random.default_rng(7)
    for _ in range(10):
        q = rng.uniform(robot.q_lower * 0.8, robot.q_upper * 0.8)
        assert kin.jacobian_coefficients(q, C.SITE_TCP).sum() == pytest.approx(1.0, abs=1e-9)


def test_ik_round_trips_over_drilling_workspace(kin):
    """+-150 mm in y and z; in x from -150 mm to +10 mm (the drive starts 95 mm behind theta_nom
    and the hole is 5 mm deep; further ahead the arm runs out of reach, next test)."""
    p0, R0 = kin.fk(THETA_NOM, C.SITE_TCP)
    offsets = np.linspace(-0.15, 0.15, 5)
    worst = 0.0
    for dx in np.linspace(-0.15, 0.01, 5):
        for dy in offsets:
            for dz in offsets:
                target = p0 + [dx, dy, dz]
                q = kin.ik(target, R0, THETA_NOM)
                p, R = kin.fk(q, C.SITE_TCP)
                worst = max(worst, np.linalg.norm(p - target))
                np.testing.assert_allclose(R, R0, atol=1e-6)
    assert worst <= 1e-6


def test_reach_limit_ahead_of_theta_nom(kin):
    """At fixed orientation J6 moves with the tip; J2-J6 is at most 0.8 m and already 0.739 m at
    theta_nom, so the tip can advance at most ~61 mm along +x."""
    p0, R0 = kin.fk(THETA_NOM, C.SITE_TCP)
    ref = kin.fk(THETA_NOM, C.SITE_PAPER_REF)[0]  # on the flange axis, 0.152 m below J6
    j6 = ref + [0, 0, 0.152]
    room = np.sqrt(0.8**2 - (j6[2] - 0.34) ** 2) - j6[0]
    assert room == pytest.approx(0.0614, abs=5e-4)
    kin.ik(p0 + [0.05, 0, 0], R0, THETA_NOM)
    with pytest.raises(KinematicsError, match="unreachable"):
        kin.ik(p0 + [0.065, 0, 0], R0, THETA_NOM)


def test_ik_path_along_drilling_axis(kin):
    p0, R0 = kin.fk(THETA_NOM, C.SITE_TCP)
    path = p0 + np.outer(np.linspace(-C.DRIVE_DISTANCE_M, 0.005, 51), [1, 0, 0])
    qs, q = [], THETA_NOM
    for p in path:  # each point warm-started from the previous solution
        q = kin.ik(p, R0, q)
        qs.append(q)
    for q, p in zip(qs, path, strict=True):
        np.testing.assert_allclose(kin.fk(q, C.SITE_TCP)[0], p, atol=1e-6)
    # Steps stay small: the redundant arm does not jump between IK branches.
    assert np.max(np.abs(np.diff(qs, axis=0))) < 0.05


def test_ik_unreachable_target_raises(kin):
    _, R0 = kin.fk(THETA_NOM, C.SITE_TCP)
    with pytest.raises(KinematicsError, match="unreachable"):
        kin.ik(np.array([2.0, 0.0, 0.2]), R0, THETA_NOM)


def test_fk_rejects_configuration_outside_limits(kin):
    q = THETA_NOM.copy()
    q[3] = -2.5
    with pytest.raises(KinematicsError, match=r"joint j4 = -2\.5.*outside its limits \[-2\.0944"):
        kin.fk(q)


@pytest.mark.parametrize("band", [(0.0, 1e-6), (1e-6, 1e-3), (1e-3, 3.1), (3.1, np.pi - 1e-9)])
def test_ik_steps_pose_error_is_the_rotation_vector(kin, robot, band):
    """The IK step's orientation error at q is log(R_t Rᵀ): against rotation vectors drawn
    (axis × angle, exp by Rodrigues' formula), small angles and near π included."""
    from cobot_drill.model.kinematics import _dls_step

    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(200):
        axis = rng.standard_normal(3)
        axis /= np.linalg.norm(axis)
        rv = axis * rng.uniform(*band)
        K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        th = np.linalg.norm(rv)
        Rd = np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K
        R = np.linalg.qr(rng.standard_normal((3, 3)))[0] * np.array([1, 1, -1])
        R *= np.sign(np.linalg.det(R))
        err, q_new = np.empty(6), np.empty(robot.n_joints)
        J = np.zeros((6, robot.n_joints))
        e = _dls_step(J, np.zeros(3), Rd @ R, np.zeros(3), R, robot.q_nom, robot.q_lower,
                       robot.q_upper, 1e-12, q_new, err)  # fmt: skip
        assert e == pytest.approx(np.linalg.norm(err))
        worst = max(worst, np.abs(err[3:] - rv).max())
    assert worst < 1e-13


def test_ik_step_moves_toward_the_target(kin, robot):
    """Steps from a 1 mm pose error converge quadratically (Newton): each error a small fraction of
    the one before, the first reported error the pose error at q."""
    q = robot.q_nom
    p, R = kin.fk(q)
    offset = np.array([1e-3, -5e-4, 2e-4])
    q1, e0 = kin.ik_step(p + offset, R, q)
    q2, e1 = kin.ik_step(p + offset, R, q1)
    _, e2 = kin.ik_step(p + offset, R, q2)
    assert e0 == pytest.approx(np.linalg.norm(offset), rel=1e-12)
    assert e1 < 1e-2 * e0 and e2 < 1e-2 * e1


def test_ik_step_refuses_a_target_of_the_wrong_shape(kin, robot):
    """The step's kernel indexes without bounds checks: a 2-vector or a 3x2 target is an error."""
    p, R = kin.fk(robot.q_nom)
    with pytest.raises(KinematicsError, match="3-vector position and a 3x3 rotation"):
        kin.ik_step(p[:2], R, robot.q_nom)
    with pytest.raises(KinematicsError, match="3-vector position and a 3x3 rotation"):
        kin.ik_step(p, R[:, :2], robot.q_nom)
