"""Joint friction, armature and elasticity as robot-definition parameters (issue 14, item 2):
the definition, the MuJoCo construction, the motor-side JPC and the small-signal model, each
against an independent reference (MuJoCo's own linearisation, finite differences of the running
controller, the simulation)."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from cobot_drill import ConfigError
from cobot_drill.analysis import Corner
from cobot_drill.analysis.arm_model import (
    _physical_matrices,
    _tick_maps,
    implicit_damping,
    tip_compliance,
)
from cobot_drill.control.jpc import JointPositionController, load_joint_dynamics
from cobot_drill.identification.plant import arm_model
from cobot_drill.model import robots as R
from cobot_drill.model.robot import JointPhysics
from cobot_drill.world.sim import ArmSimulator
from conftest import PAPER_T


@pytest.fixture(scope="module")
def phys():
    return R.load_named_robot("iiwa7_physical")


@pytest.fixture(scope="module")
def rigid_phys():
    spec = R.load_robot_spec("iiwa7_physical")
    return R.build_robot(dataclasses.replace(spec, physics=spec.physics.replaced(
        elasticity=False)))  # fmt: skip


def test_the_physical_definition_states_a_source_for_every_quantity():
    spec = R.load_robot_spec("iiwa7_physical")
    p = spec.physics
    assert p.elastic and not p.ideal and p.n_joints == 7
    for f in dataclasses.fields(p.sources):
        text = getattr(p.sources, f.name)
        assert len(text) > 40 and ("ASSUMPTION" in text or "Tedrake" in text), f.name
    # The default robot keeps today's ideal joints.
    assert R.load_robot_spec("iiwa7").physics is None
    assert R.load_named_robot("iiwa7").joint_physics is None


def _write_robot(tmp_path, monkeypatch, name: str, body: str) -> None:
    folder = tmp_path / "robots"
    folder.mkdir(exist_ok=True)
    for other in ("iiwa7", "iiwa7_physical"):
        (folder / f"{other}.toml").write_text((R.robots_dir() / f"{other}.toml").read_text())
    (folder / f"{name}.toml").write_text(body)
    monkeypatch.setattr(R, "robots_dir", lambda: folder)


def test_one_line_switches_a_robot_to_the_sourced_physics(tmp_path, monkeypatch):
    text = (R.robots_dir() / "iiwa7.toml").read_text()
    _write_robot(
        tmp_path,
        monkeypatch,
        "switched",
        text.replace("[robot]\n", '[robot]\njoint_physics = "iiwa7_physical"\n', 1),
    )
    spec = R.load_robot_spec("switched")
    assert spec.physics == R.load_robot_spec("iiwa7_physical").physics


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda t: t.replace("coulomb_N_m = [1.0, 1.0,", "coulomb_N_m = [1.0,"), "one value per"),
        (lambda t: t.replace("armature = true", "armature = false"), "elasticity needs the"),
        (lambda t: t.replace('damping = "ASSUMPTION', 'damping = " "\n# "'), "missing: damping"),
        (
            lambda t: t.replace("friction = true", "friction = true\nwobble = 1.0"),
            "unknown key 'wobble'",
        ),
        (
            lambda t: t.replace("[robot]\n", '[robot]\njoint_physics = "ur5"\n', 1),
            "and a \\[joint_physics\\] table",
        ),
    ],
)
def test_bad_joint_physics_is_rejected(tmp_path, monkeypatch, edit, match):
    text = (R.robots_dir() / "iiwa7_physical.toml").read_text()
    _write_robot(tmp_path, monkeypatch, "bad", edit(text))
    with pytest.raises(ConfigError, match=match):
        R.load_robot_spec("bad")


def test_joint_physics_validates_direct_construction():
    with pytest.raises(ConfigError, match="stiffness_N_m_per_rad"):
        JointPhysics(coulomb_N_m=(1.0,), coulomb_transition_rad_s=(0.2,),
                     viscous_N_m_s_per_rad=(0.1,), armature_kg_m2=(0.5,),
                     stiffness_N_m_per_rad=(0.0,), damping_N_m_s_per_rad=(1.0,))  # fmt: skip


def test_elastic_model_keeps_the_kinematics_and_names(phys, robot):
    m = phys.mj_model
    for name in (*robot.joint_names, "tcp", "paper_ref", "ft_int", "ft_h"):
        kind = mujoco.mjtObj.mjOBJ_JOINT if name.startswith("j") else mujoco.mjtObj.mjOBJ_SITE
        assert mujoco.mj_name2id(m, kind, name) >= 0
    # The measured coordinates are the rotors, contiguous; the motors drive them.
    assert np.array_equal(phys.qpos_adr, np.arange(phys.qpos_adr[0], phys.qpos_adr[0] + 7))
    assert list(m.actuator_trnid[phys.actuator_ids, 0]) == [
        m.joint(f"{j}_rotor").id for j in robot.joint_names
    ]
    rng = np.random.default_rng(3)
    d0, d1 = mujoco.MjData(robot.mj_model), mujoco.MjData(m)
    for _ in range(5):
        q = rng.uniform(robot.q_lower, robot.q_upper) * 0.8
        d0.qpos[robot.qpos_adr] = q
        phys.place(d1, q)
        mujoco.mj_kinematics(robot.mj_model, d0)
        mujoco.mj_kinematics(m, d1)
        for site in ("tcp", "ft_h"):
            np.testing.assert_allclose(
                d1.site_xpos[m.site(site).id],
                d0.site_xpos[robot.mj_model.site(site).id],
                atol=1e-12,
            )


def test_placed_arm_is_at_rest_under_the_jpc_rest_torque(phys):
    """Placed by its motors at θ_nom (as the episodes place it), the springs hold arm and tool."""
    m, d = phys.mj_model, mujoco.MjData(phys.mj_model)
    d.qpos[phys.qpos_adr] = phys.q_nom  # what code that places "the arm's joints" writes
    mujoco.mj_forward(m, d)
    d.ctrl[phys.actuator_ids] = phys.gravity(phys.q_nom)  # the JPC's torque at rest
    mujoco.mj_forward(m, d)
    dofs = np.concatenate([phys.arm_dof_adr, phys.rotor_dof_adr])
    assert np.max(np.abs(d.qacc[dofs])) < 1e-6


def test_regularised_coulomb_friction_is_a_saturated_viscous_law(phys):
    m, d = phys.mj_model, mujoco.MjData(phys.mj_model)
    p = phys.joint_physics
    phys.place(d, phys.q_nom)
    a = m.actuator("j2_rotor_friction").id
    for v, expect in ((0.01, -p.coulomb_slope[1] * 0.01), (2.0, -p.coulomb[1])):
        d.qvel[phys.rotor_dof_adr[1]] = v
        mujoco.mj_forward(m, d)
        assert d.actuator_force[a] == pytest.approx(expect, rel=1e-9)


@pytest.mark.parametrize("which", ["elastic", "rigid"])
def test_small_signal_physics_is_mujocos_own_linearisation(phys, rigid_phys, which):
    """The analysis' per-substep map (inertia, gravity stiffness, springs, implicitfast damping)
    against mjd_transitionFD, MuJoCo's finite-difference linearisation of its own step."""
    r = phys if which == "elastic" else rigid_phys
    m, d = r.mj_model, mujoco.MjData(r.mj_model)
    r.place(d, r.q_nom)
    d.ctrl[r.actuator_ids] = r.gravity(r.q_nom)  # at rest: the linearisation point
    mujoco.mj_forward(m, d)
    nv = m.nv
    A, Bm = np.zeros((2 * nv + m.na, 2 * nv + m.na)), np.zeros((2 * nv + m.na, m.nu))
    mujoco.mjd_transitionFD(m, d, 1e-7, True, A, Bm, None, None)
    arm = arm_model(r)
    Mt, Kx, Cd, T, _, _, _, _, _ = _physical_matrices(arm, Corner(0.0, 0.0), 0.0, 0.0)
    h, n = m.opt.timestep, 7
    W = np.linalg.inv(Mt + h * implicit_damping(Cd, arm.joints, n))
    dofs = np.concatenate([r.arm_dof_adr, r.rotor_dof_adr]) if r.elastic else r.dof_adr
    Avx, Avv, Bv = -h * W @ Kx, np.eye(len(dofs)) - h * W @ Cd, h * W @ T
    np.testing.assert_allclose(A[np.ix_(nv + dofs, dofs)], Avx, atol=1e-6 * np.abs(Avx).max())
    np.testing.assert_allclose(A[np.ix_(nv + dofs, nv + dofs)], Avv, atol=1e-8)
    np.testing.assert_allclose(Bm[np.ix_(nv + dofs, r.actuator_ids)], Bv, atol=1e-8)


@pytest.mark.parametrize("name", ["iiwa7", "rigid"])
def test_jpc_small_signal_is_its_runtime_law(phys, rigid_phys, robot, name):
    """JointPositionController.small_signal against central differences of compute()."""
    r = {"iiwa7": robot, "rigid": rigid_phys}[name]
    dyn = load_joint_dynamics(r.joint_dynamics)
    jpc = JointPositionController(r, dyn)
    ss = jpc.small_signal(r.q_nom)
    n, nc = 7, ss.n_c

    def run(x):
        jpc.reset(r.q_nom)
        state = jpc._xi_yw
        state[0] = x[:nc]
        jpc._xi_u[0] = r.q_nom + x[nc + n : nc + 2 * n]
        jpc.compute((r.q_nom + x[nc : nc + n])[None], (r.q_nom + x[nc + 2 * n : nc + 3 * n])[None],
                    x[nc + 3 * n :][None])  # fmt: skip
        return np.concatenate([state[0], jpc.tau_cmd_buffer[0]])

    N, eps = nc + 4 * n, 1e-6
    L = np.column_stack([(run(e) - run(-e)) / (2 * eps) for e in np.eye(N) * eps])
    np.testing.assert_allclose(L, ss.L, atol=1e-9 * np.abs(ss.L).max())


def test_elastic_jpc_small_signal_is_its_runtime_law(phys):
    """The elastic joints' linear law (states ξ and the reference's history; it reads links and
    motors) against central differences of compute()."""
    r, n = phys, 7
    jpc = JointPositionController(r, load_joint_dynamics(r.joint_dynamics))
    ss = jpc.small_signal(r.q_nom)
    th = np.zeros((1, n))
    thd = np.zeros((1, n))
    jpc.bind_motors(th, thd)
    th0 = r.motors_at_rest(r.q_nom)

    def run(x):
        jpc.reset(r.q_nom)
        z = x[: 4 * n].reshape(4, n)
        jpc._xi_int[0] = z[0]
        # before compute() shifts it in: u_{k−1}, u_{k−2}, u_{k−3}, u_{k−4}
        jpc._uh[0, 0] = r.q_nom + x[5 * n : 6 * n]
        jpc._uh[1:4, 0] = r.q_nom + z[1:]
        th[0], thd[0] = th0 + x[7 * n : 8 * n], x[9 * n :]
        jpc.compute((r.q_nom + x[4 * n : 5 * n])[None], (r.q_nom + x[6 * n : 7 * n])[None],
                    x[8 * n : 9 * n][None])  # fmt: skip
        zn = np.concatenate([jpc._xi_int[0], jpc._uh[1:4, 0].ravel() - np.tile(r.q_nom, 3)])
        return np.concatenate([zn, jpc.tau_cmd_buffer[0]])

    N, eps = 10 * n, 1e-6
    L = np.column_stack([(run(e) - run(-e)) / (2 * eps) for e in np.eye(N) * eps])
    np.testing.assert_allclose(L, ss.L, atol=1e-8 * np.abs(ss.L).max())


def _response(r, joint: int, f_hz: float, amp_deg: float = 0.2) -> complex:
    dyn = load_joint_dynamics(r.joint_dynamics)
    sim = ArmSimulator(r, JointPositionController(r, dyn))
    sim.reset(r.q_nom)
    per = round(1000 / f_hz)
    n_settle = max(per, 800)
    n = n_settle + 3 * per
    t = np.arange(n) * 1e-3
    ref = np.tile(r.q_nom, (n, 1))
    ref[:, joint - 1] += np.deg2rad(amp_deg) * np.sin(2 * np.pi * f_hz * t)
    log = sim.run(ref)
    e = np.exp(-2j * np.pi * f_hz * t[n_settle:])
    y = log.q[n_settle:, joint - 1] - r.q_nom[joint - 1]
    return complex(np.sum(y * e) / np.sum(ref[n_settle:, joint - 1] * e
                                          - r.q_nom[joint - 1] * e))  # fmt: skip


def _paper_ratio(r, joint: int, f_hz: float, amp_deg: float) -> complex:
    b1, b0, a1, a0 = PAPER_T[joint]
    s = 2j * np.pi * f_hz
    return _response(r, joint, f_hz, amp_deg) / ((b1 * s + b0) / (s * s + a1 * s + a0))


@pytest.mark.parametrize(("joint", "f_hz"), [(2, 1.0), (2, 20.0), (4, 12.0), (6, 20.0)])
def test_elastic_joints_response_is_the_coupled_models(phys, joint, f_hz):
    """No prefilter: the elastic joints under their calibrated controller, simulated at a small
    amplitude (0.02 deg: no torque saturation), give the reported θ_i/θ_i^ref the coupled
    sampled small-signal model predicts (the calibration's model)."""
    from cobot_drill.identification.calibrate import _coupled_setup, coupled_responses

    arm, K, G0 = _coupled_setup(phys)
    H, _ = coupled_responses(arm, phys.joint_control.matrix, K, G0, np.array([f_hz]), [joint])
    ratio = _response(phys, joint, f_hz, 0.02) / H[joint][0]
    assert abs(20 * np.log10(abs(ratio))) < 0.05
    assert abs(np.degrees(np.angle(ratio))) < 0.5


@pytest.mark.parametrize(("joint", "f_hz"), [(2, 1.0), (2, 20.0), (4, 1.0), (6, 10.6)])
def test_elastic_joints_give_the_papers_T_i_within_the_issues_tolerance(phys, joint, f_hz):
    """Issue 24's tolerance, 0.5 dB / 3 deg, at points where the calibration meets it."""
    ratio = _paper_ratio(phys, joint, f_hz, 0.02)
    assert abs(20 * np.log10(abs(ratio))) < 0.5
    assert abs(np.degrees(np.angle(ratio))) < 3.0


def test_j4_at_20_hz_is_within_the_issues_tolerance(phys):
    """J4 at the band's edge, the calibration's worst before the jerk feed-forward (1.87 dB /
    6.1 deg; now 0.29 dB / 2.1 deg worst over the band on the coupled model)."""
    ratio = _paper_ratio(phys, 4, 20.0, 0.02)
    assert abs(20 * np.log10(abs(ratio))) < 0.5
    assert abs(np.degrees(np.angle(ratio))) < 3.0


def test_jpc_holds_the_elastic_arm_at_rest(phys):
    sim = ArmSimulator(phys, JointPositionController(phys, load_joint_dynamics()))
    sim.reset(phys.q_nom)
    sim.run(np.tile(phys.q_nom, (500, 1)))
    # the controller's gravity (Pinocchio) and MuJoCo's agree to ~1e-12 relative
    assert np.max(np.abs(sim.data.qpos[phys.arm_qpos_adr] - phys.q_nom)) < 1e-10
    assert np.max(np.abs(sim.q - phys.q_nom)) < 1e-10


def test_simulator_reset_places_links_and_motors_at_another_pose(phys):
    """ArmSimulator.reset away from θ_nom (a trial's start pose) puts the links at q0 and the
    motors where their springs hold them (a reset writing only the motor side left the links at
    the model's rest pose: the first JPC torque was 4717 N·m at j6)."""
    q0 = phys.q_nom + np.array([0.0, -0.08, 0.0, 0.12, 0.0, -0.05, 0.0])
    sim = ArmSimulator(phys, JointPositionController(phys, load_joint_dynamics()))
    sim.reset(q0)
    assert np.max(np.abs(sim.data.qpos[phys.arm_qpos_adr] - q0)) == 0.0
    log = sim.run(np.tile(q0, (300, 1)))
    assert not log.saturated.any()
    assert np.max(np.abs(sim.data.qpos[phys.arm_qpos_adr] - q0)) < 1e-3  # rad, within 0.3 s


def test_tip_compliance_model_against_the_simulation(phys):
    """The small-signal tip stiffness at 2 and 5 Hz against a force at the simulated arm's tip
    (identification.payload.simulated_tip_stiffness); statically the integral action holds the
    links (no static compliance)."""
    from cobot_drill.identification.payload import simulated_tip_stiffness

    arm = arm_model(phys)
    C = tip_compliance(arm, [0.0, 2.0, 5.0])
    assert abs(C[0]) < 1e-12  # m/N: integral action
    for k_model, f in zip(1.0 / C[1:], (2.0, 5.0), strict=True):
        k_sim = simulated_tip_stiffness(phys, f, settle_s=1.5)
        assert abs(k_sim) == pytest.approx(abs(k_model), rel=0.1)


def test_a_configuration_that_diverges_in_mujoco_is_predicted_unstable():
    """The sampled model includes the integration (0.5 ms implicitfast substeps; a spring is
    explicit): 100x the joints' stiffness puts the wrist's rotor-link mode at
    sqrt(K (1/B + 1/M_77)) = 5.5e3 rad/s, beyond the step's 2/h = 4e3, and MuJoCo's step
    diverges within 10 ms; the analysis says unstable (largest |z| 27.7). The sourced stiffness
    is stable in both."""
    spec = R.load_robot_spec("iiwa7_physical")
    for factor, diverges in ((1.0, False), (100.0, True)):
        k = np.array(spec.physics.stiffness_N_m_per_rad) * factor
        r = R.build_robot(dataclasses.replace(spec, physics=spec.physics.replaced(
            stiffness_N_m_per_rad=k)))  # fmt: skip
        S = _tick_maps(arm_model(r), Corner(0.0, 0.0), 0.0, 0.0, 2)[0]
        rho = float(np.max(np.abs(np.linalg.eigvals(S))))
        sim = ArmSimulator(r, JointPositionController(r, load_joint_dynamics(r.joint_dynamics)))
        sim.reset(r.q_nom)
        ref = np.tile(r.q_nom, (50, 1))
        ref[:, 1] += 1e-4
        with np.errstate(all="ignore"):
            sim.run(ref)
        bad = int(sim.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number)
        assert (bad > 0) == diverges
        assert (rho > 1.0) == diverges


def test_the_calibration_holds_each_link_and_damps_every_mode(phys):
    """Issue 24 (b): the calibrated gains hold each link at least as stiffly as its T_i's mode
    implies (the soft J2 of the first calibration, 116 N·m/rad, let the bit pass beside the
    board's face) and damp every oscillatory mode with each load of ROBUST_CASES (both within
    1 %, the calibration's penalties being soft)."""
    from cobot_drill.analysis.arm_model import _tick_maps
    from cobot_drill.control.jpc import elastic_small_signal
    from cobot_drill.identification import calibrate as cal

    dyn = load_joint_dynamics(phys.joint_dynamics)
    targets = {j: dyn.tf(j) for j in range(1, 8)}
    G, K = phys.joint_control.matrix, np.array(phys.joint_physics.stiffness)
    assert np.all(cal.link_stiffness(G, K) >= 0.99 * cal.held_link_stiffness(phys, targets))
    arm, K, G0 = cal._coupled_setup(phys)
    arm = dataclasses.replace(arm, ctrl=elastic_small_signal(G, K, G0))
    for m_h, k in cal.ROBUST_CASES:
        lam = np.linalg.eigvals(_tick_maps(arm, Corner(m_h, 0.0), k, 0.0, arm.substeps)[0])
        assert np.max(np.abs(lam)) < 1.0
        assert cal.least_damping(lam) >= 0.99 * cal.ZETA_MIN, (m_h, k)


def test_least_damping_reads_the_modes_of_a_sampled_system():
    from cobot_drill.identification.calibrate import least_damping

    s = np.array([-0.1 * 2 * np.pi * 5 + 2j * np.pi * 5 * np.sqrt(0.99), -3.0])
    lam = np.exp(np.concatenate([s, s.conj()]) * 1e-3)
    assert least_damping(lam) == pytest.approx(0.1, rel=1e-9)


def test_the_global_search_is_never_worse_than_its_start(phys):
    """calibrate_global: the start is in the population, so its best scores at most the start's
    (worst weighted deviation + worst violation [%]) and stays within the search's bounds."""
    from cobot_drill.identification import calibrate as cal

    dyn = load_joint_dynamics(phys.joint_dynamics)
    targets = {j: dyn.tf(j) for j in range(1, 8)}
    weights = {j: 1.0 if t.source == "paper" else 0.2 for j, t in targets.items()}
    G, K = phys.joint_control.matrix.copy(), np.array(phys.joint_physics.stiffness)
    _, residuals = cal._problem(phys, targets, weights, 30, cal.Constraints())
    _, fit, stab, stiff, _ = residuals(cal._encode(G, K))
    start = max(float(np.max(np.abs(r))) for r in fit) + max(np.max(stab), np.max(stiff))
    res = cal.calibrate_global(phys, G, targets, weights, joints=(6,), max_evaluations=200)
    assert res.worst + res.violation_pct <= start + 1e-9
    p0, p = cal._encode(G, K).reshape(5, 7), cal._encode(res.gains, K).reshape(5, 7)
    assert np.allclose(np.delete(p, 5, axis=1), np.delete(p0, 5, axis=1), rtol=1e-9, atol=1e-9)
    assert np.all(np.abs(p[[0, 1, 4], 5] - p0[[0, 1, 4], 5]) <= np.log(4.0) + 1e-9)
