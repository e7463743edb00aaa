"""Robot definitions in scenarios/robots/: the iiwa and the Panda from example-robot-data, each one
model shared by MuJoCo and Pinocchio."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from cobot_drill import ConfigError, Kinematics, ModelError, load_robot
from cobot_drill import robots as R


@pytest.fixture(scope="module")
def panda():
    return R.load_named_robot("panda")


def test_robot_names_and_unknown_robot():
    assert {"iiwa7", "panda"} <= set(R.robot_names())
    with pytest.raises(ConfigError, match=r"unknown robot 'ur5'; valid robots: iiwa7, panda"):
        R.load_named_robot("ur5")


def test_named_iiwa_is_the_default_robot():
    a, b = R.load_named_robot("iiwa7"), load_robot()
    assert a.joint_names == b.joint_names and a.tcp_site == b.tcp_site
    np.testing.assert_array_equal(a.q_nom, b.q_nom)
    np.testing.assert_array_equal(a.tau_max, b.tau_max)
    assert a.ref_site == "paper_ref"


def test_panda_mujoco_and_pinocchio_agree(panda):
    m, pm = panda.mj_model, panda.pin_model
    d, pd = mujoco.MjData(m), pm.createData()
    kin = Kinematics(panda)
    sid = m.site("tcp").id
    jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    M = np.zeros((m.nv, m.nv))
    rng = np.random.default_rng(5)
    for q in rng.uniform(panda.q_lower, panda.q_upper, size=(50, 7)):
        d.qpos[panda.qpos_adr] = q
        d.qvel[:] = 0
        mujoco.mj_forward(m, d)
        p, Rm = kin.fk(q, "tcp")
        np.testing.assert_allclose(p, d.site_xpos[sid], atol=1e-9)
        np.testing.assert_allclose(Rm, d.site_xmat[sid].reshape(3, 3), atol=1e-9)
        mujoco.mj_jacSite(m, d, jacp, jacr, sid)
        np.testing.assert_allclose(kin.jacobian(q, "tcp"), np.vstack([jacp, jacr]), atol=1e-9)
        g = pin.rnea(pm, pd, q, np.zeros(7), np.zeros(7))
        np.testing.assert_allclose(g, d.qfrc_bias[panda.dof_adr], atol=1e-6)
        mujoco.mj_fullM(m, d, M)
        np.testing.assert_allclose(pin.crba(pm, pd, q), M, atol=1e-9)


def test_panda_model_from_the_urdf(panda):
    m = panda.mj_model
    assert panda.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    np.testing.assert_array_equal(panda.tau_max, [87, 87, 87, 87, 12, 12, 12])  # URDF efforts
    assert m.nq == 7  # fingers dropped
    # Meshes replaced by primitives: only capsules, spheres (and the floor plane).
    kinds = {mujoco.mjtGeom(t) for t in m.geom_type}
    assert kinds <= {
        mujoco.mjtGeom.mjGEOM_CAPSULE,
        mujoco.mjtGeom.mjGEOM_SPHERE,
        mujoco.mjtGeom.mjGEOM_PLANE,
    }
    assert m.nmesh == 0


def test_panda_nominal_tool_axis_and_k(panda):
    kin = Kinematics(panda)
    _, Rm = kin.fk(panda.q_nom, panda.tcp_site)
    assert Rm[:, 2] @ [1, 0, 0] > np.cos(np.radians(0.01))  # tool along base +x
    k = kin.jacobian_coefficients(panda.q_nom, panda.ref_site, panda.drilling_axis)
    assert k.sum() == pytest.approx(1.0, abs=1e-9)
    # Found from the Jacobian, nothing hard-coded (k1 ~ -4e-5 from rounding q_nom to 1e-6 rad).
    assert kin.moving_joints(panda.q_nom, panda.ref_site) == (2, 3, 4, 6)
    iiwa = load_robot()
    assert Kinematics(iiwa).moving_joints(iiwa.q_nom, iiwa.ref_site) == (2, 4, 6)


def test_missing_example_robot_data_is_a_clear_error(monkeypatch):
    def missing():
        raise ModelError("the example-robot-data package is not installed")

    monkeypatch.setattr(R, "example_robot_data_dir", missing)
    with pytest.raises(ModelError, match="example-robot-data package is not installed"):
        R.load_named_robot("panda")


def test_robot_file_validation(tmp_path, monkeypatch):
    monkeypatch.setattr(R, "robots_dir", lambda: tmp_path)
    (tmp_path / "bad.toml").write_text(
        '[robot]\nsource = "mjcf"\nrobot_file = "iiwa7.xml"\n'
        'joints = ["j1"]\nq_nom = [0.0]\ncolour = 1\n'
    )
    with pytest.raises(ConfigError, match=r"bad\.toml: \[robot\]: unknown key 'colour'"):
        R.load_robot_spec("bad")
    (tmp_path / "short.toml").write_text(
        '[robot]\nsource = "mjcf"\nrobot_file = "iiwa7.xml"\njoints = ["j1", "j2"]\nq_nom = [0.0]\n'
    )
    with pytest.raises(ConfigError, match=r"q_nom has 1 angles for 2 joints"):
        R.load_robot_spec("short")
