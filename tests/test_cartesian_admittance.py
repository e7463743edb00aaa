"""The Cartesian admittance V_ref = (M s + B)⁻¹ F_int: one controller for the one-axis drilling task
(x admittance-controlled, y and z held) and every other task frame, read from controller.toml."""

from __future__ import annotations

import numpy as np
import pytest

from cobot_drill.control.admittance import (
    AdmittanceController,
    AdmittancePair,
    CartesianPair,
    free_modes,
)
from cobot_drill.control.filters import DiscreteFilter, butterworth_digital
from cobot_drill.control.spec import ControllerSpec, load_controller_spec
from cobot_drill.errors import ConfigError, InputError

SPEC = ControllerSpec()
FREE3 = ControllerSpec(axis_modes=("admittance", "admittance", "admittance"))
M_FULL = ((20.0, 3.0, -1.0), (3.0, 15.0, 2.0), (-1.0, 2.0, 30.0))
B_FULL = ((600.0, 50.0, 0.0), (50.0, 400.0, -30.0), (0.0, -30.0, 900.0))


def _forces(n: int, rows: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).normal(0.0, 10.0, (n, rows))


def test_the_drilling_task_is_the_default_frame():
    """x admittance-controlled, y and z held, in the base frame: the scalar signals along x."""
    spec = load_controller_spec()
    assert spec.free_axes == (0,) and spec.base_axis == 0
    assert spec == SPEC == SPEC.along((1.0, 0.0, 0.0))
    np.testing.assert_array_equal(spec.directions, [[1.0, 0.0, 0.0]])


@pytest.mark.parametrize("u", [(0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (1.0, 1.0, 1.0), (1.0, 0.0, 1.0)])
def test_along_a_direction_holds_the_orthogonal_plane(u):
    spec = SPEC.along(u)
    R = np.array(spec.task_axes)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(R[0], np.array(u) / np.linalg.norm(u), rtol=0, atol=1e-15)
    assert spec.axis_modes == ("admittance", "held", "held")
    assert (spec.base_axis is None) == (np.count_nonzero(u) > 1)


def test_diagonal_pairs_are_the_one_axis_admittance_per_axis_bit_for_bit():
    """M, B diagonal: each free axis is the paper's Y = 1/(m s + b) with its own (m_i, b_i)."""
    F = _forces(400, 3)
    cart = AdmittanceController([CartesianPair.diagonal((20.0, 5.0, 8.0), (600, 30, 50))], FREE3)
    axes = [AdmittanceController([AdmittancePair(m, b)], SPEC)
            for m, b in ((20.0, 600.0), (5.0, 30.0), (8.0, 50.0))]  # fmt: skip
    for c in (cart, *axes):
        c.reset(0.0)
    for f in F:
        x = cart.step(f)
        for i, a in enumerate(axes):
            assert a.step(f[i : i + 1])[0] == x[i]


def test_a_full_M_and_B_are_the_backward_euler_of_M_dv_plus_B_v_equals_F():
    """Modal form (Wᵀ M W = I) against (M + B T) v_k = M v_{k-1} + T F_k on H's output."""
    F = _forces(600, 3, seed=1)
    ctrl = AdmittanceController([CartesianPair(M_FULL, B_FULL)], FREE3)
    ctrl.reset(0.0)
    hb, ha = butterworth_digital(SPEC.filter_cutoff_hz, SPEC.admittance_rate_hz, 2)
    H = DiscreteFilter(hb, ha, batch=3)
    M, B, T = np.array(M_FULL), np.array(B_FULL), SPEC.dt_s
    A = np.linalg.inv(M + B * T)
    v, x = np.zeros(3), np.zeros(3)
    for f in F:
        v = A @ (M @ v + T * H.step(f).copy())
        x = x + T * v
        got = ctrl.step(f)
        np.testing.assert_allclose(ctrl.v_ref, v, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(got, x, rtol=1e-9, atol=1e-12)


def test_free_modes_diagonalise_the_pair():
    W, m, b = free_modes(np.array(M_FULL), np.array(B_FULL))
    np.testing.assert_allclose(W.T @ np.array(M_FULL) @ W, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(W.T @ np.array(B_FULL) @ W, np.diag(b), atol=1e-9)
    np.testing.assert_array_equal(m, 1.0)


def test_held_axes_take_no_rows_and_batches_are_loop_major():
    two = ControllerSpec(axis_modes=("admittance", "held", "admittance"))
    pairs = [AdmittancePair(20.0, 600.0), CartesianPair(M_FULL, B_FULL)]
    ctrl = AdmittanceController(pairs, two)
    assert ctrl.r == 2 and ctrl.x_ref.shape == (4,)
    alone = AdmittanceController([pairs[1]], two)
    ctrl.reset(0.0)
    alone.reset(0.0)
    for f in _forces(50, 4, seed=2):
        np.testing.assert_array_equal(ctrl.step(f)[2:], alone.step(f[2:]))


@pytest.mark.parametrize(
    "toml, match",
    [
        ('axis_modes = ["held", "held", "stiff"]', r"axis_modes\[2\] = 'stiff' is not one of"),
        ('axis_modes = ["held", "held", "held"]', r"at least one axis must be 'admittance'"),
        ('axis_modes = ["admittance", "held"]', r"axis_modes must have 3 elements"),
        ("task_axes = [[1.0, 0.1, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]", r"orthonormal rows"),
        ("task_axes = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]", r"task_axes must have 3 elements"),
        ('task_axes = [[1.0, 0.0, "x"], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]', r"must be a number"),
        ("task_frame = 1", r"unknown key 'task_frame'; valid keys: .*task_axes"),
    ],
)
def test_bad_task_frames_name_file_key_and_range(tmp_path, toml, match):
    path = tmp_path / "bad.toml"
    path.write_text(f"[controller]\n{toml}\n")
    with pytest.raises(ConfigError, match=match) as info:
        load_controller_spec(path)
    assert "bad.toml" in str(info.value)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: CartesianPair(M_FULL, ((1.0, 2.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))),
         "symmetric"),
        (lambda: AdmittanceController([CartesianPair.diagonal((20, -1, 1), (1, 1, 1))], FREE3),
         "positive definite"),
        (lambda: SPEC.along((0.0, 0.0, 0.0)), "non-zero 3-vector"),
        (lambda: AdmittanceController([CartesianPair(M_FULL, B_FULL)], FREE3).set_pair(
            0, AdmittancePair(20.0, 600.0)), "diagonal M, B only"),
    ],
)  # fmt: skip
def test_bad_pairs_raise(make, match):
    with pytest.raises((InputError, ConfigError), match=match):
        make()
