"""The feed force's load stiffness in the physical arm's analysis (issue 24, item 3): the hand's
push and the board's reaction act at points that move with the joints, −∂(Jᵀf)/∂q."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from cobot_drill import constants as C
from cobot_drill.analysis.loop import Corner
from cobot_drill.analysis.models import dominant
from cobot_drill.experiments.episodes import EpisodeSettings
from cobot_drill.identification.plant import arm_model, load_stiffness, operating_point
from cobot_drill.model.robots import load_named_robot
from cobot_drill.validation.boundary import episode_loop_model
from cobot_drill.validation.poles import PolePoint, compare_poles

ROBOT = "iiwa7_physical"
K_EQ, K_H = 17000.0, 401.0


@pytest.fixture(scope="module")
def phys():
    return load_named_robot(ROBOT)


def _potential(robot, q: np.ndarray, F: float) -> float:
    """V = −f·(p_hand − p_bit) [J]: the constant feed force f at the hand's centre of mass, −f
    at the bit tip sphere's centre (the frictionless contact's line of action)."""
    m = robot.mj_model
    d = mujoco.MjData(m)
    robot.place(d, q)
    mujoco.mj_kinematics(m, d)
    a = robot.drilling_axis
    p_h = d.xipos[m.body(C.BODY_HAND).id][a]
    p_c = d.geom_xpos[m.geom(C.GEOM_BIT_TIP).id][a]
    return -F * (p_h - p_c)


def test_load_stiffness_is_the_hessian_of_the_feed_forces_potential(phys):
    """Against second differences of the potential (positions only, no Jacobians), at the
    episodes' operating point; J2's diagonal is a compressed column: −F·ℓ, ℓ the hand-to-bit
    distance (19.53 N · 0.316 m = 6.17 N·m/rad)."""
    F = (K_EQ - K_H) * 20.0 / K_EQ
    q = operating_point(phys, 20.0 / K_EQ)
    K = load_stiffness(phys, q, F)
    n, eps = phys.n_joints, 1e-4
    H = np.zeros((n, n))
    for j in range(n):
        for k in range(n):
            ej, ek = np.eye(n)[j] * eps, np.eye(n)[k] * eps
            H[j, k] = (
                _potential(phys, q + ej + ek, F) - _potential(phys, q + ej - ek, F)
                - _potential(phys, q - ej + ek, F) + _potential(phys, q - ej - ek, F)
            ) / (4 * eps**2)  # fmt: skip
    np.testing.assert_allclose(K, H, atol=2e-4 * np.abs(H).max())
    m = phys.mj_model
    d = mujoco.MjData(m)
    phys.place(d, q)
    mujoco.mj_kinematics(m, d)
    ell = np.linalg.norm(d.xipos[m.body(C.BODY_HAND).id] - d.geom_xpos[m.geom(C.GEOM_BIT_TIP).id])
    assert K[1, 1] == pytest.approx(-F * ell, rel=1e-3)
    assert np.abs(load_stiffness(phys, q, 0.0)).max() == 0.0


def test_the_feed_force_enters_the_physical_model_only(phys):
    """sim_loop passes k_e·offset to the elastic joints' terms; without it they are as before;
    the ideal arm's model (no joint terms) has no such term."""
    q = operating_point(phys, 20.0 / K_EQ)
    F = (K_EQ - K_H) * 20.0 / K_EQ
    with_load = arm_model(phys, q=q, feed_force_N=F).joints
    without = arm_model(phys, q=q).joints
    np.testing.assert_allclose(with_load.K_load, load_stiffness(phys, q, F))
    assert np.abs(without.K_load).max() == 0.0
    np.testing.assert_array_equal(with_load.G0, without.G0)
    loop = episode_loop_model(phys, EpisodeSettings(), K_EQ, K_H)
    np.testing.assert_allclose(loop.arm.joints.K_load, with_load.K_load, rtol=1e-9, atol=1e-9)
    assert arm_model(load_named_robot("iiwa7")).joints is None


@pytest.mark.parametrize(
    "preload_N, m, b",
    [
        # missed before: σ episode −0.0618, analysis −0.0013 1/s (Δ −0.0605)
        (20.0, 10.0, 209.1),
        # the term scales with the preload: episode −0.1771, analysis +0.0073 (Δ −0.184) before
        (60.0, 10.0, 209.1),
        # m = 4: episode −2.1284, analysis −2.0399 (Δ −0.0885) before
        (20.0, 4.0, 222.7),
    ],
)
def test_physical_arm_poles_agree_with_episodes_at_low_mass(preload_N, m, b):
    """The points of issue 24, item 3 that missed (m = 4, 10 kg, corner 0/0): within the goal,
    and within 0.01 1/s (measured ≤ 0.004 with the load stiffness)."""
    st = EpisodeSettings(preload_N=preload_N)
    loop = episode_loop_model(load_named_robot(ROBOT), st, K_EQ, K_H)
    point = PolePoint(m, b, Corner(0.0, 0.0), K_EQ, K_H, "contact")
    (c,) = compare_poles([point], {"contact": loop}, st, robot=ROBOT)
    assert c.within_goal, c.as_dict()
    assert abs(c.d_sigma) <= 0.01, c.as_dict()
    assert dominant(loop, m, b, point.corner, K_EQ)[0] == pytest.approx(c.sigma_analytic)
