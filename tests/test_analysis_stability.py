"""Stability maps: the paper's statements, and agreement with independent per-point references."""

from __future__ import annotations

import control
import numpy as np
import pytest

from cobot_drill.analysis import (
    Corner,
    Loop,
    LoopTerms,
    MapGrid,
    Sampling,
    ScalarLoop,
    admittance_digital,
    assess_pair,
    butterworth_analog,
    butterworth_digital,
    corners_from_bounds,
    model_stability_map,
    paper_plant,
)
from cobot_drill.analysis.sampled import sampled_impedance
from cobot_drill.control.parameter_sets import load_sets
from cobot_drill.errors import InputError

G = paper_plant()
PAPER = ScalarLoop(G)
CORNERS = corners_from_bounds()  # (0,0), (0,41), (5,0), (5,41)


def pair_stable(loop: ScalarLoop, m: float, b: float, k_eq: float) -> tuple[bool, ...]:
    return tuple(loop.stable(m, b, c, k_eq) for c in CORNERS)


def stability_map(plant, k_eq, grid=None, corners=None, sampling=None):
    return model_stability_map(ScalarLoop(plant, sampling=sampling), k_eq, grid, corners)


def test_corners_are_the_paper_bounds() -> None:
    assert [(c.m_eq, c.b_eq) for c in CORNERS] == [(0, 0), (0, 41), (5, 0), (5, 41)]


def test_release_example_keq_17000() -> None:
    # Paper: m = 50, b = 780 is stable considering only m_eq = 5, unstable when the human releases.
    st = dict(zip(CORNERS, pair_stable(PAPER, 50.0, 780.0, 17000.0), strict=True))
    assert st[Corner(5, 0)] and st[Corner(5, 41)]
    assert not st[Corner(0, 0)] and not st[Corner(0, 41)]


def test_paper_sets_robustly_stable_keq_17000() -> None:
    for s in load_sets().values():
        assert all(pair_stable(PAPER, s.m, s.b, 17000.0)), s


def test_damping_can_destabilise_keq_401() -> None:
    # Paper, k_e = 0: m = 0.5, b = 17 is stable for b_eq = 0 (m_eq = 5) but not for b_eq = 41;
    # the lowest allowable b is 23 when b_eq is at its maximum.
    st = dict(zip(CORNERS, pair_stable(PAPER, 0.5, 17.0, 401.0), strict=True))
    assert st[Corner(5, 0)]
    assert not st[Corner(5, 41)] and not st[Corner(0, 41)]
    b_min = PAPER.lowest_stable_b(0.5, (Corner(0, 41), Corner(5, 41)), 401.0)
    assert b_min == pytest.approx(23.0, abs=1.0)
    assert PAPER.lowest_stable_b(0.5, None, 401.0) == pytest.approx(b_min)  # b_eq = 41 decides


def _ref_stable_continuous(m: float, b: float, corner: Corner, k_eq: float) -> bool:
    """Independent reference: poles of T(s) by python-control, per point."""
    return bool(np.all(control.poles(Loop(G, corner, k_eq).closed_loop(m, b)).real < 0))


@pytest.mark.parametrize("k_eq", [17000.0, 401.0])
def test_map_matches_python_control_per_point(k_eq: float) -> None:
    grid = MapGrid(m_max=60.0, b_max=1600.0 if k_eq > 1000 else 100.0, n_m=9, n_b=9)
    smap = stability_map(G, k_eq, grid)
    for cm in smap.corners:
        ref = [[_ref_stable_continuous(m, b, cm.corner, k_eq) for b in smap.b] for m in smap.m]
        np.testing.assert_array_equal(cm.stable, np.array(ref))
    assert np.array_equal(smap.robust, np.logical_and.reduce([c.stable for c in smap.corners]))


def _ref_stable_sampled(m: float, b: float, corner: Corner, k_eq: float, s: Sampling) -> bool:
    """Independent reference: eigenvalues of the sampled closed loop built from per-block
    state-space models (python-control c2d of G, digital H and Y, integrator, differences)."""
    t = s.dt_s
    g = control.c2d(control.ss(G.tf()), t, "zoh")
    h = control.ss(control.tf(*butterworth_digital(5.0, s.fs_hz, 2), t))
    y = control.ss(control.tf(*admittance_digital(m, b, s.fs_hz, s.admittance_method), t))
    integ = control.ss(control.tf([t, 0.0], [1.0, -1.0], t))
    e_num = [
        corner.m_eq / t**2 + corner.b_eq / t + k_eq,
        -2 * corner.m_eq / t**2 - corner.b_eq / t,
        corner.m_eq / t**2,
    ]
    env = control.ss(control.tf(e_num, [1.0, 0.0, 0.0], t))
    delay = control.ss(control.tf([1.0], [1.0] + [0.0] * s.delay_samples, t))
    cl = control.feedback(g * integ * delay * y * h * env, 1)
    return bool(np.max(np.abs(np.linalg.eigvals(cl.A))) < 1.0)


@pytest.mark.parametrize(
    "sampling",
    [Sampling(), Sampling(admittance_method="tustin"), Sampling(delay_samples=2)],
    ids=["backward_euler", "tustin", "delay2"],
)
def test_sampled_map_matches_state_space_reference(sampling: Sampling) -> None:
    for k_eq, b_max in ((17000.0, 1600.0), (401.0, 100.0)):
        grid = MapGrid(m_max=60.0, b_max=b_max, n_m=6, n_b=6)
        smap = stability_map(G, k_eq, grid, corners=(CORNERS[0], CORNERS[3]), sampling=sampling)
        for cm in smap.corners:
            ref = [
                [_ref_stable_sampled(m, b, cm.corner, k_eq, sampling) for b in smap.b]
                for m in smap.m
            ]
            np.testing.assert_array_equal(cm.stable, np.array(ref))


def test_sampled_loop_approaches_continuous_at_high_rate() -> None:
    """The sampled-data loop tends to the continuous one as T -> 0, at first order in T: halving
    the period halves the boundary's offset."""

    def b_min(sampling: Sampling | None) -> float | None:
        return ScalarLoop(G, sampling=sampling).lowest_stable_b(20.0, None, 17000.0)

    cont = b_min(None)
    f1 = b_min(Sampling(fs_hz=1000.0, ticks_per_sample=1))
    f2 = b_min(Sampling(fs_hz=2000.0, ticks_per_sample=1))
    assert f2 == pytest.approx(cont, rel=1e-2)
    assert (cont - f2) == pytest.approx(0.5 * (cont - f1), rel=0.05)
    slow = b_min(Sampling(fs_hz=500.0, delay_samples=5))
    assert slow > cont  # delay needs more damping


def test_b_min_is_lowest_stable_grid_point_without_monotonicity() -> None:
    smap = stability_map(G, 17000.0, MapGrid(n_m=7, n_b=50))
    for cm in smap.corners:
        for i in range(len(smap.m)):
            idx = np.flatnonzero(cm.stable[i])
            expect = smap.b[idx[0]] if idx.size else np.nan
            np.testing.assert_equal(cm.b_min[i], expect)


def test_gain_margin_matches_python_control() -> None:
    """The Routh scan in the gain against python-control's margins of L = G Y H Z_eq built from
    its blocks here."""
    n_h, d_h = butterworth_analog(5.0, 2)
    for c in CORNERS:
        loop = Loop(G, c, 17000.0)
        gm = loop.gain_margin_db(20.0, 900.0)
        L = (G.tf() * control.tf([1.0], [20.0, 900.0]) * control.tf(list(n_h), list(d_h))
             * control.tf([c.m_eq, c.b_eq, 17000.0], [1.0, 0.0]))  # fmt: skip
        ref, pm, _, _, _, _ = control.stability_margins(L)
        assert float(gm) == pytest.approx(20 * np.log10(ref), abs=1e-3)
        assert loop.margins(20.0, 900.0).gain_margin_db == pytest.approx(20 * np.log10(ref))
        assert loop.margins(20.0, 900.0).phase_margin_deg == pytest.approx(pm)


TERMS = LoopTerms(m_tool_kg=2.0, compliance=((1.0,), (2.0, 300.0, 2.0e5)),
                  contact_stiffness_n_per_m=5.0e5, m_env_kg=0.3)  # fmt: skip


def _reference_closed_loop(m: float, b: float, corner: Corner, k_eq: float, t: LoopTerms):
    """F_h → v of the loop with the robot's terms, interconnected by python-control from the
    physical equations: V = G V_ref + C·(s F_ext), s F_ext = −P V (P = m_e s² + b_eq s + k,
    m_e = m_eq + m_env, 1/k = 1/k_eq + 1/k_c), F_filt = H (P + m_tool s²)/s V,
    V_ref = Y (F_h − F_filt)."""
    k = 1.0 / (1.0 / k_eq + 1.0 / t.contact_stiffness_n_per_m)
    m_e = corner.m_eq + t.m_env_kg
    n_c, d_c = t.compliance or ((0.0,), (1.0,))  # a rigid arm: C = 0
    n_h, d_h = butterworth_analog(5.0, 2)
    y = control.tf([1.0], [m, b], inputs="e", outputs="v_ref")
    cp = control.ss(control.tf(np.polymul(n_c, [m_e, corner.b_eq, k]), d_c))
    # V = G V_ref − C P V: the arm's own loop (C P is biproper: closed apart, by feedback)
    arm = control.ss(control.feedback(control.ss([], [], [], [[1.0]]), cp) * control.ss(G.tf()))
    arm = control.ss(arm, inputs="v_ref", outputs="v")
    hz = control.tf(np.polymul(n_h, [m_e + t.m_tool_kg, corner.b_eq, k]),
                    np.polymul(d_h, [1.0, 0.0]), inputs="v", outputs="F_f")  # fmt: skip
    err = control.summing_junction(["F_h", "-F_f"], "e")
    return control.interconnect([y, arm, hz, err], inplist=["F_h"], outlist=["v"])


@pytest.mark.parametrize("terms", [LoopTerms(), TERMS], ids=["paper", "robot_terms"])
def test_closed_loop_with_terms_matches_an_interconnection(terms: LoopTerms) -> None:
    """T = G'Y/(1 + G'Y H Z_s) honours the LoopTerms: its poles, χ's roots and its response equal
    those of the loop interconnected from the physical equations."""
    corner, k_eq, m, b = Corner(2.0, 10.0), 17000.0, 20.0, 900.0
    loop = Loop(G, corner, k_eq, terms=terms)
    ref = _reference_closed_loop(m, b, corner, k_eq, terms)
    want = np.sort_complex(np.linalg.eigvals(ref.A))
    T = loop.closed_loop(m, b)
    np.testing.assert_allclose(np.sort_complex(loop.poles(m, b)), want, rtol=1e-6)
    np.testing.assert_allclose(np.sort_complex(control.poles(T)), want, rtol=1e-6)
    f = np.array([0.1, 1.0, 3.0, 10.0])
    np.testing.assert_allclose(T(2j * np.pi * f), np.squeeze(ref(2j * np.pi * f)), rtol=1e-8)
    if terms.compliance is not None:  # and it is not the terms-free loop
        bare = np.sort_complex(Loop(G, corner, k_eq).poles(m, b))
        assert bare.size != want.size or not np.allclose(bare, want, rtol=1e-3)


@pytest.mark.parametrize("terms", [LoopTerms(), TERMS], ids=["paper", "robot_terms"])
def test_sampled_closed_loop_poles_are_chi_roots(terms: LoopTerms) -> None:
    """The sampled closed loop built from per-block state-space models has χ's roots (built in w
    from each factor's roots) as its eigenvalues."""
    loop = Loop(G, Corner(5.0, 41.0), 17000.0, sampling=Sampling(delay_samples=1), terms=terms)
    z_chi = np.sort_complex(loop.charpoly.roots(20.0, 900.0))
    z_ss = np.sort_complex(np.linalg.eigvals(loop.closed_loop(20.0, 900.0).A))
    # atol: the double root at z ≈ 0 (the delay, the reference's memory) is found to ~√ε
    np.testing.assert_allclose(z_ss, z_chi, atol=5e-6)
    assert np.max(np.abs(z_chi)) < 1.0


def test_assess_pair_set_ii() -> None:
    a = assess_pair(20.0, 900.0)
    assert a.robust and all(a.stable)
    assert a.b_min_robust is not None and a.b_min_robust < 900.0
    assert a.min_gain_margin_db == pytest.approx(min(a.gain_margin_db))
    assert a.min_gain_margin_db > 0.0
    assert not assess_pair(50.0, 780.0).robust
    assert "robustly stable" in a.summary()


def test_map_speed_shape_200x200() -> None:
    # Not timed: just that the default 200 x 200 x 4 map is built and shaped as documented.
    smap = stability_map(G, 17000.0)
    assert smap.robust.shape == (200, 200) and len(smap.corners) == 4
    assert smap.m[-1] == 60.0 and smap.b[-1] == 1600.0 and smap.m[0] > 0 and smap.b[0] > 0


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: pair_stable(PAPER, 0.0, 900.0, 17000.0), r"m = 0\.0 must be finite and > 0"),
        (lambda: pair_stable(PAPER, 20.0, -1.0, 17000.0), r"b = -1\.0 must be finite and > 0"),
        (lambda: pair_stable(PAPER, float("inf"), 9.0, 17000.0), r"m = inf must be finite"),
        (lambda: pair_stable(PAPER, 20.0, 900.0, 0.0), r"k_eq = 0\.0 must be finite and > 0"),
        (lambda: pair_stable(PAPER, 20.0, 900.0, float("nan")), r"k_eq = nan"),
        (lambda: PAPER.lowest_stable_b(20.0, (), 17000.0), r"at least one"),
        (lambda: Loop(G, CORNERS[0], 17000.0).sampled_plant_zpk(), r"needs a sampled loop"),
        (lambda: Corner(-1.0, 0.0), r"m_eq = -1\.0 must be finite and >= 0"),
        (lambda: Corner(0.0, -41.0), r"b_eq = -41\.0 must be finite and >= 0"),
        (lambda: MapGrid(n_m=1), r"n_m = 1 must be an integer within \[2, 1000\]"),
        (lambda: MapGrid(n_b=1001), r"n_b = 1001 must be an integer within \[2, 1000\]"),
        (lambda: MapGrid(m_max=2000.0), r"m_max = 2000\.0 must be <= 1000"),
        (lambda: MapGrid(m_max=-60.0), r"m_max = -60\.0 must be > 0"),
        (lambda: MapGrid(b_min=2000.0), r"b_min = 2000\.0 must be < b_max.*inverted"),
        (lambda: MapGrid(m_max=float("nan")), r"m_max = nan must be a finite"),
        (lambda: stability_map(G, 17000.0, corners=()), r"at least one"),
        (lambda: assess_pair(20.0, 0.0), r"b = 0\.0 must be finite and > 0"),
        (
            lambda: Loop(G, CORNERS[0], 17000.0, sampling=Sampling(fs_hz=20000.0)),
            r"Sampling.fs_hz = 20000.0 is outside the allowed range",
        ),
    ],
)
def test_bad_input(call, match: str) -> None:
    # AnalysisError for the analysis' own checks, ConfigError for a configuration field's range:
    # both are InputErrors (bad input, one clear message).
    with pytest.raises(InputError, match=match):
        call()


def test_sampled_impedance_of_a_polynomial_force_path():
    """Z_c = (b s + k)(s + 300)/(s + 300) has r(s) = 0: realised without scipy's BadCoefficients
    warning (an error here), Z_d(1) = k."""
    num, den = np.polymul([41.0, 17000.0], [1.0, 300.0]), np.array([1.0, 300.0])
    zeros, poles, gain = sampled_impedance(num, den, Sampling())
    assert gain * np.prod(1 - zeros) / np.prod(1 - poles) == pytest.approx(17000.0, rel=1e-12)
