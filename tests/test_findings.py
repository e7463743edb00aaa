"""The robustness of the paper's findings: effect sizes against scipy's Welch test, statuses and
verdicts on synthetic trials, the variants file, and the runner's plumbing (short trials)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy import stats

from cobot_drill import ConfigError
from cobot_drill.experiments.metrics import TrialMetrics
from cobot_drill.experiments.trial import load_trial_config
from cobot_drill.experiments.variants import OperatorVariant, load_variants
from cobot_drill.report.findings import (
    FINDINGS,
    SETS,
    RobustnessRun,
    RobustnessStudy,
    contrast,
    format_table,
    robustness_table,
    run_robustness,
    status,
)
from cobot_drill.world.human import load_human
from cobot_drill.world.workpiece import load_material
from conftest import HANG_GUARD_S

_BASE = TrialMetrics(
    rep=0, hole=0, completed=True, safety_stop=None, stop_time_s=None, depth_mm=5.0,
    depth_error_mm=0.2, A_V=0.002, A_V_rms=0.002, A_V_broadband=0.003, depth_overshoot_mm=-0.2,
    contact_losses=0, E_h_drive=4.0, E_h_pen=1.0, mean_F_h_drive=20.0, mean_v_drive=0.02,
    peak_F_int=60.0, duration_s=14.0, duration_drive_s=4.0, duration_pen_s=8.0,
    duration_withdraw_s=1.5,
)  # fmt: skip


def test_contrast_is_welchs_interval_and_hedges_g():
    rng = np.random.default_rng(0)
    a, b = rng.normal(1.0, 0.5, 12), rng.normal(0.4, 0.2, 12)
    c = contrast("III", "II", a, b)
    ref = stats.ttest_ind(a, b, equal_var=False).confidence_interval(0.95)
    assert c.diff == pytest.approx(a.mean() - b.mean())
    assert (c.ci_low, c.ci_high) == pytest.approx((ref.low, ref.high), rel=1e-9)
    sp = np.sqrt((11 * a.var(ddof=1) + 11 * b.var(ddof=1)) / 22)
    assert c.hedges_g == pytest.approx((1 - 3 / (4 * 24 - 9)) * c.diff / sp)
    assert c.relative == pytest.approx(c.diff / b.mean())
    same = contrast("I", "II", np.ones(4), np.ones(4))
    assert (same.diff, same.ci_low, same.ci_high, same.hedges_g) == (0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="two trials"):
        contrast("I", "II", np.ones(1), np.ones(3))


def test_status_needs_every_contrast_clear_of_zero():
    up = contrast("a", "b", np.array([2.0, 2.1, 1.9]), np.array([1.0, 1.1, 0.9]))
    down = contrast("a", "b", np.array([1.0, 1.1, 0.9]), np.array([2.0, 2.1, 1.9]))
    vague = contrast("a", "b", np.array([1.0, 2.0, 0.5]), np.array([1.0, 1.5, 1.2]))
    assert status([up]) == "holds" and status([up, up]) == "holds"
    assert status([up, vague]) == "inconclusive"
    assert status([up, down]) == "contradicted" and status([down]) == "contradicted"


def _metrics(set_name: str, variant: str, k: int) -> TrialMetrics:
    """Synthetic trials: driving follows b (the paper's direction); A_V is larger for III in
    'a' only; ε is the same everywhere (with a little spread)."""
    b = 1500.0 if set_name == "I" else 900.0
    av = {"a": {"I": 1.0, "II": 1.0, "III": 2.0}, "b": {"I": 1.0, "II": 2.0, "III": 1.0}}
    return dataclasses.replace(
        _BASE,
        rep=k,
        mean_F_h_drive=0.03 * b + 0.1 * k,
        E_h_drive=0.004 * b + 0.01 * k,
        mean_v_drive=30.0 / b + 1e-4 * k,
        A_V=1e-3 * (av[variant][set_name] + 0.05 * k),
        depth_error_mm=0.2 + 0.01 * ((k * 7 + len(set_name)) % 5),
        completed=not (variant == "b" and set_name == "III" and k == 0),
    )


def test_verdicts_over_variants():
    variants = (OperatorVariant("a", "first"), OperatorVariant("b", "second"))
    metrics = {
        (v.name, s): tuple(_metrics(s, v.name, k) for k in range(6)) for v in variants for s in SETS
    }
    run = RobustnessRun(variants, (0, 1), 3, metrics, 1.0, "local")
    rows, verdicts = robustness_table(run)
    by = {v.finding: v for v in verdicts}
    assert [f.key for f in FINDINGS] == list(by)
    for key in ("F_h_drive", "E_h_drive", "v_drive"):
        assert by[key].verdict == "holds in all" and by[key].n_holds == 2
    assert by["A_V"].verdict == "holds in some (1 of 2)" and by["A_V"].contradicted_in == ("b",)
    assert by["epsilon"].verdict == "holds in none"
    (row,) = [r for r in rows if r.finding == "A_V" and r.variant == "b"]
    assert row.incomplete_trials == 1
    assert row.contrasts[0].diff == pytest.approx(-1.0)  # mm/s: the metric's display scale
    table = format_table(rows)
    assert "| A_V | b | contradicted | III−II: -1 [" in table


def test_variants_file_and_its_errors(tmp_path):
    human, trial = load_human(), load_trial_config()
    variants = load_variants()
    names = [v.name for v in variants]
    assert names[0] == "default" and len(names) >= 5
    assert {"pecking", "push_25N", "delay_300ms", "drive_1500ms"} <= set(names)
    pecking = variants[names.index("pecking")]
    h, t = pecking.apply(human, trial)
    assert h.penetration == "pecking" and t.display_depth == "tip_travel"
    assert h.push_force_N == human.push_force_N  # everything else stays the default
    bad = tmp_path / "v.toml"
    for text, match in (
        (
            "[x]\ndescription = 'd'\nhuman = { push = 1.0 }\n",
            r"unknown key 'push'; valid: .*push_force_N",
        ),
        ("[x]\ndescription = 'd'\nhuman = { push_force_N = 'a' }\n", r"must be of type float"),
        ("[x]\ndescription = 'd'\nhuman = { push_force_N = 900.0 }\n", r"outside the allowed"),
        ("[x]\ndescription = 'd'\ntrial = { display_depth = 'x' }\n", r"is not one of"),
        ("[x]\ndescription = 'd'\ncolour = 1\n", r"unknown key 'colour'"),
        ("[x]\nsource = 's'\n", r"needs a description"),
    ):
        bad.write_text(text)
        with pytest.raises(ConfigError, match=match):
            load_variants(str(bad))
    bad.write_text("[x]\ndescription = 'd'\nhuman = { push_force_N = 30 }\n")
    (v,) = load_variants(str(bad))
    assert v.apply(human, trial)[0].push_force_N == 30.0  # an integer is a float here


def test_the_runner_maps_every_variant_set_and_seed(robot):
    """Short trials (0.4 s: still driving) through the local runner: one entry per variant and
    set, the trials of all seeds together, in order."""
    trial = dataclasses.replace(load_trial_config(), max_duration_s=0.4)
    variants = load_variants()[:2]
    seen = []
    study = RobustnessStudy(variants, load_human(), trial, load_material(), seeds=(0, 1), reps=2)
    run = run_robustness(study, progress=lambda i, n: seen.append((i, n)))
    assert seen[-1] == (12, 12)
    assert set(run.metrics) == {(v.name, s) for v in variants for s in SETS}
    for ms in run.metrics.values():
        assert [m.rep for m in ms] == [0, 1, 0, 1] and not any(m.completed for m in ms)


def test_damping_ratio_and_the_sweep():
    from cobot_drill.report.mechanism import SWEEP_MASSES, damping_ratio, default_pairs

    # s = -ζω ± jω√(1-ζ²) for ζ = 0.2, ω = 2π·3 rad/s
    w, z = 2 * np.pi * 3.0, 0.2
    assert damping_ratio(-z * w, w * np.sqrt(1 - z**2) / (2 * np.pi)) == pytest.approx(z)
    pairs = default_pairs()
    assert [(m, b) for _, m, b in pairs] == [(m, 900.0) for m in SWEEP_MASSES] + [(20.0, 1500.0)]
    labels = [label for label, _, _ in pairs]
    assert "II (m=20)" in labels and "III (m=50)" in labels and labels[-1].startswith("I (")


def test_the_mechanism_check_runs_trials_and_the_analysis(robot):
    """Short trials (no penetration: A_V = 0) for three pairs: the plumbing, the dominant poles of
    the analysis of the robot as simulated (ζ falls as m rises at b = 900)."""
    from cobot_drill.report.mechanism import run_mechanism

    trial = dataclasses.replace(load_trial_config(), max_duration_s=0.4)
    pairs = (("a", 10.0, 900.0), ("b", 35.0, 900.0), ("c", 65.0, 900.0))
    res = run_mechanism(load_human(), trial, load_material(), pairs, seed=0, reps=2, robot="iiwa7")
    z = [p.zeta for p in res.points]
    assert z[0] > z[1] > z[2] > 0.0
    assert all(p.A_V == (0.0, 0.0) and 1.5 < p.f_hz < 4.0 for p in res.points)
    assert res.k_eq == pytest.approx(17000.0)
    assert (res.rho, res.p_value) == (0.0, 1.0)  # constant A_V: no rank association


def test_the_script_rejects_bad_input_before_any_work(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).parents[1] / "scripts" / "findings_robustness.py"
    out = tmp_path / "out"
    r = subprocess.run(
        [sys.executable, str(script), "--only", "nosuch", "--out", str(out)],
        capture_output=True, text=True, timeout=HANG_GUARD_S,
    )  # fmt: skip
    assert r.returncode == 2
    assert r.stderr.splitlines()[0].startswith("findings_robustness.py: error: unknown variant")
    assert "valid: default, push_25N" in r.stderr
    assert not out.exists()


def test_the_controller_file_reaches_every_trial_of_the_runner(monkeypatch):
    """A 250 Hz controller (the issue-26 study): every task carries it and hands it to the
    trials it runs."""
    from cobot_drill.control.spec import load_controller_spec
    from cobot_drill.report import findings

    spec = dataclasses.replace(load_controller_spec(), admittance_rate_hz=250.0)
    study = findings.RobustnessStudy(load_variants()[:1], load_human(), load_trial_config(),
                                     load_material(), (0,), 1, controller=spec)  # fmt: skip
    tasks = study.tasks()
    assert len(tasks) == 3 and all(t.controller == spec for t in tasks)
    seen = []

    class _Result:
        metrics = ()

    def spy(*args, controller=None, **kw):
        seen.append(controller)
        return [_Result() for _ in args[1]]

    monkeypatch.setattr(findings, "run_sets", spy)
    assert findings.run_set_batch(tuple(tasks), 1) == [(), (), ()]
    assert seen == [spec]
