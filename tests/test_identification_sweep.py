"""Sine-sweep identification of the simulated arm: fidelity against the paper, bad input, flags."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from cobot_drill import THETA_NOM
from cobot_drill.control.jpc import load_joint_dynamics
from cobot_drill.errors import ConfigError
from cobot_drill.identification import (
    IdentificationError,
    SweepConfig,
    identify,
    plan_experiments,
    run_sweep,
    tf21_response,
)
from conftest import PAPER_T

DENSE = np.geomspace(0.01, 20.0, 300)
DB_TOL, DEG_TOL = 0.5, 3.0


def _dev(H: np.ndarray, H_ref: np.ndarray) -> tuple[float, float]:
    r = H / H_ref
    return float(np.max(np.abs(20 * np.log10(np.abs(r))))), float(
        np.max(np.abs(np.degrees(np.angle(r))))
    )


@pytest.fixture(scope="module")
def dyn():
    return load_joint_dynamics()


def _check_against(ident, targets):
    for j, p in targets.items():
        frf = ident.sweep.frf[j]
        assert not frf.flagged.any()
        db, deg = _dev(frf.H, tf21_response(np.array(p), frf.freqs_hz))
        assert db <= DB_TOL and deg <= DEG_TOL, (j, db, deg)  # measured points
        db, deg = _dev(ident.fits[j].freqresp(DENSE), tf21_response(np.array(p), DENSE))
        assert db <= DB_TOL and deg <= DEG_TOL, (j, db, deg)  # identified T_i, 0.01-20 Hz


def test_fast_identification_matches_the_paper(robot, dyn):
    """CI variant: 8 stepped sines 0.5-20 Hz per joint (the slow test does the full sweep)."""
    cfg = SweepConfig(fmin=0.5, fmax=20.0, nfreq=8, multisine_below_hz=0.0, workers=1)
    ident = identify(robot, dyn, cfg)
    _check_against(ident, PAPER_T)
    assert ident.G.phase_margin_deg() == pytest.approx(136.0, abs=2.0)
    assert set(ident.G.k) == {2, 4, 6}
    assert ident.k_unmodelled < 1e-9


def test_fast_multisine_band_matches_the_paper(robot, dyn):
    cfg = SweepConfig(joints=(2,), fmin=0.1, fmax=20.0, nfreq=10, multisine_below_hz=1.0, workers=1)
    ident = identify(robot, dyn, cfg)
    f = ident.sweep.frf[2].freqs_hz
    assert (f < 1.0).sum() >= 4  # the multisine lines were measured
    _check_against(ident, {2: PAPER_T[2]})


def test_halved_bandwidth_is_measured_not_echoed(robot, dyn, tmp_path):
    """A TOML with T4 at half bandwidth is what the identification finds."""
    half = dyn.tf(4).scaled_bandwidth(0.5)
    src = (robot.scene_path.parents[1] / "scenarios" / "joint_dynamics.toml").read_text()
    new = f"[j4]\nb1 = {half.b1}\nb0 = {half.b0}\na1 = {half.a1}\na0 = {half.a0}\n\n"
    path = tmp_path / "half.toml"
    path.write_text(re.sub(r"(?ms)^\[j4\].*?(?=^\[|\Z)", new, src))  # the [j4] table replaced
    dyn_half = load_joint_dynamics(path)
    t4, t2 = dyn_half.tf(4), dyn_half.tf(2)
    assert (t4.b1, t4.b0, t4.a1, t4.a0) == (half.b1, half.b0, half.a1, half.a0)
    assert (t2.num, t2.den) == (dyn.tf(2).num, dyn.tf(2).den)  # the other joints as they were
    cfg = SweepConfig(joints=(4,), fmin=0.25, fmax=20.0, nfreq=8, multisine_below_hz=0.0, workers=1)
    ident = identify(robot, dyn_half, cfg)
    target = (half.b1, half.b0, half.a1, half.a0)
    _check_against(ident, {4: target})
    np.testing.assert_allclose(ident.fits[4].params, target, rtol=0.03)
    db, _ = _dev(ident.fits[4].freqresp(DENSE), tf21_response(np.array(PAPER_T[4]), DENSE))
    assert db > 3.0  # clearly not the paper's T4


@pytest.mark.slow
def test_full_default_sweep_matches_the_paper(robot, dyn):
    ident = identify(robot, dyn, SweepConfig())
    assert all(len(f.freqs_hz) >= 25 for f in ident.sweep.frf.values())
    _check_against(ident, PAPER_T)
    assert ident.G.phase_margin_deg() == pytest.approx(136.0, abs=2.0)


def test_plan_settles_and_uses_whole_periods(robot, dyn):
    cfg = SweepConfig(ramp_periods=2)
    exps = plan_experiments(cfg, THETA_NOM, dyn, robot.q_lower, robot.q_upper)
    n_freq = {j: sum(len(e.lines) for e in exps if e.joint == j) for j in cfg.joints}
    assert all(n >= 25 for n in n_freq.values())
    for e in exps:
        assert e.settle_samples % e.period_samples == 0
        assert e.settle_samples >= e.period_samples
        tf = dyn.tf(e.joint)
        tau = 1.0 / (tf.a1 / 2) if tf.zeta < 1 else 1.0 / np.min(-np.roots([1, tf.a1, tf.a0]).real)
        assert e.settle_samples / 1000.0 >= 5 * tau - 1e-9
        if e.kind == "multisine":
            assert all(n % 2 == 1 for n in e.lines)
            assert len(set(e.lines)) == len(e.lines)
            t = (e.ramp_samples + np.arange(e.period_samples)) / 1000.0
            assert np.max(np.abs(e.excitation(t))) == pytest.approx(cfg.amplitude_rad, rel=1e-9)
            assert e.excitation(np.array([0.0, 0.001]))[0] == 0.0  # faded in: no jump
            assert e.ramp_samples > 0
        else:  # a stepped sine starts from rest: no velocity step, the fade-in not measured
            u = e.excitation(np.arange(3) / 1000.0)
            peak_step = e.amps[0] * 2 * np.pi * e.f0 / 1000.0
            assert abs(u[0]) < 1e-15 and abs(u[1] - u[0]) < 1e-3 * peak_step
            assert e.ramp_samples == cfg.ramp_periods * e.period_samples
            assert e.measure_start == e.ramp_samples + e.settle_samples


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"fmin": 0.0}, r"fmin = 0.0 Hz is outside \(0, 500\) Hz"),
        ({"fmin": -1.0}, r"fmin = -1.0 Hz is outside"),
        ({"fmax": 500.0}, r"fmax = 500.0 Hz is outside"),
        ({"fmax": 800.0}, r"fmax = 800.0 Hz is outside"),
        ({"fmin": 5.0, "fmax": 2.0}, "must be below"),
        ({"amplitude_deg": 0.0}, "positive number of degrees"),
        ({"amplitude_deg": -0.5}, "positive number of degrees"),
        ({"amplitude_deg": 120.0}, r"120.0 must be a positive number of degrees within \(0, 90\]"),
        ({"joints": (0, 2)}, r"unknown joint\(s\) \[0\]; valid joints: 1..7"),
        ({"joints": (2, 8)}, r"unknown joint\(s\) \[8\]"),
        ({"joints": ()}, "unknown joint"),
        ({"joints": (2, 2)}, "repeat"),
        ({"nfreq": 2}, "nfreq"),
        ({"periods": 1}, "periods ≥ 2"),
        ({"multisine_periods": 1}, "multisine_periods ≥ 2, .* got 3, 1, 1, 5.0"),
    ],
)
def test_bad_sweep_settings_raise(kw, match):
    with pytest.raises(IdentificationError, match=match):
        SweepConfig(**kw)


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"settle_periods": 0}, "settle_periods ≥ 1"),
        ({"settle_time_constants": 4.0}, "settle_time_constants ≥ 5"),
        ({"nfreq": 401}, r"nfreq = 401 must be an integer in \[4, 400\]"),
    ],
)
def test_bad_settle_settings_raise_identification_error(kw, match):
    with pytest.raises(IdentificationError, match=match):
        SweepConfig(**kw)


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"workers": 100}, r"SweepConfig.workers = 100.0 is outside the allowed range \[0, 64\]"),
        ({"periods": 51}, r"SweepConfig.periods = 51.0 is outside the allowed range \[2, 50\]"),
        ({"torque_fraction": 2.0}, r"SweepConfig.torque_fraction = 2.0 is outside"),
        ({"ramp_periods": -1}, r"SweepConfig.ramp_periods = -1.0 is outside"),
    ],
)
def test_other_sweep_ranges_raise_config_error(kw, match):
    """The ranges of the fields' params: ConfigError (not IdentificationError), as from TOML."""
    with pytest.raises(ConfigError, match=match) as info:
        SweepConfig(**kw)
    assert not isinstance(info.value, IdentificationError)


def test_amplitude_leaving_joint_limits_raises_before_running(robot, dyn):
    q0 = THETA_NOM.copy()
    q0[1] = robot.q_upper[1] - np.deg2rad(0.3)
    with pytest.raises(IdentificationError, match="leaves joint 2's limits"):
        run_sweep(SweepConfig(), dyn, q0, q_lower=robot.q_lower, q_upper=robot.q_upper,
                  robot_name=robot.name)  # fmt: skip


def test_saturation_and_distortion_are_flagged(robot, dyn):
    cfg = SweepConfig(
        joints=(6,),
        amplitude_deg=15.0,
        fmin=10.0,
        fmax=20.0,
        nfreq=4,
        multisine_below_hz=0.0,
        workers=1,
        torque_fraction=0.0,  # the amplitude is not lowered: the points saturate
    )
    frf = run_sweep(cfg, dyn, q_lower=robot.q_lower, q_upper=robot.q_upper,
                    robot_name=robot.name).frf[6]  # fmt: skip
    assert frf.saturated[-1] and frf.flagged[-1]
    assert "torque saturation" in frf.flag_reasons(cfg.distortion_limit)[-1]
    cfg = SweepConfig(
        joints=(6,),
        fmin=2.0,
        fmax=20.0,
        nfreq=4,
        multisine_below_hz=0.0,
        workers=1,
        distortion_limit=1e-12,
    )
    frf = run_sweep(cfg, dyn, q_lower=robot.q_lower, q_upper=robot.q_upper,
                    robot_name=robot.name).frf[6]  # fmt: skip
    assert frf.flagged.all() and not frf.saturated.any()
    assert "harmonic distortion" in frf.flag_reasons(cfg.distortion_limit)[0]


def test_the_stepped_sines_fade_in_on_elastic_joints_only(robot, dyn):
    """ramp_periods = None: 2 periods on elastic joints (their acceleration feed-forward turns a
    velocity step into a torque impulse), none on ideal joints (the default arm's sweep as
    before the fade-in existed); a number given is used on both."""
    from cobot_drill import load_robot
    from cobot_drill.identification.sweep import ELASTIC_RAMP_PERIODS, torque_budget

    cfg = SweepConfig(joints=(2,), fmin=1.0, fmax=20.0, nfreq=4, multisine_below_hz=0.0)
    physical = load_robot("iiwa7_physical")
    q0 = physical.q_nom
    cases = [(robot, torque_budget(robot, THETA_NOM), 0),
             (physical, torque_budget(physical, q0), ELASTIC_RAMP_PERIODS)]  # fmt: skip
    for arm, budget, ramp in cases:
        for given, want in ((None, ramp), (3, 3)):
            c = dataclasses.replace(cfg, ramp_periods=given)
            exps = plan_experiments(c, q0, dyn, arm.q_lower, arm.q_upper, budget)
            assert [e.ramp_samples for e in exps] == [want * e.period_samples for e in exps]


def test_amplitude_is_lowered_within_the_torque_headroom(robot, dyn):
    """With the iiwa 7's 176 N*m at J2 (62 of them holding theta_nom against gravity) a 0.5 deg
    sine at 20 Hz would need about 115 N*m more; the plan lowers it to half the headroom."""
    from cobot_drill.identification.sweep import plan_experiments, torque_budget

    budget = torque_budget(robot, THETA_NOM)
    assert budget.tau_max[1] == 176.0 and 55.0 < abs(budget.gravity[1]) < 70.0
    cfg = SweepConfig(joints=(2,), fmin=1.0, fmax=20.0, nfreq=6, multisine_below_hz=0.0)
    exps = plan_experiments(cfg, THETA_NOM, dyn, robot.q_lower, robot.q_upper, budget)
    amps = {round(e.f0, 2): e.amps[0] for e in exps}
    assert amps[1.0] == pytest.approx(cfg.amplitude_rad)
    f20 = max(amps)
    w = 2 * np.pi * f20
    need = budget.inertia[1] * w * w * abs(complex(dyn.tf(2).freqresp(f20))) * amps[f20]
    assert need == pytest.approx(0.5 * (176.0 - abs(budget.gravity[1])), rel=1e-9)
    assert amps[f20] < cfg.amplitude_rad


def test_sweep_runs_the_robot_it_is_given_in_worker_processes_too():
    """A robot built in code under a name no file has (iiwa7_physical, its joints half as stiff):
    the sweep runs that model, not a reload by name, in this process and in workers alike."""
    from cobot_drill.identification.sensitivity import stiffness_variant
    from cobot_drill.model.robots import build_robot, load_named_robot, load_robot_spec

    spec = stiffness_variant(load_robot_spec("iiwa7_physical"), 0.5)
    robot = build_robot(dataclasses.replace(spec, name="iiwa7_physical_soft"))
    dyn = load_joint_dynamics(robot.joint_dynamics, robot.n_joints)
    cfg = SweepConfig(joints=(2,), fmin=2.0, fmax=20.0, nfreq=4, multisine_below_hz=0.0, workers=1)
    H = identify(robot, dyn, cfg).sweep.frf[2].H
    two = dataclasses.replace(cfg, workers=2)
    swept = run_sweep(two, dyn, robot.q_nom, robot_name=robot.name, robot=robot)
    np.testing.assert_array_equal(swept.frf[2].H, H)
    H_named = identify(load_named_robot("iiwa7_physical"), dyn, cfg).sweep.frf[2].H
    assert np.max(np.abs(H / H_named - 1.0)) > 1e-2  # the softer joints' own response
