"""Parasitic impedance and its cost: the paper's qualitative statements and analytic checks."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from cobot_drill.analysis import (
    CostSettings,
    MapGrid,
    butterworth_digital,
    cost_frequencies_hz,
    cost_map,
    cost_weights,
    paper_plant,
    parasitic_cost,
    parasitic_impedance,
    stability_map,
    transparency_map,
)

G = paper_plant()


def test_delta_z_is_inverse_of_gyh() -> None:
    f = np.array([0.01, 1.0, 10.0])
    w = 2 * np.pi * f
    num, den = scipy.signal.butter(2, 2 * np.pi * 5.0, analog=True)
    h = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
    y = 1.0 / (20.0 * 1j * w + 900.0)
    np.testing.assert_allclose(
        parasitic_impedance(G, 20.0, 900.0, f), 1.0 / np.abs(G.response(w) * y * h), rtol=1e-12
    )


def test_weights_and_frequencies() -> None:
    f = cost_frequencies_hz()
    assert f[0] == pytest.approx(0.01) and f[-1] == pytest.approx(30.0) and len(f) == 200
    w = cost_weights(np.array([0.01, 5.0, 50.0]))
    assert w[0] == pytest.approx(1.0, abs=1e-9)
    assert w[1] == pytest.approx(1 / np.sqrt(2))
    assert w[2] == pytest.approx(10.0**-5, rel=1e-3)  # 5th order: -100 dB/decade


def test_lower_m_and_b_lower_cost() -> None:
    c = cost_map(G, MapGrid(m_max=60, b_max=1600, n_m=12, n_b=12))
    assert np.all(np.diff(c, axis=0) > 0)  # increasing in m
    assert np.all(np.diff(c, axis=1) > 0)  # increasing in b


def test_b_dominates_at_low_frequency_m_at_high() -> None:
    f = np.array([0.01, 30.0])
    base = parasitic_impedance(G, 20.0, 900.0, f)
    more_b = parasitic_impedance(G, 20.0, 1800.0, f) / base
    more_m = parasitic_impedance(G, 40.0, 900.0, f) / base
    assert more_b[0] == pytest.approx(2.0, rel=1e-3) and more_m[0] == pytest.approx(1.0, abs=1e-3)
    assert more_m[1] > more_b[1]


def test_sets_cost_order() -> None:
    c = {n: float(parasitic_cost(G, m, b)) for n, (m, b) in
         {"I": (20, 1500), "II": (20, 900), "III": (50, 900)}.items()}  # fmt: skip
    assert c["II"] < c["III"] < c["I"]


def test_allowable_is_cost_where_robust() -> None:
    smap = stability_map(G, 17000.0, MapGrid(n_m=10, n_b=10))
    t = transparency_map(G, smap)
    assert np.array_equal(np.isnan(t.allowable), ~smap.robust)
    np.testing.assert_array_equal(t.allowable[smap.robust], t.cost[smap.robust])


def test_digital_filter_prewarped() -> None:
    b, a = butterworth_digital(5.0, 500.0, 2)
    _, h = scipy.signal.freqz(b, a, worN=[0.0, 5.0], fs=500.0)
    assert abs(h[0]) == pytest.approx(1.0) and abs(h[1]) == pytest.approx(1 / np.sqrt(2))


def test_cost_settings_validate() -> None:
    from cobot_drill.errors import ConfigError

    with pytest.raises(ConfigError, match=r"f_max_hz = 0\.01 must be > f_min_hz"):
        CostSettings(f_min_hz=0.01, f_max_hz=0.01)


def test_one_over_y_through_lti_is_m_jw_plus_b_bit_for_bit() -> None:
    """1/Y = m s + b on a grid of pairs by :func:`cobot_drill.lti.polynomial`: the hand-written
    m jω + b to the bit (the cost's numbers did not move when it went through lti)."""
    from cobot_drill import lti

    f = cost_frequencies_hz()
    m, b = np.linspace(0.5, 40.0, 7)[:, None, None], np.linspace(1.0, 3000.0, 9)[None, :, None]
    w = 2.0 * np.pi * f
    assert np.array_equal(lti.polynomial((m, b), f), m * (1j * w) + b)
