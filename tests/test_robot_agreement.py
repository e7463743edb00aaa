"""MuJoCo and Pinocchio, both loaded from the one MJCF, agree on kinematics and gravity."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from cobot_drill import constants as C

N_CONFIGS = 60


@pytest.fixture(scope="module")
def configs(robot):
    rng = np.random.default_rng(2024)
    return rng.uniform(robot.q_lower, robot.q_upper, size=(N_CONFIGS, C.N_ARM))


@pytest.mark.parametrize("site", [C.SITE_TCP, C.SITE_PAPER_REF, C.SITE_FT_INT, C.SITE_FT_H])
def test_site_pose_and_jacobian_agree(robot, kin, configs, site):
    model = robot.mj_model
    data = mujoco.MjData(model)
    sid = model.site(site).id
    jacp = np.zeros((3, model.nv))
    jacr = np.zeros((3, model.nv))
    for q in configs:
        data.qpos[robot.qpos_adr] = q
        mujoco.mj_forward(model, data)
        p, R = kin.fk(q, site)
        np.testing.assert_allclose(p, data.site_xpos[sid], atol=1e-9)
        np.testing.assert_allclose(R, data.site_xmat[sid].reshape(3, 3), atol=1e-9)
        mujoco.mj_jacSite(model, data, jacp, jacr, sid)
        J_mj = np.vstack([jacp, jacr])[:, robot.dof_adr]
        np.testing.assert_allclose(kin.jacobian(q, site), J_mj, atol=1e-9)


def test_gravity_and_mass_matrix_agree(robot, configs):
    model = robot.mj_model
    data = mujoco.MjData(model)
    pm = robot.pin_model
    pd = pm.createData()
    M_full = np.zeros((model.nv, model.nv))
    dofs = robot.dof_adr
    for q in configs:
        data.qpos[robot.qpos_adr] = q
        data.qvel[:] = 0
        mujoco.mj_forward(model, data)
        g_pin = pin.rnea(pm, pd, q, np.zeros(7), np.zeros(7))
        np.testing.assert_allclose(g_pin, data.qfrc_bias[dofs], atol=1e-6)
        mujoco.mj_fullM(model, data, M_full)
        np.testing.assert_allclose(pin.crba(pm, pd, q), M_full[np.ix_(dofs, dofs)], atol=1e-9)


def test_pinocchio_model_is_robot_and_tool_only(robot):
    pm = robot.pin_model
    assert pm.nq == C.N_ARM
    assert list(pm.names)[1:] == list(C.ARM_JOINTS)
    # Total mass: arm links 1..7 + tool; base link 0 is fixed; the hand is massless.
    total = sum(pm.inertias[i].mass for i in range(1, pm.njoints))
    mj = robot.mj_model
    arm_tool = [
        mj.body(n).mass[0]
        for n in [
            "iiwa_link_1",
            "iiwa_link_2",
            "iiwa_link_3",
            "iiwa_link_4",
            "iiwa_link_5",
            "iiwa_link_6",
            "iiwa_link_7",
            C.BODY_FT_ADAPTER,
            C.BODY_DRILL,
            C.BODY_HANDLE,
        ]
    ]
    assert total == pytest.approx(sum(arm_tool), abs=1e-12)
