"""The analysis of the robot as simulated: G at a named point, the loop terms, the multibody arm
model, and their agreement with MuJoCo episodes (issue: theory against simulation)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest
import scipy.integrate
import scipy.signal

from cobot_drill import constants as C
from cobot_drill.analysis import Corner, paper_plant
from cobot_drill.analysis import arm_model as am
from cobot_drill.analysis.loop import Loop, LoopTerms
from cobot_drill.analysis.modal import estimate_mode
from cobot_drill.analysis.models import ArmLoop, ScalarLoop, dominant
from cobot_drill.analysis.settings import FilterSettings
from cobot_drill.experiments.episodes import EpisodeSettings
from cobot_drill.identification.plant import (
    PAPER_ASSUMPTIONS,
    SimPlantOptions,
    arm_compliance,
    arm_model,
    board_face_mass,
    configured_plant,
    jacobian_k,
    sim_loop,
    tool_mass_beyond_sensor,
)
from cobot_drill.model.kinematics import Kinematics
from cobot_drill.validation.boundary import simulated_boundary
from cobot_drill.validation.poles import PolePoint, compare_poles

FILT = FilterSettings(5.0, 2)


def _fd_jacobian(kin: Kinematics, q: np.ndarray, site: str, eps: float = 1e-6) -> np.ndarray:
    """6×n Jacobian by central differences of the site's pose (rotation via log3)."""
    J = np.zeros((6, q.size))
    for i in range(q.size):
        dq = np.zeros(q.size)
        dq[i] = eps
        p1, R1 = kin.fk(q + dq, site)
        p0, R0 = kin.fk(q - dq, site)
        J[:3, i] = (p1 - p0) / (2 * eps)
        J[3:, i] = pin.log3(R1 @ R0.T) / (2 * eps)
    return J


@pytest.mark.parametrize("site", [C.SITE_PAPER_REF, C.SITE_TCP])
def test_k_i_at_a_site_against_a_finite_difference_jacobian(robot, kin, site):
    J = _fd_jacobian(kin, robot.q_nom, site)
    k_fd = J[0] * np.linalg.pinv(J)[:, 0]
    k = jacobian_k(robot, site=site)
    np.testing.assert_allclose(k, k_fd, atol=1e-6)
    assert k.sum() == pytest.approx(1.0, abs=1e-9)


def test_k_i_at_the_tip_are_not_the_papers(robot):
    """The paper's point reproduces its k_i; the tip, where the loop acts, has its own (values of
    the independent check of version one)."""
    np.testing.assert_allclose(jacobian_k(robot)[[1, 3, 5]], [-0.1896, 1.6550, -0.4654], atol=5e-5)
    np.testing.assert_allclose(
        jacobian_k(robot, site=C.SITE_TCP)[[1, 3, 5]], [-0.5106, 2.2639, -0.7532], atol=5e-5
    )
    G = configured_plant(robot, _dyn(robot), site=C.SITE_TCP)
    assert G.site == C.SITE_TCP
    assert abs(G.freqresp(6.0)) == pytest.approx(1.273, abs=1e-3)  # 1.150 for the paper's G
    assert abs(paper_plant().freqresp(6.0)) == pytest.approx(1.150, abs=1e-3)


def _dyn(robot):
    from cobot_drill.control.jpc import load_joint_dynamics

    return load_joint_dynamics(robot.joint_dynamics, robot.n_joints)


def test_tool_mass_and_arm_stiffness_from_the_model(robot):
    assert tool_mass_beyond_sensor(robot) == pytest.approx(0.25 + 1.7 + 0.2)
    num, den = arm_compliance(robot, _dyn(robot))
    assert den[2] / num[0] == pytest.approx(1.935e5, rel=2e-3)  # the JPC's measured 1.94e5


def _simulate_scalar_loop(G, terms, m, b, corner, k_eq, t_end=6.0):
    """An independent reference: the continuous loop as ODEs (G and H as state-space, the arm's
    compliance as its own second-order state, the environment and the tool's inertia written out),
    integrated from a small initial force; returns (t, F_int)."""
    Ag, Bg, Cg, _ = scipy.signal.tf2ss(G.num, G.den)
    nh, dh = scipy.signal.butter(FILT.order, 2 * np.pi * FILT.fc_hz, analog=True)
    Ah, Bh, Ch, _ = scipy.signal.tf2ss(nh, dh)
    (c,), (_, kd, kp) = terms.compliance
    mt = terms.m_tool_kg
    ng, nhs = Ag.shape[0], Ah.shape[0]

    def rhs(t, z):
        xg, xh = z[:ng], z[ng : ng + nhs]
        e, ed, v, xr = z[ng + nhs :]
        x_des = float(Cg[0] @ xg)
        # x = x_des + e; servo error ë + kd ė + kp e = c F_ext; F_ext = −(m_eq ẍ + b_eq ẋ + k x)
        xd_des = float(Cg[0] @ (Ag @ xg + Bg[:, 0] * xr))
        xdd_des = float(Cg[0] @ (Ag @ (Ag @ xg + Bg[:, 0] * xr) + Bg[:, 0] * v))
        x, xd = x_des + e, xd_des + ed
        # ë (1 + c m_eq) = c(−m_eq ẍ_des − b_eq ẋ − k x) − kd ė − kp e
        edd = (c * (-corner.m_eq * xdd_des - corner.b_eq * xd - k_eq * x) - kd * ed - kp * e) / (
            1 + c * corner.m_eq
        )
        xdd = xdd_des + edd
        F_ext = -(corner.m_eq * xdd + corner.b_eq * xd + k_eq * x)
        F_int = F_ext - mt * xdd
        F_filt = float(Ch[0] @ xh)
        return np.concatenate([Ag @ xg + Bg[:, 0] * xr, Ah @ xh + Bh[:, 0] * F_int,
                               [ed, edd, (F_filt - b * v) / m, v]])  # fmt: skip

    z0 = np.zeros(ng + nhs + 4)
    z0[ng + nhs + 3] = 1e-4  # x_ref displaced 0.1 mm
    t = np.linspace(0.0, t_end, 3001)
    sol = scipy.integrate.solve_ivp(rhs, (0, t_end), z0, t_eval=t, rtol=1e-9, atol=1e-12)
    return sol.t, sol.y[ng + nhs + 2]  # v_ref


@pytest.mark.parametrize("b", [560.0, 700.0])
def test_scalar_terms_against_an_ode_of_the_loop(robot, b):
    """χ with the tool mass and the arm's compliance has the growth rate of the same loop written
    as differential equations and integrated (a hand-derived, independent reference)."""
    G = configured_plant(robot, _dyn(robot), site=C.SITE_TCP)
    terms = LoopTerms(m_tool_kg=2.15, compliance=arm_compliance(robot, _dyn(robot)))
    corner, m, k_eq = Corner(2.0, 10.0), 50.0, 17000.0
    s_ref, f_ref = dominant(ScalarLoop(G, terms, FILT), m, b, corner, k_eq)
    _, v = _simulate_scalar_loop(G, terms, m, b, corner, k_eq)

    est = estimate_mode(v[500:], 500.0, band_hz=(1.0, 5.0))
    assert est.sigma_per_s == pytest.approx(s_ref, abs=2e-3)
    assert est.f_hz == pytest.approx(f_ref, rel=1e-3)
    # and its characteristic polynomial is affine in (m, b) as the maps assume
    poly = Loop(G, corner, k_eq, FILT, terms=terms).charpoly
    np.testing.assert_allclose(poly.coefficients(m, b), m * poly.p_m + b * poly.p_b + poly.q)


def test_multibody_model_reduces_to_G_along_the_axis(robot):
    """Without a hand, with no environment, the multibody model's x_tip/x_ref is the scalar
    G·(arm factor) within 0.5 % up to 10 Hz (the tool's small rotations are all it adds)."""
    arm = arm_model(robot)
    G = configured_plant(robot, _dyn(robot), site=C.SITE_TCP)
    A, B, B1, _, _, _ = arm.plant(Corner(0.0, 0.0), 0.0, 0.0)
    n = arm.n
    for f in (1.0, 3.0, 10.0):
        s = 2j * np.pi * f
        X = np.linalg.solve(s * np.eye(A.shape[0]) - A, B + B1 * s)
        x = arm.J_tip[0] @ X[2 * n : 3 * n]
        assert abs(x / G.freqresp(f) - 1) < 5e-3


def test_paper_assumptions_give_the_papers_analysis(robot):
    paper = sim_loop(robot, PAPER_ASSUMPTIONS)
    assert isinstance(paper, ScalarLoop) and paper.plant.site == C.SITE_PAPER_REF
    assert paper.lowest_stable_b(50.0, (Corner(0.0, 0.0),), 17000.0) == pytest.approx(
        813.2, abs=0.1
    )


def test_the_robot_as_simulated_is_the_multibody_sampled_loop(robot):
    model = sim_loop(robot)
    assert isinstance(model, ArmLoop) and model.sampling is not None
    assert model.sampling.fs_hz == 500.0 and model.sampling.ticks_per_sample == 2
    assert math.isfinite(model.arm.contact_stiffness_n_per_m)
    # the sampled multibody loop's poles are those of its transition matrix
    P = am.sampled_matrix(model.arm, 50.0, 660.0, Corner(0.0, 0.0), 17000.0, 401.0,
                          FILT, model.sampling)  # fmt: skip
    z = np.linalg.eigvals(P)
    s = model.poles(50.0, 660.0, Corner(0.0, 0.0), 17000.0)
    assert np.max(np.abs(z)) == pytest.approx(np.exp(np.max(s.real) * 0.002), rel=1e-9)


def test_board_face_mass_is_a_mass_at_the_tip(robot):
    """The board's moving face (an environment mass m_e sliding along the axis at the tip)
    against an independent route to the same loop: a hand of mass m_e at the tip constrained to
    the axis (its Jacobian the tip's axis row, no rotational inertia) with no face - continuous
    and sampled poles alike; the scalar term adds to m_eq exactly; no face without a board."""
    import dataclasses

    arm = sim_loop(robot).arm
    m_e = board_face_mass(robot)
    assert m_e == pytest.approx(0.1)
    face = dataclasses.replace(arm, env_mass_kg=m_e)
    J_axis = np.zeros_like(arm.J_tip)
    J_axis[arm.axis] = arm.J_tip[arm.axis]
    hand = dataclasses.replace(arm, J_hand=J_axis, hand_gyration_m=0.0, env_mass_kg=0.0)
    model = sim_loop(robot)
    for sampling in (None, model.sampling):
        a = np.sort_complex(am.poles(face, 20.0, 600.0, Corner(0.0, 0.0), 17000.0, 0.0, FILT,
                                     sampling))  # fmt: skip
        b = np.sort_complex(am.poles(hand, 20.0, 600.0, Corner(m_e, 0.0), 17000.0, 0.0, FILT,
                                     sampling))  # fmt: skip
        np.testing.assert_allclose(a, b, rtol=1e-7, atol=1e-7)
    # No board (k_eq = k_h): no face in the loop.
    np.testing.assert_allclose(
        np.sort_complex(am.poles(face, 0.5, 20.0, Corner(5.0, 0.0), 401.0, 401.0, FILT)),
        np.sort_complex(am.poles(arm, 0.5, 20.0, Corner(5.0, 0.0), 401.0, 401.0, FILT)),
    )  # fmt: skip
    G = paper_plant()
    t = LoopTerms(m_env_kg=0.3)
    np.testing.assert_allclose(
        Loop(G, Corner(1.0, 10.0), 17000.0, FILT, terms=t).charpoly.q,
        Loop(G, Corner(1.3, 10.0), 17000.0, FILT).charpoly.q,
    )


def test_poles_agree_with_episodes_at_two_points(robot):
    """Pole for pole (the full table: scripts/validate_poles.py): a contact point at its corner's
    boundary and the soft case's 14 Hz mode."""
    contact = sim_loop(robot, SimPlantOptions(operating_point_m=20.0 / 17000.0))
    soft = sim_loop(robot)
    c0, c5 = Corner(0.0, 0.0), Corner(5.0, 0.0)
    b0 = contact.lowest_stable_b(20.0, (c0,), 17000.0)
    b_soft = soft.lowest_stable_b(0.5, (c5,), 401.0)
    points = [
        PolePoint(20.0, b0 + 20.0, c0, 17000.0, 401.0, "contact"),
        PolePoint(0.5, b_soft + 2.0, c5, 401.0, 401.0, "soft", case="soft"),
    ]
    cmp = compare_poles(points, {"contact": contact, "soft": soft}, EpisodeSettings(),
                        robot=robot.name)  # fmt: skip
    for c in cmp:
        assert c.within_goal, c.as_dict()


def test_simulated_boundary_by_secant_at_one_point(robot):
    model = sim_loop(robot, SimPlantOptions(operating_point_m=20.0 / 17000.0))
    (p,) = simulated_boundary(model, [50.0], [Corner(0.0, 0.0)], 17000.0, robot=robot.name)
    assert p.within_goal, p.as_dict()
    assert len(p.episodes) <= 5


@pytest.mark.parametrize("case", ["contact", "soft"])
def test_poles_agree_with_episodes_for_the_physical_arm(case):
    """The multibody model with the joints' physics (rotors, springs, friction, the elastic
    joints' controller) pole for pole against episodes of iiwa7_physical: a contact point near
    its boundary at m = 50, and the soft case, whose mode is a link vibration (8.8 Hz)."""
    from cobot_drill.identification.plant import episode_loop_at
    from cobot_drill.model.robots import load_named_robot

    phys = load_named_robot("iiwa7_physical")
    if case == "contact":
        loop, c = episode_loop_at(phys, k_eq=17000.0), Corner(5.0, 41.0)
        b0 = loop.lowest_stable_b(50.0, (c,), 17000.0)
        point = PolePoint(50.0, b0 - 20.0, c, 17000.0, 401.0, "contact")
    else:
        loop, c = episode_loop_at(phys, k_eq=401.0), Corner(5.0, 0.0)
        b0 = loop.lowest_stable_b(0.5, (c,), 401.0)
        point = PolePoint(0.5, b0 - 2.0, c, 401.0, 401.0, "soft", case="soft")
    cmp = compare_poles([point], {point.group: loop}, EpisodeSettings(), robot="iiwa7_physical")
    for r in cmp:
        assert r.within_goal, r.as_dict()


def test_rigid_joints_with_friction_and_armature_agree_with_an_episode():
    """Rigid joints with the rotor inertia and friction (the computed-torque servo knows the
    armature, feeds friction forward): the analysis against an episode of that robot."""
    from cobot_drill.experiments.episodes import BatchEpisodeSim, EpisodeSpec
    from cobot_drill.identification.plant import episode_loop_at
    from cobot_drill.model import robots as R

    spec = R.load_robot_spec("iiwa7_physical")
    r = R.build_robot(dataclasses.replace(spec, physics=spec.physics.replaced(elasticity=False)))
    loop = episode_loop_at(r, k_eq=17000.0)
    c = Corner(0.0, 0.0)
    b = loop.lowest_stable_b(20.0, (c,), 17000.0) + 20.0
    s_ref, f_ref = dominant(loop, 20.0, b, c, 17000.0)
    spec_e = EpisodeSpec(m=20.0, b=b, m_h=0.0, b_h=0.0, k_h=401.0, k_e=17000.0 - 401.0,
                         band_hz=(0.7 * f_ref, 1.4 * f_ref))  # fmt: skip
    with BatchEpisodeSim(r) as sim:
        (res,) = sim.run([spec_e], EpisodeSettings())
    assert res.sigma_per_s == pytest.approx(s_ref, abs=0.05)
    assert res.f_hz == pytest.approx(f_ref, rel=0.02)
