"""The spring-like, drillable workpiece: MuJoCo contact force = k_e x compression, cutting law."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from cobot_drill import THETA_NOM, ConfigError
from cobot_drill import constants as C
from cobot_drill.control.jpc import JointPositionController, load_joint_dynamics
from cobot_drill.world.sim import ArmSimulator
from cobot_drill.world.workpiece import Material, Workpiece, load_material


@pytest.fixture
def pressed(robot, kin):
    """The JPC holds the bit tip 2 mm into hole 1's cutting face."""
    model = mujoco.MjModel.from_xml_path(str(robot.scene_path))
    r = dataclasses.replace(robot, mj_model=model)
    wp = Workpiece(model, load_material())
    sim = ArmSimulator(r, JointPositionController(r, load_joint_dynamics()))
    sim.reset(THETA_NOM)
    wp.select_hole(sim.data, 1, teleport=True)
    p0, R0 = kin.fk(THETA_NOM)
    q = kin.ik(p0 + [0.002, 0, 0], R0, THETA_NOM)
    for _ in range(2000):
        sim.tick(q)
    return sim, wp, p0


def test_static_contact_force_is_k_e_times_compression(pressed):
    sim, wp, p0 = pressed
    k_e = wp.material.k_e
    F_contact = wp.contact_force(sim.data)
    compression = wp.face_x(sim.data) - wp.depth[1]
    assert F_contact > 10.0
    assert F_contact == pytest.approx(k_e * compression, rel=0.02)
    # The stiffness the bit feels (force over tip penetration beyond the surface) is k_e too:
    # the contact itself adds little compliance.
    tip = sim.data.site(C.SITE_TCP).xpos[0] - p0[0]
    assert F_contact / tip == pytest.approx(k_e, rel=0.02)


def test_both_sensors_feel_the_contact(pressed):
    sim, wp, _ = pressed
    d = sim.data
    R = d.site(C.SITE_FT_INT).xmat.reshape(3, 3)
    f_world = R @ d.sensor(C.SENSOR_F_INT).data
    # MuJoCo reports the wrench the tool exerts on the flange: +x when the board pushes back.
    assert f_world[0] == pytest.approx(wp.contact_force(d), rel=1e-3)


def test_cutting_law_against_closed_form(robot):
    """With the face held at x, thrust = k_e (x - d); d' = c (k_e (x - d) - F_th)."""
    model = mujoco.MjModel.from_xml_path(str(robot.scene_path))
    mat = Material(
        "test_board", k_e=16599.0, cut_rate=6.8e-5, thrust_threshold=8.0, thickness=0.010
    )
    wp = Workpiece(model, mat)
    data = mujoco.MjData(model)
    x = 0.003
    data.qpos[wp.qadr[0]] = x
    dt, n = 1e-4, 20000
    for _ in range(n):
        wp.step(data, dt)
    lam = mat.cut_rate * mat.k_e
    d_inf = x - mat.thrust_threshold / mat.k_e
    expected = d_inf * (1 - np.exp(-lam * n * dt))
    assert wp.depth[0] == pytest.approx(expected, rel=2e-3)
    assert model.qpos_spring[wp.qadr[0]] == wp.depth[0]  # the spring's rest moves with the hole
    # Below the threshold nothing is cut.
    wp.reset_board()
    data.qpos[wp.qadr[0]] = 0.5 * mat.thrust_threshold / mat.k_e
    wp.step(data, 0.1)
    assert wp.depth[0] == 0.0


def test_break_through_is_reported(robot):
    model = mujoco.MjModel.from_xml_path(str(robot.scene_path))
    wp = Workpiece(model, Material("test_board", cut_rate=1e-2, thickness=0.004))
    data = mujoco.MjData(model)
    data.qpos[wp.qadr[0]] = 0.02
    for _ in range(1000):
        wp.step(data, 1e-3)
    assert wp.broke_through[0] and not wp.broke_through[1:].any()
    assert wp.depth[0] == 0.004
    # Another hole of the same board is still drilled.
    wp.active = 1
    data.qpos[wp.qadr[1]] = 0.003
    wp.step(data, 1e-3)
    assert wp.depth[1] > 0.0


def test_stage_aligns_each_hole_with_the_bit(pressed):
    sim, wp, p0 = pressed
    assert wp.n_holes == 4  # the scene's cutting faces
    np.testing.assert_allclose(wp.hole_y, [-0.15, -0.05, 0.05, 0.15])
    for hole in range(wp.n_holes):
        wp.select_hole(sim.data, hole, teleport=True)
        mujoco.mj_forward(sim.model, sim.data)
        face = sim.data.geom(f"hole_{hole}_face_geom").xpos
        assert face[1] == pytest.approx(p0[1], abs=1e-9)
        assert face[2] == pytest.approx(p0[2], abs=1e-6)


def test_material_file_and_errors(tmp_path):
    m = load_material("strand_board")
    assert m.k_e + 401.0 == pytest.approx(17000.0)  # k_eq of the paper with k_h = 401
    assert load_material("stiff_board").k_e == pytest.approx(2 * m.k_e)
    with pytest.raises(ConfigError, match=r"unknown material 'oak'; valid: strand_board"):
        load_material("oak")
    bad = tmp_path / "mats.toml"
    bad.write_text("[soft]\nk_e = -5.0\n")
    with pytest.raises(ConfigError, match=r"mats\.toml: \[soft\]\.k_e = -5\.0 is outside"):
        load_material("soft", str(bad))
    bad.write_text("[soft]\nk_ee = 5.0\n")
    with pytest.raises(ConfigError, match=r"unknown key 'k_ee'"):
        load_material("soft", str(bad))


def test_denser_board_cuts_slower_and_later(robot):
    """With a uniform relative density ρ the cutting law is d' = (c/ρ)(k_e (x - d) - ρ F_th):
    the closed form of the uniform board with c/ρ and ρ F_th."""
    from cobot_drill.world.excitation import DensityProfile

    model = mujoco.MjModel.from_xml_path(str(robot.scene_path))
    mat = Material(
        "test_board", k_e=16599.0, cut_rate=6.8e-5, thrust_threshold=8.0, thickness=0.010
    )
    wp = Workpiece(model, mat)
    rho = 1.25
    wp.set_density(DensityProfile(np.full(10, rho), step_m=0.002))
    data = mujoco.MjData(model)
    x = 0.003
    data.qpos[wp.qadr[0]] = x
    dt, n = 1e-4, 20000
    for _ in range(n):
        wp.step(data, dt)
    lam = mat.cut_rate / rho * mat.k_e
    d_inf = x - rho * mat.thrust_threshold / mat.k_e
    assert wp.depth[0] == pytest.approx(d_inf * (1 - np.exp(-lam * n * dt)), rel=2e-3)


def test_density_profile_has_its_std_mean_and_correlation_length():
    from cobot_drill.world.excitation import PROFILE_STEP_M, DensityProfile

    std, ell = 0.10, 6e-4
    a = DensityProfile.draw(std, ell, 2.0, np.random.default_rng(0)).values  # 2 m: many strands
    assert a.min() > 0
    assert np.mean(a) == pytest.approx(1.0, abs=0.01)
    assert np.std(a) == pytest.approx(std, rel=0.05)
    g = np.log(a) - np.log(a).mean()
    lag = round(ell / PROFILE_STEP_M)  # autocorrelation exp(-1/2) at one correlation length
    r = np.mean(g[:-lag] * g[lag:]) / np.var(g)
    assert r == pytest.approx(np.exp(-0.5), abs=0.05)
    b = DensityProfile.draw(std, ell, 0.01, np.random.default_rng(0)).values
    np.testing.assert_array_equal(
        b, DensityProfile.draw(std, ell, 0.01, np.random.default_rng(0)).values
    )
    assert np.all(DensityProfile.draw(0.0, ell, 0.01, np.random.default_rng(0)).values == 1.0)
    p = DensityProfile(np.array([1.0, 2.0, 4.0]), step_m=1e-3)
    assert (p.at(-1.0), p.at(5e-4), p.at(1.5e-3), p.at(1.0)) == (1.0, 1.5, 3.0, 4.0)
    with pytest.raises(ValueError, match="positive"):
        DensityProfile(np.array([1.0, 0.0]))


def test_spindle_ripple_acts_on_the_active_face_in_proportion_to_the_thrust(robot):
    """The Board block adds F = -r * thrust * sin(2π f t + φ) on the active face, f = rpm/60 x
    flutes; without thrust there is no ripple."""
    import math

    from cobot_drill.loop.scheduler import Loop
    from cobot_drill.loop.world_blocks import Board
    from cobot_drill.world.excitation import SpindleParams

    sp = SpindleParams(speed_rpm=1500.0, flutes=2, ripple_fraction=0.1)
    assert sp.frequency_hz == 50.0
    model = mujoco.MjModel.from_xml_path(str(robot.scene_path))
    wp = Workpiece(model, Material("test_board", cut_rate=0.0))
    data = mujoco.MjData(model)
    wp.active = 2
    data.qpos[wp.qadr[2]] = 0.002  # the face held 2 mm in: thrust k_e * 2 mm
    board = Board([wp], [data], 1e-3, 0, sp)  # a batch of one board
    board.phase[0] = 0.4
    Loop([board], 1, batch=1)
    board.reset()
    w = board.w_faces[0]  # the faces' wrenches, (n_faces, 6)
    F = []
    for k in range(40):
        board.update(k, 0)
        F.append(w[2, 0])
    thrust = wp.material.k_e * 0.002
    t = np.arange(40) * 1e-3
    np.testing.assert_allclose(F, -0.1 * thrust * np.sin(2 * math.pi * 50.0 * t + 0.4), atol=1e-9)
    assert not np.any(np.delete(w, 2, axis=0))
    data.qpos[wp.qadr[2]] = 0.0
    board.update(40, 0)
    assert w[2, 0] == 0.0


def test_own_material_files(tmp_path):
    """A material of one's own: FILE:name (a file of several), FILE (a file of one), with or
    without .toml; a file of several without a name, an unknown name, a non-table: errors."""
    from cobot_drill.errors import ConfigError
    from cobot_drill.world.workpiece import load_material

    rest = (
        "b_e = 0.0\ncut_rate = 6.8e-5\nthrust_threshold = 8.0\nthickness = 0.01\n"
        "density_std = 0.1\ndensity_corr_length_m = 0.0006\n"
    )  # every key is required
    f = tmp_path / "mdf.toml"
    f.write_text(f"[mdf]\nk_e = 40000.0\n{rest}")
    assert load_material(str(f)).k_e == 40000.0
    assert load_material(str(f.with_suffix(""))).name == "mdf"
    two = tmp_path / "two.toml"
    two.write_text(f"[a]\nk_e = 20000.0\n{rest}[b]\nk_e = 30000.0\n{rest}")
    assert load_material(f"{two}:b").k_e == 30000.0
    with pytest.raises(ConfigError, match=r"two\.toml: holds 2 materials \(a, b\); name one"):
        load_material(str(two))
    with pytest.raises(ConfigError, match="unknown material 'c'; valid: a, b"):
        load_material(f"{two}:c")
    bad = tmp_path / "bad.toml"
    bad.write_text("x = 3\n")
    with pytest.raises(ConfigError, match=r"bad\.toml: \[x\] must be a table"):
        load_material(str(bad))
    with pytest.raises(ConfigError, match="a material name is needed"):
        load_material("")
    assert load_material().name == "strand_board"
