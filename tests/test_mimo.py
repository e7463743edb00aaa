"""K(s) = J T(s) J† as a MIMO object and the coupled Cartesian admittance loop (issue 27, items 2,
4 and 7): K's (x, x) entry is today's G, the poles of the python-control interconnection against
the return difference det(I + L), and the one-axis analysis as the special case."""

from __future__ import annotations

import numpy as np
import pytest

from cobot_drill.analysis.errors import AnalysisError
from cobot_drill.analysis.loop import Corner, ScalarLoop, corners_from_bounds
from cobot_drill.analysis.mimo import PAPER_STAND_INS, Admittance3, paper_joints
from cobot_drill.analysis.plant import paper_joint_tf_coefficients
from cobot_drill.control.filters import admittance_digital, butterworth_digital
from cobot_drill.control.jpc import load_joint_dynamics
from cobot_drill.identification.plant import (
    SimPlantOptions,
    configured_plant,
    jacobian_k,
    plant_from_fits,
    sim_loop,
)
from cobot_drill.model.robots import load_named_robot
from cobot_drill.report.cartesian import paper_mimo_loop, sim_mimo_loop

F_HZ = np.array([0.01, 0.3, 1.0, 4.7, 20.0, 150.0])
CORNERS = corners_from_bounds()


@pytest.fixture(scope="module")
def robot():
    """The ideal arm (the paper's T_i imposed as the JPC's prefilter), named explicitly."""
    return load_named_robot("iiwa7")


@pytest.fixture(scope="module")
def sim(robot):
    return sim_mimo_loop(robot)


@pytest.fixture(scope="module")
def paper(robot):
    return paper_mimo_loop(robot)


def _rel(a, b):
    return np.max(np.abs(np.asarray(a) - np.asarray(b)) / np.abs(np.asarray(b)))


def test_k_xx_is_todays_g_at_the_tool_point(robot, sim):
    """The simulated arm's K(x, x) equals configured_plant's G = Σ k_i T_i at the tcp to 1e-9."""
    g = configured_plant(robot, load_joint_dynamics(robot.joint_dynamics), site=robot.tcp_site)
    K = sim.plant.ss()
    ref = g.freqresp(F_HZ)
    k_ss = np.array([K(2j * np.pi * f)[0, 0] for f in F_HZ])
    assert _rel(k_ss, ref) < 1e-9
    assert _rel(sim.plant.freqresp(F_HZ)[:, 0, 0], ref) < 1e-9
    assert (
        _rel(np.array([sim.plant.translational()(2j * np.pi * f)[0, 0] for f in F_HZ]), ref) < 1e-9
    )


def test_k_xx_is_the_papers_g_of_the_jacobian_k(robot, paper):
    """The paper's K(x, x) (stand-ins for 1, 3, 5, 7) is Σ k_i T_i of T2, T4, T6 at paper_ref."""
    tfs = paper_joint_tf_coefficients()
    g = plant_from_fits(tfs, jacobian_k(robot), "paper T_i", robot.ref_site)
    assert _rel(paper.plant.freqresp(F_HZ)[:, 0, 0], g.freqresp(F_HZ)) < 1e-9
    np.testing.assert_allclose(paper.plant.weights(0, 0)[[1, 3, 5]], [-0.1896, 1.6550, -0.4654],
                               atol=5e-5)  # fmt: skip


def test_j_jpinv_is_identity_and_each_diagonal_entrys_k_i_sum_to_one(sim):
    J, Jp = sim.plant.J, sim.plant.J_pinv
    np.testing.assert_allclose(J @ Jp, np.eye(6), atol=1e-12)
    assert sim.plant.ss().ninputs == sim.plant.ss().noutputs == 6
    assert sim.plant.translational().noutputs == 3
    for r in range(6):  # the k_i of each diagonal entry sum to 1
        assert sim.plant.weights(r, r).sum() == pytest.approx(1.0, abs=1e-12)


def test_stand_ins_are_the_same_drive_and_overridable():
    tfs, src = paper_joints()
    p = paper_joint_tf_coefficients()
    assert dict(PAPER_STAND_INS) == {1: 2, 3: 4, 5: 4, 7: 6}
    assert tfs[1] == p[2] and tfs[3] == p[4] and tfs[5] == p[4] and tfs[7] == p[6]
    assert src[2] == "paper" and "T_2" in src[1]
    tfs2, _ = paper_joints(stand_ins={1: 6, 3: 6, 5: 6, 7: 6})
    assert tfs2[1] == p[6]
    with pytest.raises(AnalysisError, match="joint 1"):
        paper_joints(stand_ins={3: 4, 5: 4, 7: 6})


def test_full_admittance_modes_rebuild_y():
    M = np.array([[20.0, 3.0, 0.0], [3.0, 30.0, 1.0], [0.0, 1.0, 25.0]])
    B = np.array([[700.0, 50.0, 10.0], [50.0, 900.0, 0.0], [10.0, 0.0, 800.0]])
    W, m, b = Admittance3(M.tolist(), B.tolist()).modes()
    s = 3.0 + 7.0j
    Y = (W / (m * s + b)) @ W.T
    np.testing.assert_allclose(Y, np.linalg.inv(M * s + B), rtol=1e-12)


def _l_of_z(loop, adm, corner, k_eq, z):
    """L(z) = Z(z) I(z) Y(z) z^−d H(z) from the blocks' own formulas (no python-control)."""
    s = loop.sampling
    Ad, Bd, Cd, Dd = (np.asarray(x) for x in (
        loop.plant_system(corner, k_eq).A, loop.plant_system(corner, k_eq).B,
        loop.plant_system(corner, k_eq).C, loop.plant_system(corner, k_eq).D))  # fmt: skip
    Z = Cd @ np.linalg.solve(z * np.eye(Ad.shape[0]) - Ad, Bd) + Dd
    nh, dh = butterworth_digital(loop.filt.fc_hz, s.fs_hz, loop.filt.order)
    W, ms, bs = adm.modes()
    y = [np.polyval(n, z) / np.polyval(d, z)
         for n, d in (admittance_digital(m, b, s.fs_hz, s.admittance_method)
                      for m, b in zip(ms, bs, strict=True))]  # fmt: skip
    scalar = np.polyval(nh, z) / np.polyval(dh, z) * z ** (-s.delay_samples) * s.dt_s * z / (z - 1)
    return Z @ (W * (np.array(y) * scalar)) @ W.T


@pytest.mark.parametrize(("arm", "which"), [("sim", "isotropic"), ("sim", "full"),
                                            ("phys", "isotropic")])  # fmt: skip
def test_interconnection_poles_against_the_return_difference(request, arm, which):
    """det(zI − A_cl) = det(zI − A_K) det(zI − A_Z) det(I + L(z)) on a contour, and
    σ_min(I + L(p)) ≈ 0 at the least damped closed-loop poles: python-control's feedback of
    the MIMO blocks against L evaluated block by block (the ideal arm; the physical arm's
    sampled 3-D tick map)."""
    sim = request.getfixturevalue(arm)
    if which == "isotropic":
        adm = Admittance3.isotropic(20.0, 650.0)
    else:
        adm = Admittance3([[20, 2, 1], [2, 25, 0], [1, 0, 30]], [[650, 40, 0], [40, 700, 20],
                                                                  [0, 20, 600]])  # fmt: skip
    corner, k = Corner(5.0, 41.0), 17000.0
    cl = sim.closed_loop(adm, corner, k)
    ctrl, plant = sim.controller(adm), sim.plant_system(corner, k)
    for z in 1.05 * np.exp(1j * np.linspace(0.1, 3.0, 5)):
        lhs = np.linalg.slogdet(z * np.eye(cl.nstates) - cl.A)
        r1 = np.linalg.slogdet(z * np.eye(ctrl.nstates) - ctrl.A)
        r2 = np.linalg.slogdet(z * np.eye(plant.nstates) - plant.A)
        rd = np.linalg.det(np.eye(3) + _l_of_z(sim, adm, corner, k, z))
        assert lhs[1] == pytest.approx(r1[1] + r2[1] + np.log(abs(rd)), abs=1e-6)
        assert lhs[0] == pytest.approx(r1[0] * r2[0] * rd / abs(rd), abs=1e-6)
    p = cl.poles()
    p = p[np.argsort(-np.abs(p))][:6]  # the slowest (closest to the unit circle)
    for z in p:
        sv = np.linalg.svd(np.eye(3) + _l_of_z(sim, adm, corner, k, z), compute_uv=False)
        assert sv[-1] / sv[0] < 1e-5, (z, sv)


def test_held_axes_and_diagonal_k_give_the_scalar_poles(robot, paper):
    """y, z held and K diagonal: the paper's x loop's poles contain the roots of the scalar χ."""
    tfs = paper_joint_tf_coefficients()
    g = plant_from_fits(tfs, jacobian_k(robot), "paper T_i", robot.ref_site)
    scalar = ScalarLoop(g, filt=paper.filt)
    loop = paper.uncoupled()
    for corner, k in ((Corner(5.0, 41.0), 17000.0), (Corner(0.0, 0.0), 401.0)):
        mimo = loop.poles(Admittance3.axis(0, 50.0, 780.0), corner, k)
        for r in scalar.poles(50.0, 780.0, corner, k):
            assert np.min(np.abs(mimo - r)) < 1e-6 * max(1.0, abs(r)), r


def test_special_case_paper_boundary_equals_the_one_axis_analysis(robot, paper):
    """x admittance, y and z held: the paper's b_min equals the scalar loop's of the same G
    (bisection tolerance 1e-3 N·s/m), full K within 1e-4."""
    tfs = paper_joint_tf_coefficients()
    g = plant_from_fits(tfs, jacobian_k(robot), "paper T_i", robot.ref_site)
    scalar = ScalarLoop(g, filt=paper.filt)
    ax = lambda m, b: Admittance3.axis(0, m, b)  # noqa: E731
    for m in (20.0, 50.0):
        ref = scalar.lowest_stable_b(m, CORNERS, 17000.0)
        assert paper.uncoupled().lowest_stable_b(ax, m, CORNERS, [17000.0]) == pytest.approx(
            ref, abs=2e-3)  # fmt: skip
        assert paper.lowest_stable_b(ax, m, CORNERS, [17000.0]) == pytest.approx(ref, rel=1e-4)


def test_special_case_sim_boundary_within_one_percent_of_stability_map_sim(robot, sim):
    """x admittance, y and z held: the simulated robot's MIMO b_min within 1 % of the one-axis
    robust boundary of ``stability_map.py --plant sim`` (the sampled multibody ArmLoop)."""
    ref_model = sim_loop(robot, SimPlantOptions(), k_e=17000.0 - 401.0)
    ax = lambda m, b: Admittance3.axis(0, m, b)  # noqa: E731
    for m in (20.0, 50.0):
        ref = ref_model.lowest_stable_b(m, CORNERS, 17000.0)
        got = sim.lowest_stable_b(ax, m, CORNERS, [17000.0])
        assert got == pytest.approx(ref, rel=0.01), (m, got, ref)


def test_ideal_arm_force_path_is_the_one_axis_multibody_model(robot, sim):
    """The ideal arm's MIMO loop loads the one-axis sim plant's multibody model (the 1 kHz
    JPC's tick map, substeps) in 3-D: with the coupling dropped its x entry's b_min is the
    ArmLoop's (bisection tolerance), and its x loop's poles
    contain the one-axis sampled loop's."""
    from cobot_drill.analysis import arm_model as am

    one = sim_loop(robot, SimPlantOptions())
    ax = lambda m, b: Admittance3.axis(0, m, b)  # noqa: E731
    ref = one.lowest_stable_b(20.0, CORNERS, 17000.0)
    assert sim.uncoupled().lowest_stable_b(ax, 20.0, CORNERS, [17000.0]) == pytest.approx(
        ref, abs=2e-3)  # fmt: skip
    for corner, k in ((Corner(5.0, 41.0), 17000.0), (Corner(0.0, 0.0), 17000.0)):
        mimo = sim.uncoupled().poles(Admittance3.axis(0, 20.0, 600.0), corner, k)
        for r in am.poles(one.arm, 20.0, 600.0, corner, k, 401.0, one.filt, one.sampling):
            assert np.min(np.abs(mimo - r)) < 1e-6 * max(1.0, abs(r)), r


def test_a_direction_along_an_axis_is_that_axis_and_another_pose_moves_k(robot, paper):
    """Admittance3.direction(e_x) gives the x axis's b_min; at another pose K(x, x) is that
    pose's Σ k_i T_i (K at any pose)."""
    cs = (Corner(5.0, 41.0),)
    along = paper.lowest_stable_b(lambda m, b: Admittance3.direction((1, 0, 0), m, b), 20.0, cs,
                                  [17000.0])  # fmt: skip
    axis = paper.lowest_stable_b(lambda m, b: Admittance3.axis(0, m, b), 20.0, cs, [17000.0])
    assert along == pytest.approx(axis, abs=2e-3)
    q = np.asarray(robot.q_nom) + np.array([0.2, -0.1, 0.3, 0.15, -0.2, 0.1, 0.4])
    moved = paper_mimo_loop(robot, q=q)
    g = plant_from_fits(moved.plant.joints, jacobian_k(robot, q), "moved", robot.ref_site)
    assert _rel(moved.plant.freqresp(F_HZ)[:, 0, 0], g.freqresp(F_HZ)) < 1e-9
    assert _rel(moved.plant.freqresp(F_HZ)[:, 0, 0], paper.plant.freqresp(F_HZ)[:, 0, 0]) > 1e-3


def test_a_held_direction_needs_an_admittance_left():
    with pytest.raises(AnalysisError, match="every axis held"):
        Admittance3([[1, 0, 0]] * 3, [[1, 0, 0]] * 3, (True, True, True))
    with pytest.raises(AnalysisError, match="positive definite"):
        Admittance3([[1, 2, 0], [2, 1, 0], [0, 0, 1]], np.eye(3).tolist())


def test_cartesian_map_script_writes_each_axis_and_the_x_entry_agrees(tmp_path, capsys):
    """scripts/cartesian_map.py (two masses): per plant b_min per axis at each mass, the worst
    direction, the coupling's share, and the x entry within 1 % of the one-axis boundary."""
    import importlib.util
    import json
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scripts" / "cartesian_map.py"
    spec = importlib.util.spec_from_file_location("cartesian_map_script", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    argv = ["--robot", "iiwa7", "--n-m", "2", "--m-max", "40"]
    assert mod.main([*argv, "--out", str(tmp_path / "o")]) == 0
    doc = json.loads((tmp_path / "o" / "cartesian_map.json").read_text())
    assert "provenance" in doc and set(doc["plants"]) == {"sim", "paper"}
    for plant in doc["plants"].values():
        assert plant["masses_kg"] == [20.0, 40.0]
        for axis in ("x", "y", "z", "isotropic"):
            assert len(plant["b_min_N_s_per_m"][axis]) == 2
            assert len(plant["coupling_share"][axis]) == 2
        assert plant["worst_direction"] == ["x", "x"]
        assert max(abs(d) for d in plant["x_minus_one_axis_rel"]) < 0.01
    assert (tmp_path / "o" / "cartesian_map.png").is_file()
    assert "worst direction x" in capsys.readouterr().out


def test_cartesian_map_sim_loop_takes_the_configs_extra_delay(tmp_path):
    """--config's [sampled] delay_samples reaches the MIMO sim loop as it reaches the one-axis
    model: the x entry stays within 1 % of it (with delay 1 the MIMO loop ignored it: 3.25 %)."""
    import importlib.util
    import json
    from pathlib import Path

    import cobot_drill

    src = Path(cobot_drill.__file__).parent / "data" / "scenarios" / "analysis.toml"
    text = src.read_text()
    assert "delay_samples = 0" in text
    cfg = tmp_path / "delay.toml"
    cfg.write_text(text.replace("delay_samples = 0", "delay_samples = 1"))
    path = Path(__file__).resolve().parents[1] / "scripts" / "cartesian_map.py"
    spec = importlib.util.spec_from_file_location("cartesian_map_script", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    argv = ["--robot", "iiwa7", "--plants", "sim", "--n-m", "2", "--m-max", "40", "--config",
            str(cfg)]  # fmt: skip
    assert mod.main([*argv, "--out", str(tmp_path / "o")]) == 0
    plant = json.loads((tmp_path / "o" / "cartesian_map.json").read_text())["plants"]["sim"]
    assert plant["sampling"]["delay_samples"] == 1
    assert max(abs(d) for d in plant["x_minus_one_axis_rel"]) < 0.01


# --- the physical arm (iiwa7_physical): K = J T(z) J†, the multibody model loaded in 3-D ------
@pytest.fixture(scope="module")
def phys_robot():
    return load_named_robot("iiwa7_physical")


@pytest.fixture(scope="module")
def phys(phys_robot):
    return sim_mimo_loop(phys_robot, k_e=17000.0 - 401.0)


@pytest.fixture(scope="module")
def phys_one_axis(phys_robot):
    """The one-axis ``stability_map.py --robot iiwa7_physical --plant sim`` model (ArmLoop)."""
    return sim_loop(phys_robot, SimPlantOptions(), k_e=17000.0 - 401.0)


def test_physical_x_entry_is_the_one_axis_plant(phys, phys_one_axis):
    """The 3-D force path's x entry with the environment along x only (its one-axis model, the
    diagonal of the uncoupled loop) is ``ArmModel.plant`` continuous and ``sampled_plant``
    sampled to 1e-9 relative: the same equations in matrix form, so only rounding differs
    (measured 6e-15 continuous, 2e-13 sampled; the solves' conditioning allows more)."""
    from cobot_drill.analysis import arm_model as am

    corner, k = Corner(5.0, 41.0), 17000.0
    A, B, B1, C, D, E = phys.plant._path(phys.env, corner, k, 0)
    A1, b, b1, c, d, e = phys_one_axis.arm.plant(corner, k, 401.0)
    for f in (0.1, 1.0, 5.0, 20.0, 100.0):
        s = 2j * np.pi * f
        z3 = (C @ np.linalg.solve(s * np.eye(A.shape[0]) - A, B + s * B1) + D + s * E)[0, 0]
        z1 = c @ np.linalg.solve(s * np.eye(A1.shape[0]) - A1, b + s * b1) + d + s * e
        assert abs(z3 + z1) < 1e-9 * abs(z1), (f, z3, z1)  # Z = −F_int
    Az, Rp, Rn, Cm, Dp, Dn = am.sampled_plant(phys_one_axis.arm, corner, k, 401.0,
                                              phys_one_axis.sampling)  # fmt: skip
    Ad, Bd, Cd, Dd = phys.plant.sampled_path(phys.env, corner, k, phys.sampling, True)
    ns = Az.shape[0]
    Ao = np.block([[Az, Rp[:, None]], [np.zeros((1, ns + 1))]])
    Bo, Co = np.append(Rn, 1.0)[:, None], np.append(Cm, Dp)[None]
    for w in (0.01, 0.1, 0.5, 2.0):
        z = 1.05 * np.exp(1j * w)
        h1 = (Co @ np.linalg.solve(z * np.eye(ns + 1) - Ao, Bo))[0, 0] + Dn
        h3 = (Cd @ np.linalg.solve(z * np.eye(Ad.shape[0]) - Ad, Bd) + Dd)[0, 0]
        assert abs(h3 + h1) < 1e-9 * abs(h1), (w, h3, h1)


def test_physical_k_is_the_coupled_joint_response_with_unit_static_gain(phys_robot, phys):
    """T(z) per JPC tick: square n×n, coupled (off-diagonal entries), static gain I (the
    controller's integral action), so K(0) = J J† = I; its diagonal at 5 Hz within 3 dB / 15°
    of the joint's configured T_i (the calibration's target: the paper's for 2, 4, 6)."""
    p = phys.plant
    T = p.joint_ss()
    assert T.ninputs == T.noutputs == 7 and T.dt == pytest.approx(0.001)
    np.testing.assert_allclose(np.real(np.asarray(T.dcgain())), np.eye(7), atol=1e-9)
    np.testing.assert_allclose(np.real(p.freqresp(0.0)), np.eye(6), atol=1e-9)
    K5 = p.freqresp(5.0)
    assert abs(K5[2, 0]) > 0.1 * abs(K5[0, 0])  # x drives z at 5 Hz: the joints are coupled
    dyn = load_joint_dynamics(phys_robot.joint_dynamics)
    A, B, Cm = (np.asarray(x) for x in (T.A, T.B, T.C))
    z = np.exp(2j * np.pi * 5.0 * T.dt)
    Tz = Cm @ np.linalg.solve(z * np.eye(A.shape[0]) - A, B)
    for j in (2, 4, 6):
        r = Tz[j - 1, j - 1] / dyn.tf(j).freqresp(5.0)
        assert abs(20 * np.log10(abs(r))) < 3.0 and abs(np.degrees(np.angle(r))) < 15.0, (j, r)
    assert p.record()["K0_diag"] == pytest.approx([1.0] * 6, abs=1e-9)


def test_physical_boundary_one_axis_and_coupled(phys, phys_one_axis):
    """x admittance, y and z held: with the coupling dropped the x entry is the one-axis robust
    boundary (bisection tolerance); with it, within 1 % at m = 20 and 50 (measured +0.34 %,
    +0.43 %: the lateral hand on the coupled arm)."""
    ax = lambda m, b: Admittance3.axis(0, m, b)  # noqa: E731
    ref = phys_one_axis.lowest_stable_b(20.0, CORNERS, 17000.0)
    assert phys.uncoupled().lowest_stable_b(ax, 20.0, CORNERS, [17000.0]) == pytest.approx(
        ref, abs=2e-3)  # fmt: skip
    for m in (20.0, 50.0):
        ref = phys_one_axis.lowest_stable_b(m, CORNERS, 17000.0)
        got = phys.lowest_stable_b(ax, m, CORNERS, [17000.0])
        assert got == pytest.approx(ref, rel=0.01), (m, got, ref)


@pytest.mark.xfail(strict=True, reason="measured miss: at m = 5 kg the coupled x entry is 188.9 "
                   "N·s/m against the one-axis 191.4 (−1.32 %): the coupling's share (with it "
                   "dropped, equal); issue 27's 1 % holds from m = 10 kg (−0.05 %) on")  # fmt: skip
def test_physical_boundary_at_5_kg_within_one_percent(phys, phys_one_axis):
    ax = lambda m, b: Admittance3.axis(0, m, b)  # noqa: E731
    ref = phys_one_axis.lowest_stable_b(5.0, CORNERS, 17000.0)
    got = phys.lowest_stable_b(ax, 5.0, CORNERS, [17000.0])
    assert got == pytest.approx(ref, rel=0.01), (got, ref)


def _cartesian_script():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scripts" / "cartesian_map.py"
    spec = importlib.util.spec_from_file_location("cartesian_map_script", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_cartesian_map_script_on_the_physical_arm(tmp_path):
    """--robot iiwa7_physical: the x entry within 1 % of the one-axis boundary at m = 20, 40,
    worst direction x, and the record says the sim T_i are measured from the physics."""
    import json

    argv = ["--robot", "iiwa7_physical", "--plants", "sim", "--n-m", "2", "--m-max", "40"]
    assert _cartesian_script().main([*argv, "--out", str(tmp_path / "o")]) == 0
    doc = json.loads((tmp_path / "o" / "cartesian_map.json").read_text())
    plant = doc["plants"]["sim"]
    assert doc["configuration"]["robot"] == "iiwa7_physical"
    assert max(abs(d) for d in plant["x_minus_one_axis_rel"]) < 0.01
    assert plant["worst_direction"] == ["x", "x"]
    assert doc["assumptions"]["sim_joints"].startswith("measured")
    assert plant["K"]["K0_diag"] == pytest.approx([1.0] * 6, abs=1e-9)


def test_cartesian_map_script_refuses_an_unknown_robot(tmp_path, capsys):
    assert _cartesian_script().main(["--robot", "nosuch", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nosuch" in err[0] and not (tmp_path / "o").exists()
