"""The 2/1 fitter recovers known systems: exactly from exact data, without bias under noise."""

from __future__ import annotations

import numpy as np
import pytest

from cobot_drill.identification import FitError, fit_tf21, tf21_response
from conftest import PAPER_T

F = np.geomspace(0.01, 20.0, 60)
SYSTEMS = [*PAPER_T.values(), (0.0, 400.0, 28.0, 400.0), (12.0, 180.0, 10.0, 190.0)]


@pytest.mark.parametrize("p", SYSTEMS)
@pytest.mark.parametrize("residual", ["log", "complex"])
def test_exact_data_is_recovered(p, residual):
    p = np.array(p)
    fit = fit_tf21(F, tf21_response(p, F), residual=residual)
    np.testing.assert_allclose(fit.params, p, rtol=5e-3, atol=1e-6 * np.abs(p).max())
    assert fit.fit_percent >= 99.5
    assert fit.max_db_dev < 0.1
    assert fit.max_deg_dev < 1.0


def test_relative_noise_gives_no_bias():
    """Monte Carlo, 5 % complex relative noise, fixed seed: the mean estimate is unbiased."""
    rng = np.random.default_rng(12345)
    p = np.array(PAPER_T[2])
    H = tf21_response(p, F)
    n_runs = 150
    est = np.empty((n_runs, 4))
    for k in range(n_runs):
        e = 0.05 * (rng.standard_normal(F.size) + 1j * rng.standard_normal(F.size)) / np.sqrt(2)
        Hn = H * (1 + e)
        est[k] = fit_tf21(F, Hn, sigma=0.05 * np.abs(Hn)).params
    bias = est.mean(axis=0) / p - 1
    se = est.std(axis=0, ddof=1) / np.sqrt(n_runs) / p
    assert np.all(np.abs(bias) < 0.01)  # < 1 % per parameter
    assert np.all(np.abs(bias) < 3.5 * se)  # indistinguishable from zero


@pytest.mark.parametrize(
    ("f", "H", "kw", "match"),
    [
        (F[:2], tf21_response(np.array(PAPER_T[2]), F[:2]), {}, "need ≥ 3 points"),
        (F, np.full(F.size, np.nan + 0j), {}, "finite"),
        (-F, tf21_response(np.array(PAPER_T[2]), F), {}, "> 0"),
        (F, tf21_response(np.array(PAPER_T[2]), F), {"residual": "abs"}, "unknown residual"),
    ],
)
def test_bad_fit_input(f, H, kw, match):
    with pytest.raises(FitError, match=match):
        fit_tf21(f, H, **kw)


def test_bandwidth_of_a_butterworth_pair_is_its_corner():
    """ω²/(s² + √2 ω s + ω²) is 3 dB down at ω exactly."""
    from cobot_drill.identification.fit import Fit21

    w = 2 * np.pi * 7.0
    fit = Fit21(0.0, w * w, np.sqrt(2.0) * w, w * w, 100.0, 0.0, 0.0, 10)
    assert fit.bandwidth_hz() == pytest.approx(7.0, rel=1e-9)
    assert np.isnan(fit.bandwidth_hz(f_max_hz=5.0))
