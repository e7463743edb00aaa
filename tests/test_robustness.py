"""The robustness metric over the uncertainty box (cobot_drill.analysis.box, .rays, .robustness):
the box from analysis.toml, the gain margin against the existing Routh scan and against direct
stability tests, the state-space matrices against χ, the worst-case search against a brute-force
grid, the ray maps against pair-by-pair evaluation, the candidates' scores."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from cobot_drill.analysis import arm_model as am
from cobot_drill.analysis.errors import AnalysisError
from cobot_drill.analysis.loop import Corner
from cobot_drill.analysis.robustness import (
    BoxPoint,
    Metric,
    RayEngine,
    RayGrid,
    UncertaintyBox,
    compare_candidates,
    margin_at,
    search_box,
    set_margin_db,
    stable_sets,
    worst_case,
    worst_case_map,
)
from cobot_drill.analysis.settings import Sampling, load_analysis_config
from cobot_drill.analysis.stability import corners_from_bounds
from cobot_drill.control.parameter_sets import load_sets
from cobot_drill.identification.plant import SimPlantOptions, paper_loop, sim_loop

PAPER = paper_loop()
PAPER_500 = dataclasses.replace(PAPER, sampling=Sampling.of())


@pytest.fixture(scope="module")
def sim(robot):
    return sim_loop(robot)


# --- the box -----------------------------------------------------------------------------------
def test_box_is_analysis_toml_bounds() -> None:
    b = load_analysis_config().bounds
    box = UncertaintyBox.from_bounds(b)
    assert (box.m_eq_min_kg, box.m_eq_max_kg) == (0.0, b.m_h_max)
    assert (box.b_eq_min_N_s_per_m, box.b_eq_max_N_s_per_m) == (0.0, b.b_h_max)
    assert (box.k_eq_min_N_per_m, box.k_eq_max_N_per_m) == (b.k_eq_min, b.k_eq_max)
    verts = box.vertices()
    assert len(verts) == 8
    # the paper's 4 corners (m_eq, b_eq) at both ends of k_eq
    assert {(v.m_eq_kg, v.b_eq_N_s_per_m) for v in verts} == {
        (c.m_eq, c.b_eq) for c in corners_from_bounds(b)
    }
    assert {v.k_eq_N_per_m for v in verts} == {b.k_eq_min, b.k_eq_max}
    assert all(box.where(v) == "vertex" for v in verts)
    mid = box.point([0.5, 0.5, 0.5])
    assert box.where(mid) == "interior"
    assert math.isclose(mid.k_eq_N_per_m, math.sqrt(b.k_eq_min * b.k_eq_max))
    assert box.where(box.point([0.0, 0.5, 1.0])) == "edge"
    assert box.where(box.point([0.5, 0.5, 1.0])) == "face"
    np.testing.assert_allclose(box.coords(mid), [0.5, 0.5, 0.5])
    assert len(box.grid((3, 2, 4))) == 24


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"m_eq_max_kg": -1.0}, "m_eq range"),
        ({"k_eq_min_N_per_m": 0.0}, "k_eq range"),
        ({"k_eq_min_N_per_m": 500.0, "k_eq_max_N_per_m": 400.0}, "k_eq range"),
        ({"b_eq_max_N_s_per_m": math.nan}, "finite"),
    ],
)
def test_box_rejects_bad_bounds(kw, match) -> None:
    with pytest.raises(AnalysisError, match=match):
        UncertaintyBox(**kw)


def test_box_grid_and_point_validation() -> None:
    box = UncertaintyBox()
    with pytest.raises(AnalysisError, match="three integers"):
        box.grid((2, 2))
    with pytest.raises(AnalysisError, match="k_eq_N_per_m"):
        BoxPoint(0.0, 0.0, -1.0)
    with pytest.raises(AnalysisError, match="m_eq"):
        BoxPoint(-1.0, 0.0, 100.0)
    degenerate = UncertaintyBox(k_eq_min_N_per_m=17000.0)
    assert degenerate.free_axes == (0, 1)
    assert len(degenerate.vertices()) == 4


# --- the gain margin ---------------------------------------------------------------------------
@pytest.mark.parametrize("model", [PAPER, PAPER_500], ids=["continuous", "500 Hz"])
def test_gain_margin_matches_stability_scan(model) -> None:
    """Against Loop.gain_margin_db (the maps' scan in the gain, an independent code path)."""
    eng = RayEngine(model)
    for c in corners_from_bounds():
        p = BoxPoint(c.m_eq, c.b_eq, 17000.0)
        for m, b in ((20.0, 900.0), (5.0, 1200.0)):
            ref = float(model.at(p.corner, p.k_eq).gain_margin_db(m, b))
            assert margin_at(eng, Metric.GAIN_MARGIN, m, b, p) == pytest.approx(ref, abs=0.01)


def test_gain_margin_is_signed_and_scales_along_the_ray() -> None:
    eng = RayEngine(PAPER)
    p = BoxPoint(0.0, 0.0, 17000.0)
    gm = margin_at(eng, Metric.GAIN_MARGIN, 20.0, 900.0, p)
    # twice the mass and damping: half the loop gain, 6.02 dB more (the upper end binds)
    assert margin_at(eng, Metric.GAIN_MARGIN, 40.0, 1800.0, p) == pytest.approx(
        gm + 6.0206, abs=0.01
    )
    # an unstable pair: negative, the gain reduction it needs
    bad = margin_at(eng, Metric.GAIN_MARGIN, 20.0, 300.0, p)
    assert bad < 0
    k = 10 ** (-bad / 20)
    assert eng.loop(p).stable(20.0 * k * 1.01, 300.0 * k * 1.01)
    assert not eng.loop(p).stable(20.0 * k * 0.99, 300.0 * k * 0.99)


def test_arm_gain_margin_matches_direct_bisection(sim) -> None:
    """The multibody loop's margin (its matrix basis) against bisection on ArmLoop.stable."""
    eng = RayEngine(sim)
    p = BoxPoint(0.0, 0.0, 17000.0)
    gm = margin_at(eng, Metric.GAIN_MARGIN, 20.0, 900.0, p)
    k = 10 ** (gm / 20.0)
    assert sim.stable(20.0 / (0.998 * k), 900.0 / (0.998 * k), p.corner, p.k_eq)
    assert not sim.stable(20.0 / (1.002 * k), 900.0 / (1.002 * k), p.corner, p.k_eq)


def test_arm_basis_reproduces_its_matrix(sim) -> None:
    eng = RayEngine(sim)
    p = BoxPoint(2.0, 10.0, 5000.0)
    M = eng.matrices(p, np.array(13.0), np.array(777.0))
    ref = am.sampled_matrix(sim.arm, 13.0, 777.0, p.corner, p.k_eq, min(401.0, p.k_eq), sim.filt,
                            sim.sampling)  # fmt: skip
    np.testing.assert_allclose(M, ref, atol=1e-9 * np.abs(ref).max())


@pytest.mark.parametrize("delay", [None, 0, 2])
def test_scalar_matrices_match_charpoly(robot, delay) -> None:
    """The ScalarLoop's state-space closed loop (the switching analysis's) has χ's roots."""
    if delay is None:
        model = PAPER
    else:
        model = sim_loop(robot, SimPlantOptions(multibody=False, delay_samples=delay))
    eng = RayEngine(model)
    for p in (BoxPoint(5.0, 41.0, 17000.0), BoxPoint(0.0, 0.0, 401.0)):
        for m, b in ((20.0, 900.0), (3.0, 300.0)):
            ev = np.linalg.eigvals(eng.matrices(p, np.array(m), np.array(b)))
            r = eng.loop(p).charpoly.roots(m, b)
            if model.sampling is not None:
                ev, r = ev[np.abs(ev) > 1e-9], r[np.abs(r) > 1e-9]
            assert ev.size == r.size
            for x in ev:
                assert np.min(np.abs(x - r)) < 1e-5 * max(1.0, abs(x))


def test_stable_sets_find_a_pocket_np_roots_confirm() -> None:
    """A low-damping ray with a stable pocket: two intervals, checked with numpy's roots."""
    eng = RayEngine(PAPER)
    p = BoxPoint(2.5, 20.5, 1023.2235092875728)
    m_ref = math.sqrt(80.0)
    (iv,) = stable_sets(eng, p, m_ref, np.array([0.25]), (-3.0, 3.0))
    assert iv.shape[0] == 2
    poly = eng.loop(p).charpoly
    for s in np.linspace(-3.0, 3.0, 121):
        k = 10.0**s
        roots_stable = bool(np.all(poly.roots(m_ref / k, 0.25 * m_ref / k).real < 0))
        inside = bool(np.any((iv[:, 0] < s) & (s < iv[:, 1])))
        near = np.min(np.abs(iv - s)) < 2e-3
        assert near or roots_stable == inside, s


def test_set_margin_db() -> None:
    iv = np.array([[-np.inf, -1.0], [0.5, 1.0]])
    np.testing.assert_allclose(set_margin_db(iv, np.array([-2.0, 0.0, 0.75, 2.0])),
                               [20.0, -10.0, 5.0, -20.0])  # fmt: skip
    assert set_margin_db(np.zeros((0, 2)), 0.0) == -40.0
    assert set_margin_db(np.array([[-np.inf, np.inf]]), 0.0) == 40.0


# --- the worst case over the box ---------------------------------------------------------------
def test_search_box_finds_an_interior_minimum() -> None:
    """The search itself, on a function whose minimum lies inside the box (off the grid)."""
    box = UncertaintyBox(1.0, 10.0, 5000.0, 9000.0)
    target = box.point([0.37, 0.81, 0.55])

    def fun(p: BoxPoint) -> float:
        u = box.coords(p) - box.coords(target)
        return float(u @ u) - 3.0

    res = search_box(fun, box, (2, 2, 3))
    assert res.grid_value > -2.9
    assert res.value == pytest.approx(-3.0, abs=1e-4)
    np.testing.assert_allclose(box.coords(res.point), box.coords(target), atol=0.02)
    assert box.where(res.point) == "interior"


@pytest.mark.parametrize("metric", [Metric.GAIN_MARGIN, Metric.DECAY_RATE])
@pytest.mark.parametrize("pair", [(20.0, 900.0), (2.0, 700.0)])
def test_worst_case_matches_brute_force_grid(metric, pair) -> None:
    """The search (coarse grid + local refinement) against a 9 x 9 x 9 brute-force grid on a
    small box; the refined value is never above the brute-force minimum by more than the
    metric's resolution, nor far below it."""
    box = UncertaintyBox(1.0, 10.0, 5000.0, 9000.0)
    eng = RayEngine(PAPER)
    m, b = pair
    brute = [(margin_at(eng, metric, m, b, p), p) for p in box.grid((9, 9, 9))]
    v_ref, p_ref = min(brute, key=lambda x: x[0])
    wc = worst_case(eng, m, b, box, metric, grid=(2, 2, 3))
    tol = 0.01 if metric is Metric.GAIN_MARGIN else 1e-3
    assert v_ref - 0.1 <= wc.value <= v_ref + tol
    np.testing.assert_allclose(box.coords(wc.point), box.coords(p_ref), atol=0.15)


@pytest.mark.parametrize("name", ["I", "II", "III"])
def test_sets_worst_case_is_the_papers_corner(name) -> None:
    """The finding: for sets I-III the worst case over the whole box is the paper's corner
    (m_eq, b_eq) = (0, 0) at k_eq = 17000 N/m, which the paper tested."""
    s = load_sets()[name]
    wc = worst_case(PAPER, s.m, s.b)
    assert wc.location == "vertex" and wc.corners_are_worst
    assert (wc.point.m_eq_kg, wc.point.b_eq_N_s_per_m, wc.point.k_eq_N_per_m) == (0, 0, 17000)
    assert wc.value <= wc.grid_value <= wc.corners_value + 1e-12


def test_worst_case_rejects_bad_pair() -> None:
    with pytest.raises(AnalysisError, match="must be finite and > 0"):
        worst_case(PAPER, 0.0, 900.0)
    with pytest.raises(AnalysisError, match="ScalarLoop or an ArmLoop"):
        RayEngine("paper")  # type: ignore[arg-type]


# --- maps --------------------------------------------------------------------------------------
def test_worst_case_map_matches_pair_by_pair() -> None:
    grid = RayGrid.covering((1.0, 60.0), (10.0, 1600.0), 9, 9)
    wmap = worst_case_map(PAPER, grid, box_grid=(2, 2, 3))
    rng = np.random.default_rng(0)
    for _ in range(6):
        i, j = rng.integers(0, 9, 2)
        m, b = float(grid.m[i, j]), float(grid.b[i, j])
        wc = worst_case(PAPER, m, b, grid=(2, 2, 3), refine=False)
        assert wmap.margin_db[i, j] == pytest.approx(wc.value, abs=0.01)
        assert wmap.points[wmap.worst[i, j]] == wc.point or abs(wc.value) >= 39.99
    assert sum(wmap.worst_locations(UncertaintyBox()).values()) == int(grid.inside.sum())


def test_ray_grid_validation() -> None:
    with pytest.raises(AnalysisError, match="low < high"):
        RayGrid.covering((10.0, 1.0), (10.0, 100.0))
    with pytest.raises(AnalysisError, match="n_beta"):
        RayGrid.covering((1.0, 10.0), (10.0, 100.0), 1, 5)
    g = RayGrid.covering((1.0, 10.0), (10.0, 100.0), 5, 4)
    assert g.b.shape == (5, 4) and g.inside[0, -1] and not g.inside[-1, -1]


# --- the candidates ----------------------------------------------------------------------------
def test_candidates_scores() -> None:
    """The comparison behind the choice: the gain margin rises with b wherever the pairs are
    robustly stable; the decay rate falls (the admittance's slow pole k_eq/b)."""
    m = np.array([2.0, 10.0, 40.0])
    b = np.array([400.0, 800.0, 1200.0, 2000.0])
    scores = {s.metric: s for s in compare_candidates(PAPER, m, b, box_grid=(2, 2, 3))}
    gm, dec = scores[Metric.GAIN_MARGIN], scores[Metric.DECAY_RATE]
    assert gm.monotone_in_b == 1.0 and gm.sign_agreement == 1.0
    assert dec.monotone_in_b == 0.0 and dec.sign_agreement == 1.0
    assert scores[Metric.DELAY_MARGIN].monotone_in_b == 1.0
    assert scores[Metric.DAMPING_MARGIN].monotone_in_b == 1.0
    for row in dec.values:  # where stable, more damping is a slower decay
        v = row[row > 0]
        assert v.size >= 2 and np.all(np.diff(v) < 0)
    assert all(d.to_dict()["unit"] for d in scores.values())


def test_decay_rate_is_minus_the_rightmost_pole(sim) -> None:
    eng = RayEngine(sim)
    p = BoxPoint(5.0, 41.0, 401.0)
    ref = -np.max(sim.poles(20.0, 900.0, Corner(5.0, 41.0), 401.0).real)
    assert margin_at(eng, Metric.DECAY_RATE, 20.0, 900.0, p) == pytest.approx(ref, rel=1e-6)


@pytest.mark.slow
def test_sim_worst_case_for_set_ii_matches_brute_force(sim) -> None:
    """The robot as simulated (sampled multibody loop): set II's worst case over the whole box
    against a 7 x 7 x 9 brute-force grid; it is the paper's corner (0, 0, 17000)."""
    box = UncertaintyBox()
    eng = RayEngine(sim, workers=2)
    brute = min(margin_at(eng, Metric.GAIN_MARGIN, 20.0, 900.0, p) for p in box.grid((7, 7, 9)))
    wc = worst_case(eng, 20.0, 900.0, box)
    assert brute - 0.1 <= wc.value <= brute + 0.01
    assert wc.corners_are_worst and wc.location == "vertex"
