"""Robot definitions in scenarios/robots/: the iiwa and the Panda from example-robot-data, each one
model shared by MuJoCo and Pinocchio."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from cobot_drill import ConfigError, Kinematics, ModelError, load_robot
from cobot_drill.model import robots as R


@pytest.fixture(scope="module")
def panda():
    return R.load_named_robot("panda")


def test_robot_names_and_unknown_robot():
    assert {"iiwa7", "iiwa7_paper_ideal", "panda"} <= set(R.robot_names())
    with pytest.raises(ConfigError, match=r"unknown robot 'ur5'; valid robots: iiwa7, iiwa7_pa"):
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


def test_an_unreadable_urdf_or_a_joint_without_child_is_a_model_error(tmp_path):
    import dataclasses

    spec = R.load_robot_spec("panda")
    (tmp_path / "bad.urdf").write_text("<robot><link name='a'/")
    (tmp_path / "nochild.urdf").write_text(
        "<robot name='x'><link name='a'/><joint name='j' type='fixed'><parent link='a'/></joint>"
        "</robot>"
    )
    for file, words in (("bad.urdf", "not a readable URDF"), ("nochild.urdf", "joint 'j' has no")):
        urdf = dataclasses.replace(spec.urdf, path=str(tmp_path / file))  # absolute: this file
        with pytest.raises(ModelError, match=f"{file}: {words}"):
            R.urdf_spec(dataclasses.replace(spec, urdf=urdf))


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


@pytest.mark.parametrize("name", ["panda", "panda_physical"])
def test_panda_identification_recovers_its_configured_dynamics(panda, name):
    """The same pipeline on the second arm: the joints found from the Jacobian are measured and
    their fits match the configured T_i within the iiwa's tolerances (0.5 dB, 3°); with its
    public joint physics (Gaz et al.'s friction, Franka's rotor inertias) too."""
    from cobot_drill.control.jpc import load_joint_dynamics
    from cobot_drill.identification import SweepConfig, identify, tf21_response

    panda = panda if name == "panda" else R.load_named_robot(name)
    dyn = load_joint_dynamics(panda.joint_dynamics)
    joints = Kinematics(panda).moving_joints(panda.q_nom, panda.ref_site)
    cfg = SweepConfig(
        joints=joints, fmin=0.5, fmax=20.0, nfreq=8, multisine_below_hz=0.0, workers=1
    )
    ident = identify(panda, dyn, cfg, panda.q_nom)
    dense = np.geomspace(0.01, 20.0, 300)
    for j in joints:
        tf = dyn.tf(j)
        target = np.array([tf.b1, tf.b0, tf.a1, tf.a0])
        assert not ident.sweep.frf[j].flagged.any()
        r = ident.fits[j].freqresp(dense) / tf21_response(target, dense)
        assert np.max(np.abs(20 * np.log10(np.abs(r)))) <= 0.5, j
        assert np.max(np.abs(np.degrees(np.angle(r)))) <= 3.0, j
    assert set(ident.G.k) == set(joints)
    assert ident.G.phase_margin_deg() > 0


def test_panda_physical_has_the_public_joint_physics():
    p = R.load_robot_spec("panda_physical").physics
    assert not p.elastic and p.friction and p.armature
    r = R.load_named_robot("panda_physical")
    np.testing.assert_allclose(r.pin_model.armature, p.armature_kg_m2)  # the JPC's model knows it
    np.testing.assert_allclose(r.mj_model.dof_armature[r.dof_adr], p.armature_kg_m2)
    np.testing.assert_allclose(r.mj_model.dof_damping[r.dof_adr], p.viscous_N_m_s_per_rad)
    assert "Gaz" in p.sources.coulomb and "NOT PUBLIC" in p.sources.stiffness


def test_panda_maps_from_its_configured_G(tmp_path):
    from cobot_drill.analysis import MapGrid, load_analysis_config, stability_map
    from cobot_drill.report.maps import resolve_plant

    G = resolve_plant("panda")
    assert "panda" in G.source and set(G.k) == {2, 3, 4, 6}
    smap = stability_map(G, 17000.0, MapGrid(n_m=30, n_b=30), filt=load_analysis_config().filter)
    assert smap.robust.any() and not smap.robust.all()
    from cobot_drill.analysis import AnalysisError

    with pytest.raises(AnalysisError, match="the paper's G belongs to the iiwa"):
        resolve_plant("panda", "paper")


@pytest.mark.parametrize("script", ["identify.py", "stability_map.py", "transparency_map.py"])
def test_scripts_take_robot_and_reject_unknown_ones(script, tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scripts" / script
    r = subprocess.run(
        [sys.executable, str(path), "--robot", "ur5", "--out", str(tmp_path / "x")],
        capture_output=True,
        text=True,
        cwd="/",
    )
    assert r.returncode == 2 and f"valid robots: {', '.join(R.robot_names())}" in r.stderr
    assert not (tmp_path / "x").exists()


def test_stability_map_script_for_the_panda(tmp_path):
    import json
    import subprocess
    import sys
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scripts" / "stability_map.py"
    out = tmp_path / "map"
    r = subprocess.run(
        [
            sys.executable,
            str(path),
            "--robot",
            "panda",
            "--n-m",
            "20",
            "--n-b",
            "20",
            "--n-robust",
            "0",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        cwd="/",
    )
    assert r.returncode == 0, r.stderr
    doc = json.loads((out / "stability_map.json").read_text())
    assert doc["plant"] == "panda: configured T_i at tcp"


def test_paper_ideal_variant_moves_the_tool_point_and_the_tool_mass():
    """[variant]: the bit tip, the handle's line and the board at the paper's point; the tool's
    mass before the F_int sensor (the arm's load and the scene's total mass unchanged); MuJoCo
    and Pinocchio still one model (mass matrix, Jacobian at the new tip)."""
    from cobot_drill.identification.plant import jacobian_k, tool_mass_beyond_sensor

    a, v = R.load_named_robot("iiwa7"), R.load_named_robot("iiwa7_paper_ideal")
    m, d = v.mj_model, mujoco.MjData(v.mj_model)
    d.qpos[:7] = v.q_nom
    mujoco.mj_kinematics(m, d)
    np.testing.assert_allclose(d.site_xpos[m.site("tcp").id], d.site_xpos[m.site("paper_ref").id],
                               atol=1e-12)  # fmt: skip
    # The handle's grip on the tool axis through the new tip, 0.32 m behind it as before.
    axis = d.site_xmat[m.site("tcp").id].reshape(3, 3)[:, 0]
    rel = d.xpos[m.body("handle").id] - d.site_xpos[m.site("tcp").id]
    assert np.linalg.norm(np.cross(rel, axis)) < 1e-9
    # The board's face where the tip is, as it was for the default robot.
    ma, da = a.mj_model, mujoco.MjData(a.mj_model)
    da.qpos[:7] = a.q_nom
    mujoco.mj_kinematics(ma, da)
    face = "stage_base"
    np.testing.assert_allclose(
        d.xpos[m.body(face).id] - d.site_xpos[m.site("tcp").id],
        da.xpos[ma.body(face).id] - da.site_xpos[ma.site("tcp").id], atol=1e-12,
    )  # fmt: skip
    assert tool_mass_beyond_sensor(a) == pytest.approx(2.15)
    assert tool_mass_beyond_sensor(v) == 0.0
    assert m.body_subtreemass[0] == pytest.approx(ma.body_subtreemass[0], abs=1e-12)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fwdPosition(m, d)
    mujoco.mj_fullM(m, d, M)
    Mp = pin.crba(v.pin_model, v.pin_model.createData(), v.q_nom)
    np.testing.assert_allclose(np.triu(Mp), np.triu(M[:7, :7]), atol=1e-9)
    # The loop's point is the paper's: the k_i at the tip are the paper's.
    np.testing.assert_allclose(jacobian_k(v, site="tcp"), jacobian_k(a, site="paper_ref"),
                               atol=1e-9)  # fmt: skip
    assert v.new_scene_model().opt.timestep == 0.00025


def test_variant_errors():
    with pytest.raises(ConfigError, match=r"VariantSpec\.tool_mass = 'half' is not one of"):
        R.VariantSpec(tool_mass="half")
    with pytest.raises(ConfigError, match=r"VariantSpec\.timestep_s = 0\.01 is outside"):
        R.VariantSpec(timestep_s=0.01)
    with pytest.raises(ConfigError, match=r"timestep_s = 0\.0003 must divide the JPC's 1 ms tick"):
        R.VariantSpec(timestep_s=0.0003)


def test_joint_dynamics_base_keeps_one_copy_of_the_paper_tfs(tmp_path):
    """The paper-ideal JPC takes its T_i from joint_dynamics.toml (``base``) and only its servo
    differs; a base must be a scenario name, one level deep."""
    from cobot_drill.control.joint_dynamics import load_joint_dynamics

    a, v = load_joint_dynamics(), load_joint_dynamics("joint_dynamics_paper_ideal")
    assert a.joints == v.joints
    assert (v.servo.omega, v.servo.zeta) == (1000.0, 0.7) != (a.servo.omega, a.servo.zeta)
    bad = tmp_path / "jd.toml"
    bad.write_text('base = "joint_dynamics.toml"\n')
    with pytest.raises(ConfigError, match=r"jd\.toml: base = 'joint_dynamics\.toml' must name"):
        load_joint_dynamics(bad)
    bad.write_text('base = "joint_dynamics_paper_ideal"\n')
    with pytest.raises(ConfigError, match="has a base itself; one level only"):
        load_joint_dynamics(bad)
