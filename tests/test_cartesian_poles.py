"""Cartesian contact episodes beside the MIMO analysis (MimoLoop), pole for pole, on iiwa7 (ideal
joints): the episodes along x, y, z and the body diagonal, the script's --axes (its bad input:
tests/test_validate_poles_script.py; the physical arm: tests/test_cartesian_poles_physical.py)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cobot_drill.analysis.loop import Corner
from cobot_drill.analysis.mimo import Admittance3, spec_admittance
from cobot_drill.control.admittance import CartesianPair
from cobot_drill.control.spec import ControllerSpec, direction_of, load_controller_spec
from cobot_drill.errors import ConfigError
from cobot_drill.experiments.cartesian import CartesianEpisodeSim
from cobot_drill.experiments.episodes import EpisodeSettings, EpisodeSpec
from cobot_drill.model.kinematics import Kinematics
from cobot_drill.model.robots import load_named_robot
from cobot_drill.report.cartesian import sim_mimo_loop
from cobot_drill.validation.cartesian_poles import (
    boundaries,
    cartesian_summary,
    crossing,
    face_contact_jacobian,
    run_cartesian_poles,
)
from cobot_drill.validation.poles import F_TOL_REL, SIGMA_TOL_PER_S

ROBOT = "iiwa7"  # ideal joints: the MIMO sim loop's arm
SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "validate_poles.py"
K_EQ, K_H = 17000.0, 401.0


@pytest.fixture(scope="module")
def iiwa7():
    return load_named_robot(ROBOT)


def _factory(robot, settings):
    spec = settings.controller

    def make(q):
        return sim_mimo_loop(robot, spec, K_EQ - K_H, K_H, 0.0, q0=q)

    return make


def test_direction_names():
    assert direction_of("y") == (0.0, 1.0, 0.0)
    np.testing.assert_allclose(direction_of("xyz"), np.full(3, 1 / math.sqrt(3)))
    for bad in ("", "w", "xx", "x,y"):
        with pytest.raises(ConfigError, match="name it by distinct base axes"):
            direction_of(bad)


def test_the_analysis_reads_the_controllers_task_frame():
    """spec_admittance: the drilling task's frame is Admittance3.axis(0); a full pair's M, B."""
    spec = load_controller_spec()
    a, b = (
        spec_admittance(spec, CartesianPair.diagonal((20, 1, 1), (600, 1, 1))),
        Admittance3.axis(0, 20.0, 600.0),
    )
    assert a == b
    tilted = spec.along(direction_of("xz"))
    u = spec_admittance(tilted, CartesianPair.diagonal((20, 1, 1), (600, 1, 1)))
    np.testing.assert_allclose(u.modes()[0][:, 0], direction_of("xz"), atol=1e-15)
    full = ControllerSpec(axis_modes=("admittance",) * 3)
    M = ((20.0, 3.0, -1.0), (3.0, 15.0, 2.0), (-1.0, 2.0, 30.0))
    assert spec_admittance(full, CartesianPair(M, M)).M == M


def test_the_face_touches_the_tip_spheres_front(iiwa7):
    """face_contact_jacobian: along the bit's axis (base x at θ_nom) the tool point's; along y
    the point 4 mm × (y − x) from it (v = v_tcp + ω × δ)."""
    q = iiwa7.q_nom
    J = Kinematics(iiwa7).jacobian(q, iiwa7.tcp_site)
    np.testing.assert_allclose(face_contact_jacobian(iiwa7, q, (1.0, 0.0, 0.0)), J[:3], atol=1e-12)
    dx, dy, dz = 0.004 * np.array([-1.0, 1.0, 0.0])
    skew = np.array([[0.0, -dz, dy], [dz, 0.0, -dx], [-dy, dx, 0.0]])
    np.testing.assert_allclose(face_contact_jacobian(iiwa7, q, (0.0, 1.0, 0.0)),
                               J[:3] - skew @ J[3:], atol=1e-12)  # fmt: skip


def test_crossing_is_linear_between_the_bracketing_points():
    b, sigma = np.array([640.0, 560.0, 600.0]), np.array([-0.5, 0.5, 0.1])
    assert crossing(b, sigma) == pytest.approx(600.0 + 0.1 * 40.0 / 0.6, rel=1e-12)
    assert math.isnan(crossing(np.array([1.0, 2.0]), np.array([-1.0, -2.0])))


def test_the_face_and_the_hand_act_along_the_direction(iiwa7):
    """An oblique episode: the feed force holds the tip on the face (contact throughout), the
    mode is found."""
    u = direction_of("xyz")
    settings = EpisodeSettings(duration_s=3.0, preload_ramp_s=0.5, pulse_at_s=0.6, fit_delay_s=0.3)
    with CartesianEpisodeSim(iiwa7, u) as sim:
        (r,) = sim.run([EpisodeSpec(m=50.0, b=600.0, k_h=K_H, k_e=K_EQ - K_H)], settings)
        with pytest.raises(ConfigError, match="needs a face"):
            sim.variant(0.0, 0.0)
    assert r.finite and r.contact_fraction == 1.0 and r.verdict.value == "stable", r


@pytest.mark.parametrize(("robot", "m"), [(ROBOT, 50.0), ("iiwa7_physical", 20.0)])
def test_a_few_points_in_every_direction(iiwa7, robot, m):
    """x, y, z and the body diagonal at m [kg], the hand's corner (0, 0), b at the MIMO
    analysis' boundary: the episode's dominant mode within the goal (iiwa7_physical: the
    physical arm's plant; measured |Δσ| ≤ 0.0003 1/s)."""
    settings = EpisodeSettings()
    r = iiwa7 if robot == ROBOT else load_named_robot(robot)
    cmp = run_cartesian_poles(
        _factory(r, settings), robot, ("x", "y", "z", "xyz"), K_EQ, (m,), settings,
        corners=(Corner(0.0, 0.0),), offsets=(0.0,),
    )  # fmt: skip
    assert [c.point.case for c in cmp] == ["x", "y", "z", "xyz"]
    for c in cmp:
        assert abs(c.sigma_analytic) < 2e-3, c.point  # at the analysis' boundary
        assert abs(c.d_sigma) <= SIGMA_TOL_PER_S and abs(c.d_f_rel) <= F_TOL_REL, c.as_dict()


def test_the_admittance_on_every_axis(iiwa7):
    """M = m I, B = b I (no axis held: three free axes in the loop) along x and the diagonal at
    m = 50 kg, the corner (0, 0), b at the MIMO boundary: within the goal."""
    settings = EpisodeSettings()
    cmp = run_cartesian_poles(
        _factory(iiwa7, settings), ROBOT, ("x", "xyz"), K_EQ, (50.0,), settings,
        corners=(Corner(0.0, 0.0),), offsets=(0.0,), all_axes=True,
    )  # fmt: skip
    for c in cmp:
        assert abs(c.d_sigma) <= SIGMA_TOL_PER_S and abs(c.d_f_rel) <= F_TOL_REL, c.as_dict()


@pytest.fixture(scope="module")
def full(iiwa7):
    settings = EpisodeSettings()
    return run_cartesian_poles(_factory(iiwa7, settings), ROBOT, masses=(20.0, 50.0),
                               settings=settings)  # fmt: skip


@pytest.mark.slow
def test_every_direction_pole_for_pole(full):
    """x, y, z, xyz x the four corners x m = 20, 50 x three b (96 episodes): every point within
    |Δσ| ≤ 0.05 /s and |Δf| ≤ 2 %, every boundary within 2 % (the multibody arm with the hand
    at the tip and the face at the tip sphere's front)."""
    s = cartesian_summary(full)
    assert s["points"] == 96 and s["boundaries"] == 32
    assert s["boundaries_within_goal"] == 32, [b.as_dict() for b in boundaries(full)]
    assert s["within_goal"] == 96, [c.as_dict() for c in full if not c.within_goal]


@pytest.mark.slow
def test_the_hand_mass_corners_at_m_20(full):
    """The hand's 5 kg at m = 20 kg along x and the diagonal (MimoLoop's reduced arm missed them
    by 0.059-0.072 /s): within the goal with the one-axis sim plant's multibody arm."""
    hand = [c for c in full if c.point.corner.m_eq > 0 and c.point.m == 20.0
            and c.point.case in ("x", "xyz")]  # fmt: skip
    assert len(hand) == 12
    assert all(c.within_goal for c in hand), [round(c.d_sigma, 3) for c in hand]


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True,
                          cwd="/")  # fmt: skip


@pytest.mark.slow
def test_script_writes_the_cartesian_table(tmp_path):
    out = tmp_path / "cp"
    r = _run("--axes", "z", "--robot", ROBOT, "--masses", "50", "--out", str(out))
    assert r.returncode == 0, r.stderr
    doc = json.loads((out / "cartesian_poles.json").read_text())
    assert doc["robot"] == ROBOT and doc["configuration"]["axes"] == ["z"]
    s = doc["summary"]
    assert s["points"] == 12 == s["within_goal"] and s["boundaries_within_goal"] == 4
    assert {p["direction"] for p in doc["points"]} == {"z"}
    assert (out / "cartesian_poles.png").stat().st_size > 20_000
    assert "12/12 points within" in r.stdout and "4/4 boundaries within 2 %" in r.stdout
