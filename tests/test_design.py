"""The design map, its Pareto set and the recommendation (cobot_drill.analysis.design): the
Pareto set against brute-force dominance, the cost's ray property against the weights, the
recommendation against a brute-force search over pairs, the sets on the map, the figures."""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.figure import Figure

from cobot_drill.analysis.design import (
    DesignError,
    design_map,
    pareto_indices,
    place_sets,
    plot_design,
    plot_tradeoff,
    recommend,
)
from cobot_drill.analysis.errors import AnalysisError
from cobot_drill.analysis.robustness import RayEngine, RayGrid, UncertaintyBox, worst_case
from cobot_drill.analysis.settings import CostSettings, load_analysis_config
from cobot_drill.analysis.transparency import parasitic_cost
from cobot_drill.control.parameter_sets import load_sets
from cobot_drill.identification.plant import paper_loop

PAPER = paper_loop()
GRID = RayGrid.covering((1.0, 60.0), (10.0, 1600.0), 15, 15)


@pytest.fixture(scope="module")
def engine():
    return RayEngine(PAPER)


@pytest.fixture(scope="module")
def dmap(engine):
    return design_map(engine, PAPER.plant, GRID, box_grid=(2, 2, 3))


def test_pareto_indices_against_brute_force() -> None:
    rng = np.random.default_rng(3)
    cost = rng.normal(size=(9, 11)).round(1)
    margin = rng.normal(size=(9, 11)).round(1)
    mask = rng.random((9, 11)) < 0.8
    got = {tuple(x) for x in pareto_indices(cost, margin, mask)}
    pts = [tuple(x) for x in np.argwhere(mask)]
    ref = {
        p for p in pts
        if not any(cost[q] <= cost[p] and margin[q] >= margin[p]
                   and (cost[q] < cost[p] or margin[q] > margin[p]) for q in pts)
    }  # fmt: skip
    assert got == ref


def test_cost_along_a_ray_is_w_log10_m_plus_a_constant() -> None:
    """C(m, βm) − W log10 m does not depend on m (W = 1: C's weights W(f) / Σ W(f) sum to one):
    the design map's ray property."""
    cost = CostSettings()
    w = 1.0
    for beta in (5.0, 45.0, 700.0):
        m = np.array([1.0, 7.0, 60.0])
        c = parasitic_cost(PAPER.plant, m, beta * m, cost, PAPER.filt)
        np.testing.assert_allclose(c - w * np.log10(m), (c - w * np.log10(m))[0], atol=1e-9)


def test_design_map_pareto_on_the_light_masses(dmap) -> None:
    g = dmap.grid
    assert dmap.cost.shape == dmap.margin_db.shape == g.b.shape
    assert dmap.pareto.shape[0] >= 5
    m_front = g.m[dmap.pareto[:, 0], dmap.pareto[:, 1]]
    # mass is parasitic: the front lies on the light masses (the grid's, far below the sets')
    assert np.median(m_front) <= 2.0 and m_front.max() < 10.0
    fin = np.isfinite(dmap.front_cost)
    assert fin.sum() >= 5 and np.all(np.diff(dmap.front_cost[fin]) > 0)


def test_recommendation_against_brute_force(engine, dmap) -> None:
    """No pair of a brute-force grid that meets the margin (worst case over the same box grid)
    is cheaper than the recommendation, and the recommendation meets it over the whole box."""
    req = 3.0
    rec = recommend(None, req, engine, PAPER.plant, dmap)
    p = rec.point
    assert p.margin_db >= req - 0.011
    assert p.worst.location == "vertex"
    best = math.inf
    for m in np.geomspace(1.0, 60.0, 8):
        for b in np.geomspace(400.0, 1600.0, 16):
            c = float(parasitic_cost(PAPER.plant, m, b, dmap.cost_settings, dmap.filt))
            if c < best and worst_case(engine, m, b, grid=(2, 2, 3), refine=False).value >= req:
                best = c
    assert p.cost <= best + 1e-6
    assert GRID.m_range_kg[0] <= p.m_kg <= 1.01  # the lightest mass of the range
    assert rec.to_dict()["point"]["worst"]["location"] == "vertex"


def test_sets_on_the_map(engine, dmap) -> None:
    placed = {p.name: p for p in place_sets(load_sets(), engine, dmap, PAPER.plant)}
    assert set(placed) == {"I", "II", "III"}
    ii = placed["II"]
    # set II's worst case is the corner (0, 0) at k_eq_max: the maps' Routh gain scan agrees
    loop = engine.loop(ii.worst.point)
    assert ii.margin_db == pytest.approx(float(loop.gain_margin_db(20.0, 900.0)), abs=0.01)
    assert all(p.dominated for p in placed.values())
    rec = recommend(None, ii.margin_db, engine, PAPER.plant, dmap)
    # same robustness, clearly more transparent (C is a mean: 10 of the old sum over 200
    # frequencies, whose weights sum to 157.8, is 0.063)
    assert rec.point.cost < ii.cost - 0.063
    assert rec.point.margin_db >= ii.margin_db - 0.011


def test_recommend_rejects_bad_and_unreachable_margins(engine, dmap) -> None:
    for bad in (-1.0, 40.0, math.nan, True):
        with pytest.raises(AnalysisError, match="required_margin_db"):
            recommend(None, bad, engine, PAPER.plant, dmap)
    with pytest.raises(DesignError, match="no pair"):
        recommend(None, 30.0, engine, PAPER.plant, dmap)


def test_recommend_reads_the_box_from_bounds(engine, dmap) -> None:
    b = load_analysis_config().bounds
    rec = recommend(b, 2.0, engine, PAPER.plant, dmap)
    assert rec.point.worst.point.k_eq_N_per_m == b.k_eq_max
    assert UncertaintyBox.from_bounds(b) == UncertaintyBox()


def test_figures(engine, dmap, tmp_path) -> None:
    placed = place_sets(load_sets(), engine, dmap, PAPER.plant)
    rec = recommend(None, 2.0, engine, PAPER.plant, dmap)
    ax = plot_design(dmap, rec, placed)
    assert ax.get_xlabel().startswith("admittance mass")
    fig = Figure()
    a1, a2 = fig.subplots(1, 2)
    assert plot_design(dmap, rec, placed, ax=a1) is a1
    assert plot_tradeoff(dmap, rec, placed, ax=a2) is a2
    fig.savefig(tmp_path / "d.png")
    assert (tmp_path / "d.png").stat().st_size > 1000
