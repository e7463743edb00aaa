"""The 500 Hz force filter H and admittance Y against analytic references."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from cobot_drill import ConfigError
from cobot_drill.control.admittance import AdmittanceController, AdmittancePair
from cobot_drill.control.filters import (
    DiscreteFilter,
    FilterError,
    admittance_digital,
    butterworth_digital,
)
from cobot_drill.control.spec import ControllerSpec


def test_butterworth_prewarped_cutoff_and_dc_gain():
    b, a = butterworth_digital(5.0, 500.0, 2)
    _, h = signal.freqz(b, a, worN=[0.0, 5.0], fs=500.0)
    assert abs(h[0]) == pytest.approx(1.0, abs=1e-12)
    assert abs(h[1]) == pytest.approx(1 / np.sqrt(2), abs=1e-12)  # exact at fc: prewarped
    # Close to the analog filter well below fc.
    bn, an = signal.butter(2, 2 * np.pi * 5.0, analog=True)
    _, ha = signal.freqs(bn, an, worN=[2 * np.pi * 1.0])
    _, hd = signal.freqz(b, a, worN=[1.0], fs=500.0)
    assert abs(hd[0]) == pytest.approx(abs(ha[0]), rel=1e-3)


def test_discrete_filter_equals_lfilter():
    rng = np.random.default_rng(3)
    u = rng.standard_normal(500)
    b, a = butterworth_digital(5.0, 500.0, 2)
    f = DiscreteFilter(b, a)
    y = np.array([f.step(np.array([x]))[0] for x in u])
    np.testing.assert_allclose(y, signal.lfilter(b, a, u), atol=1e-12)


def test_a_bank_of_filters_runs_each_row_as_lfilter():
    """Rows with their own coefficients (a batch of admittances) are independent filters, each
    scipy's lfilter to the last bit (the same recursion, in the same order)."""
    rng = np.random.default_rng(4)
    u = rng.standard_normal((300, 3))
    coeffs = [admittance_digital(m, b, 500.0) for m, b in ((20.0, 900.0), (50.0, 780.0), (1, 5))]
    f = DiscreteFilter(np.array([c[0] for c in coeffs]), np.array([c[1] for c in coeffs]))
    y = np.array([f.step(row).copy() for row in u])
    for i, (bb, aa) in enumerate(coeffs):
        np.testing.assert_array_equal(y[:, i], signal.lfilter(bb / aa[0], aa / aa[0], u[:, i]))


@pytest.mark.parametrize("design", ["butterworth", "admittance"])
def test_a_one_row_filter_is_a_row_of_a_batch_bit_for_bit(design):
    """A one-row filter is a row of a batch (one kernel over the rows): equal to the last bit,
    through a reset at a non-zero input and a coefficient change."""
    b, a = butterworth_digital(5.0, 500.0, 2) if design == "butterworth" else (
        admittance_digital(20.0, 900.0, 500.0))  # fmt: skip
    one, two = DiscreteFilter(b, a), DiscreteFilter(b, a, batch=2)
    one.reset(0.7)
    two.reset(np.array([0.7, -3.0]))
    u = np.random.default_rng(5).standard_normal(400)
    y1, y2 = 0.0, np.zeros(2)
    for k, x in enumerate(u):
        if k == 200 and design == "admittance":  # a scheduled switch of Y
            b2, a2 = admittance_digital(1.0, 727.6, 500.0)
            one.set_row(0, b2, a2, u[k - 1], float(y1))
            two.set_row(0, b2, a2, u[k - 1], float(y2[0]))
        y1 = one.step(np.array([x]))[0]
        y2 = two.step(np.array([x, -x])).copy()
        assert y1 == y2[0], k


def test_discrete_filter_reset_is_steady_state():
    f = DiscreteFilter(*butterworth_digital(5.0, 500.0, 2))
    f.reset(3.0)
    assert [f.step(np.array([3.0]))[0] for _ in range(5)] == pytest.approx([3.0] * 5, abs=1e-12)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: butterworth_digital(300.0, 500.0), r"fc_hz = 300\.0 must lie in \(0, fs/2\)"),
        (lambda: butterworth_digital(0.0, 500.0), r"fc_hz = 0\.0"),
        (lambda: butterworth_digital(5.0, 500.0, 0), r"order must be >= 1"),
        (lambda: admittance_digital(0.0, 900.0, 500.0), r"m and b must be positive"),
        (lambda: admittance_digital(20.0, 900.0, 500.0, "rk4"), r"'rk4' is not one of"),
        (lambda: DiscreteFilter([1.0], [0.0]), r"a\[0\] != 0"),
    ],
)
def test_filter_bad_input(call, match):
    with pytest.raises(FilterError, match=match):
        call()


SPEC = ControllerSpec()  # the paper's 500 Hz, 5 Hz 2nd-order H, backward Euler


def test_backward_euler_admittance_recursion():
    """m (v_k - v_{k-1})/T + b v_k = F_k exactly; x_ref integrates v_ref."""
    pair = AdmittancePair(m=20.0, b=900.0)
    Y = DiscreteFilter(*admittance_digital(pair.m, pair.b, SPEC.admittance_rate_hz))
    T = SPEC.dt_s
    v = 0.0
    for k in range(50):
        F = 10.0 + k
        v_next = (pair.m * v + T * F) / (pair.m + pair.b * T)
        assert Y.step(np.array([F]))[0] == pytest.approx(v_next, rel=1e-12)
        v = v_next


def test_admittance_step_response_reaches_F_over_b():
    """Steady state v_ref = F/b, time constant m/b (paper eq. 2)."""
    adm = AdmittanceController([AdmittancePair(m=20.0, b=900.0)], SPEC)
    adm.reset(0.5)
    n = round(2.0 * SPEC.admittance_rate_hz)
    v = []
    for _ in range(n):
        adm.step(np.array([90.0]))
        v.append(adm.v_ref[0])
    v = np.array(v)
    assert v[-1] == pytest.approx(0.1, rel=1e-9)
    # 63 % of the final value after about m/b plus the filter's delay (~0.045 s at 5 Hz).
    t63 = np.argmax(v >= 0.0632) / SPEC.admittance_rate_hz
    assert 20.0 / 900.0 < t63 < 20.0 / 900.0 + 0.08
    assert adm.x_ref[0] == pytest.approx(0.5 + np.sum(v) * SPEC.dt_s, rel=1e-12)


def test_a_batch_of_admittances_equals_one_at_a_time():
    pairs = [AdmittancePair(20.0, 900.0), AdmittancePair(50.0, 600.0)]
    both = AdmittanceController(pairs, SPEC)
    one = [AdmittanceController([p], SPEC) for p in pairs]
    for c in (both, *one):
        c.reset(0.0)
    F = np.linspace(-5, 40, 200)
    for f in F:
        both.step(np.array([f, 2 * f]))
        one[0].step(np.array([f]))
        one[1].step(np.array([2 * f]))
        np.testing.assert_array_equal(both.x_ref, [one[0].x_ref[0], one[1].x_ref[0]])


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: AdmittancePair(m=0.0), r"AdmittancePair.m = 0.0 is outside the allowed range"),
        (lambda: AdmittancePair(b=float("nan")), r"AdmittancePair.b = nan is outside"),
        (lambda: ControllerSpec(admittance_rate_hz=250.0, filter_cutoff_hz=150.0), r"below half"),
        (lambda: ControllerSpec(admittance_method="zoh"), r"'zoh' is not one of"),
        (lambda: ControllerSpec(admittance_rate_hz=300.0), r"must divide the 1000 Hz JPC rate"),
    ],
)
def test_admittance_and_controller_reject(make, match):
    with pytest.raises(ConfigError, match=match):
        make()


def test_a_filter_step_into_a_given_output_equals_the_default():
    """step(u, out=...) writes the same numbers the internal buffer gets (the admittance writes
    H and Y straight into its outputs)."""
    rng = np.random.default_rng(5)
    b, a = butterworth_digital(5.0, 500.0, 2)
    f1, f2 = DiscreteFilter(b, a, batch=3), DiscreteFilter(b, a, batch=3)
    out = np.zeros(3)
    for u in rng.standard_normal((50, 3)):
        y = f1.step(u)
        assert f2.step(u, out=out) is out
        np.testing.assert_array_equal(out, y)
    np.testing.assert_array_equal(f1.z, f2.z)
    assert f1.z.shape == (3, 2)


@pytest.mark.parametrize("n_u, n_out", [(1, 3), (2, 3), (4, 3), (3, 1), (3, 2)])
def test_a_filter_step_of_the_wrong_length_is_rejected(n_u, n_out):
    """u and out must be (B,): the kernel indexes them without bounds checks (a short u was read
    past its end, a short out written past it; numpy's arrays raised or broadcast)."""
    b, a = butterworth_digital(5.0, 500.0, 2)
    f = DiscreteFilter(b, a, batch=3)
    with pytest.raises(FilterError, match=r"\(3,\)"):
        f.step(np.ones(n_u), out=np.zeros(n_out))


def test_set_pair_switches_bumplessly():
    """A switch keeps the history: the first sample after it is the new backward-Euler law on the
    old v and the new force, (F T + m' v_prev)/(m' + b' T); the same pair changes nothing."""
    from cobot_drill.control.admittance import AdmittanceController, AdmittancePair
    from cobot_drill.control.spec import load_controller_spec
    from cobot_drill.errors import InputError

    spec = load_controller_spec()
    F = np.random.default_rng(0).standard_normal(300) * 10.0
    a = AdmittanceController([AdmittancePair(20.0, 900.0)], spec)
    b = AdmittanceController([AdmittancePair(20.0, 900.0)], spec)
    c = AdmittanceController([AdmittancePair(20.0, 900.0)], spec)
    for ctrl in (a, b, c):
        ctrl.reset(0.0)
    T = spec.dt_s
    for k in range(300):
        if k == 150:
            b.set_pair(0, AdmittancePair(20.0, 900.0))
            c.set_pair(0, AdmittancePair(5.0, 500.0))
            v_prev = float(c.v_ref[0])
        xa, xb = a.step(F[k : k + 1])[0], b.step(F[k : k + 1])[0]
        c.step(F[k : k + 1])
        assert xa == xb
        if k == 150:
            f = float(c.F_filt[0])
            assert c.v_ref[0] == pytest.approx((f * T + 5.0 * v_prev) / (5.0 + 500.0 * T),
                                               rel=1e-12)  # fmt: skip
    assert c.pairs[0] == AdmittancePair(5.0, 500.0)
    for i in (-1, 1, 0.0, True):  # one loop: only loop 0 (no wrap-around from the end)
        with pytest.raises(InputError, match=r"set_pair: loop .* is not one of 0\.\.0"):
            c.set_pair(i, AdmittancePair(5.0, 500.0))
