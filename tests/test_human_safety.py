"""The scripted operator and the safety layer as discrete-time components."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
from scipy import signal

from cobot_drill import ConfigError
from cobot_drill.control.safety import SafetyLimits, SafetyMonitor, StopReason
from cobot_drill.world.human import (
    Human,
    HumanParams,
    OperatorState,
    Phase,
    ReleaseParams,
    load_human,
    min_jerk,
)


def test_min_jerk_profile():
    T = 2.0
    assert min_jerk(0.0, T) == (0.0, 0.0)
    assert min_jerk(T, T) == (1.0, 0.0)
    s, ds = min_jerk(T / 2, T)
    assert s == pytest.approx(0.5)
    assert ds == pytest.approx(1.875 / T)  # peak rate of the minimum-jerk profile


def test_default_human_within_paper_bounds():
    h = load_human()
    assert 0 <= h.m_h <= 5 and 0 <= h.b_h <= 41 and 0 <= h.k_h <= 401
    assert 0.15 <= h.reaction_delay_s <= 0.2


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (
            "[human]\nm_h = 70.0\n",
            r"\[human\]\.m_h = 70\.0 is outside the allowed range \[0, 50\] kg",
        ),
        ("[human]\nk_h = 2e4\n", r"k_h = 20000\.0 is outside the allowed range \[0, 10000\] N/m"),
        ("[human]\nm_h = -1.0\n", r"m_h = -1\.0 is outside"),
        ("[human]\nmass = 1.0\n", r"unknown key 'mass'"),
        ("[human]\n[release]\nmode = 'sometimes'\n", r"mode = 'sometimes' is not one of"),
        ("[humans]\n", r"unknown table 'humans'"),
    ],
)
def test_human_file_validation(tmp_path, text, match):
    p = tmp_path / "h.toml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=match):
        load_human(str(p))


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[human]\nm_h = 7.0\n", r"m_h = 7 kg > 5 kg"),
        ("[human]\nk_h = 500.0\n", r"k_h = 500 N/m > 401 N/m"),
    ],
)
def test_operator_beyond_the_papers_bounds_is_allowed(tmp_path, text, match):
    """Beyond the paper's bounds but physically possible: loaded without a warning (the bounds
    are the analysis settings'; the scenario's prediction, which knows them, says so)."""
    import warnings

    from cobot_drill.analysis.assess import Scenario
    from cobot_drill.analysis.settings import Bounds

    p = tmp_path / "h.toml"
    p.write_text(text)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        h = load_human(str(p))
    assert any(re.search(match, x) for x in h.beyond_bounds())
    assert h.beyond_bounds(Bounds(m_h_max=10.0, k_h_max=1000.0)) == ()
    sc = Scenario(h.m_h, h.b_h, h.k_h, 16599.0, 0.0)
    assert Bounds().outside(sc.m_h, sc.b_h, sc.k_eq, sc.k_h)  # the prediction's check


def _drive(human: Human, n: int, x: float = 0.0) -> list:
    return [human.step(x, 0.0, 0.0, False, 0.0) for _ in range(n)]


def test_human_is_deterministic_per_seed():
    p = HumanParams()
    runs = []
    for seed in (1, 1, 2):
        h = Human(p, 1e-3, np.random.default_rng(seed))
        h.reset(0.0, 0.1)
        h.prepare_tremor(2000)
        runs.append([o.F_x for o in _drive(h, 2000)])
    assert runs[0] == runs[1]
    assert runs[0] != runs[2]


def test_voluntary_force_reacts_after_the_proprioceptive_delay():
    p = dataclasses.replace(HumanParams(), tremor_std_N=0.0, k_h=0.0, b_h=0.0, variability=0.0)
    h = Human(p, 1e-3, np.random.default_rng(0))
    h.reset(0.0, 0.1)
    h.prepare_tremor(10)
    F = np.array([o.F_x for o in _drive(h, 300)])
    n_delay = round(p.proprioceptive_delay_s / 1e-3)
    # The plan starts at t = 0 but the operator acts on the delayed error: no force before then.
    assert np.all(np.abs(F[: n_delay - 1]) < 1e-9)
    assert F[-1] > 0.1


def test_release_drops_impedance_and_force():
    p = dataclasses.replace(HumanParams(), release=ReleaseParams(mode="time", at=0.1))
    h = Human(p, 1e-3, np.random.default_rng(0))
    h.reset(0.0, 0.1)
    h.prepare_tremor(1000)
    outs = _drive(h, 200, x=-0.01)
    assert not outs[50].released and outs[150].released
    assert outs[150].F_x == 0.0 and outs[150].phase == Phase.RELEASED
    assert h.m_h == h.b_h == h.k_h == 0.0


def _penetrate(mode: str, n: int = 6000, rate: float = 0.002):
    """The operator from contact on (at x = 0, the display's contact view on from the first tick),
    watching a displayed depth that grows at ``rate`` [m/s] while the operator pushes."""
    p = dataclasses.replace(
        HumanParams(), tremor_std_N=0.0, force_cv=0.0, variability=0.0, penetration=mode
    )
    h = Human(p, 1e-3, np.random.default_rng(0))
    h.reset(0.0, 0.0)
    h.prepare_tremor(n)
    outs, depth = [], 0.0
    for _ in range(n):
        outs.append(h.step(0.0, 0.0, depth, True, depth))
        if h.phase is Phase.PENETRATION and h.easing_since is None:
            depth += rate * 1e-3  # the drill advances while the operator pushes
    return p, outs


def test_continuous_operator_pushes_until_the_target_then_withdraws():
    """One penetration: from the contact seen (after the visual delay) the voluntary force rises
    to the thrust and stays until the extrapolated display reaches the target, then the operator
    withdraws at once (no easing off, no second push)."""
    p, outs = _penetrate("continuous")
    phases = [o.phase for o in outs]
    reached = [k for k, o in enumerate(outs) if o.target_reached]
    assert len(reached) == 1
    n_delay = round(p.reaction_delay_s / 1e-3)
    k_pen = phases.index(Phase.PENETRATION)
    assert k_pen == n_delay  # the contact is seen one visual delay late
    # The displayed depth grows from k_pen on; the operator sees it n_delay ticks late and
    # extrapolates by anticipation_s: decision when d(t - delay) + rate * anticipation >= target.
    k_expected = k_pen + n_delay + (p.target_depth_m / 0.002 - p.anticipation_s) / 1e-3
    assert reached[0] == pytest.approx(k_expected, abs=2)
    assert phases[reached[0]] == Phase.WITHDRAWAL
    assert set(phases[k_pen : reached[0]]) == {Phase.PENETRATION}
    assert set(phases[reached[0] :]) <= {Phase.WITHDRAWAL, Phase.DONE}
    # Pushing all the way: the thrust is held until the decision.
    F = np.array([o.F_x for o in outs])
    assert np.all(F[reached[0] - 500 : reached[0]] > 0.95 * p.push_force_N)


def test_pecking_operator_eases_off_at_the_target_and_checks():
    p, outs = _penetrate("pecking")
    reached = [k for k, o in enumerate(outs) if o.target_reached]
    assert len(reached) == 1
    F = np.array([o.F_x for o in outs])
    # Eased off: the voluntary force has relaxed long before the check ease_off_s later.
    assert abs(F[reached[0] - 10]) < 0.05 * p.push_force_N
    assert outs[reached[0] - round(p.ease_off_s / 1e-3) - 50].F_x > 0.95 * p.push_force_N


def test_the_voluntary_force_fluctuates_in_proportion_to_itself():
    """The slow fluctuation of a sustained force has the standard deviation force_cv * F_vol,
    within 0.5-4 Hz (signal-dependent noise)."""
    p = dataclasses.replace(HumanParams(), tremor_std_N=0.0, force_cv=0.03)
    h = Human(p, 1e-3, np.random.default_rng(3))
    h.reset(0.0, 0.1)
    n = 200_000
    h.prepare_tremor(n)
    fl = np.array(h._fluct)
    assert np.std(fl[2000:]) == pytest.approx(0.03, rel=0.05)
    f, P = signal.welch(fl, fs=1000.0, nperseg=8192)
    assert P[(f >= 0.5) & (f <= 4.0)].sum() / P.sum() > 0.7  # a 4th-order band-pass's skirts
    assert P[f >= 10.0].sum() / P.sum() < 0.02
    h.F_vol = 40.0
    assert h._tremor_now() == pytest.approx(40.0 * fl[0])


def test_operators_stepped_together_step_as_each_alone():
    """The kernel over a batch (OperatorState.join, as the Operator block runs B arms) gives each
    operator the numbers it has stepped alone (B = 1): rows of other delay lengths, modes and
    release beside it."""
    base = HumanParams()
    params = [
        base,
        dataclasses.replace(base, penetration="pecking", target_depth_m=0.002),
        dataclasses.replace(base, release=ReleaseParams(mode="time", at=1.5)),
    ]

    def operators() -> list[Human]:
        out = []
        for seed, p in enumerate(params):
            h = Human(p, 1e-3, np.random.default_rng(seed))
            h.reset(0.0, 0.01)
            h.prepare_tremor(3000)
            out.append(h)
        return out

    alone, together = operators(), operators()
    assert len({h.n_delay for h in alone}) == 3  # delay lines of three lengths
    OperatorState.join(together)
    for k in range(4000):
        x = 0.01 * min(1.0, k / 2000)
        depth = max(0.0, (k - 1500) * 4e-6)
        for a, b in zip(alone, together, strict=True):
            assert a.step(x, 5e-3, depth, k > 1500, depth) == b.step(
                x, 5e-3, depth, k > 1500, depth
            )
    assert {h.phase for h in together} == {Phase.WITHDRAWAL, Phase.RELEASED}


TAU_MAX = np.array([176.0, 176.0, 110.0, 110.0, 110.0, 40.0, 40.0])
QD_MAX = np.deg2rad([98.0, 98.0, 100.0, 130.0, 140.0, 180.0, 180.0])
NAMES = tuple(f"j{i}" for i in range(1, 8))


def _monitor(**kw) -> SafetyMonitor:
    lim = dataclasses.replace(SafetyLimits(), **kw)
    return SafetyMonitor(lim, 500.0, TAU_MAX, QD_MAX, NAMES)


def _step(mon: SafetyMonitor, v: float, F: float, tau=None, qd=None):
    """One sample of one loop; the stop reason, or None."""
    tau = np.zeros((1, 7)) if tau is None else np.asarray(tau, dtype=float)[None]
    qd = np.zeros((1, 7)) if qd is None else np.asarray(qd, dtype=float)[None]
    new = mon.step(np.array([v]), np.array([F]), tau, qd)
    return mon.stops[0].reason if new[0] else None


@pytest.mark.parametrize(
    ("sample", "reason"),
    [
        ((0.3, 0.0), StopReason.TCP_SPEED),
        ((0.0, 300.0), StopReason.INTERACTION_FORCE),
        ((float("nan"), 0.0), StopReason.NON_FINITE),
    ],
)
def test_safety_limits(sample, reason):
    assert _step(_monitor(), *sample) == reason


@pytest.mark.parametrize("joint", range(7))
def test_each_joint_torque_beyond_its_limit_stops_at_once(joint):
    """KUKA's controller does not clamp a command beyond a joint's limit silently: it stops the
    arm, naming the joint, the value and the limit."""
    mon = _monitor()
    tau = np.zeros(7)
    tau[joint] = 0.999 * TAU_MAX[joint]
    assert _step(mon, 0.0, 0.0, tau=tau) is None
    tau[joint] = -1.01 * TAU_MAX[joint]
    assert _step(mon, 0.0, 0.0, tau=np.abs(tau)) == StopReason.TORQUE_LIMIT
    detail = mon.stops[0].detail
    assert f"j{joint + 1} commanded torque" in detail and f"limit {TAU_MAX[joint]:.4g}" in detail


@pytest.mark.parametrize("joint", range(7))
def test_each_joint_speed_beyond_its_limit_stops_at_once(joint):
    mon = _monitor()
    qd = np.zeros(7)
    qd[joint] = 1.001 * QD_MAX[joint]
    assert _step(mon, 0.0, 0.0, qd=qd) == StopReason.JOINT_SPEED
    assert f"j{joint + 1} speed" in mon.stops[0].detail


def test_a_loop_stops_once_and_the_others_go_on():
    mon = SafetyMonitor(SafetyLimits(), 500.0, TAU_MAX, QD_MAX, NAMES, batch=3)
    z = np.zeros((3, 7))
    new = mon.step(np.array([0.0, 0.3, 0.0]), np.zeros(3), z, z)
    assert new.tolist() == [False, True, False]
    new = mon.step(np.array([0.3, 0.3, 0.0]), np.zeros(3), z, z)
    assert new.tolist() == [True, False, False]
    assert [s.reason if s else None for s in mon.stops] == [
        StopReason.TCP_SPEED,
        StopReason.TCP_SPEED,
        None,
    ]


def test_with_two_axes_each_axis_and_their_norm_are_watched():
    """No robot (the monitor alone, this file's limits), axes = 2, four loops: a force beyond
    the limit on axis 2 names the axis, a joint's torque no axis, 120 N on both axes (169.7 N
    over them) stops as a norm, the fourth runs on; a stopped loop stops once."""
    mon = SafetyMonitor(SafetyLimits(), 500.0, TAU_MAX, QD_MAX, NAMES, batch=4, axes=2)
    F = np.array([[0.0, 160.0], [0.0, 0.0], [120.0, 120.0], [100.0, 100.0]])
    tau = np.zeros((4, 7))
    tau[1, 3] = 2.0 * TAU_MAX[3]
    new = mon.step(np.zeros((4, 2)), F, tau, np.zeros((4, 7)))
    assert new.tolist() == [True, True, True, False]
    force, torque, norm = mon.stops[:3]
    assert force.reason is StopReason.INTERACTION_FORCE
    assert force.detail == "|F_int| 160.0 N beyond 150 N along task axis 2 of 2"
    assert torque.reason is StopReason.TORQUE_LIMIT and "axis" not in torque.detail
    assert norm.reason is StopReason.INTERACTION_FORCE
    assert norm.detail == "|F_int| 169.7 N beyond 150 N over the 2 axes"
    assert not mon.step(np.zeros((4, 2)), F, tau, np.zeros((4, 7))).any()


def _oscillate(mon: SafetyMonitor, amp: np.ndarray, f_hz: float = 8.0):
    t = np.arange(amp.size) / 500.0
    for ti, a in zip(t, amp, strict=True):
        r = _step(mon, float(a * np.sin(2 * np.pi * f_hz * ti)), 0.0)
        if r is not None:
            return r, ti
    return None, None


def test_growing_oscillation_is_stopped_and_steady_one_is_not():
    n = 2500  # 5 s
    growing = 0.002 * np.exp(np.arange(n) / 500.0 * 1.5)
    reason, t_stop = _oscillate(_monitor(), growing)
    assert reason == StopReason.OSCILLATION and t_stop < 5.0
    steady = np.full(n, 0.006)  # above the floor, below the sustained limit, not growing
    assert _oscillate(_monitor(), steady) == (None, None)


def test_sustained_oscillation_is_stopped():
    reason, _ = _oscillate(_monitor(), np.full(1000, 0.02))
    assert reason in (StopReason.SUSTAINED_OSCILLATION, StopReason.OSCILLATION)


def test_offline_oscillation_measure_equals_the_monitors():
    """The episodes and fault reports use the same windowed RMS as the live safety monitor."""
    from cobot_drill.control.safety import oscillation_window_rms

    lim = dataclasses.replace(
        SafetyLimits(), max_tcp_speed_m_per_s=1.9, osc_rms_limit_m_per_s=0.9, growth_windows=100
    )
    mon = SafetyMonitor(lim, 500.0)
    v = 0.01 * np.random.default_rng(1).standard_normal(1000)
    live = []
    for k, x in enumerate(v):
        assert _step(mon, float(x), 0.0) is None
        if (k + 1) % mon.window_n == 0:
            live.append(mon.osc_rms[0])
    np.testing.assert_allclose(oscillation_window_rms(v, 500.0, lim.osc_window_s), live, rtol=1e-12)


def test_safety_limits_the_arm_cannot_reach_are_refused(robot):
    """A force limit beyond what the joints' torque limits can push along the axis, or a TCP
    speed beyond what the joint speed limits allow, would never fire: the trial refuses them
    (the iiwa 7 at the start pose: 163 N by joint 6, 0.543 m/s by joint 4)."""
    import dataclasses

    from cobot_drill.control.admittance import AdmittancePair
    from cobot_drill.errors import ConfigError
    from cobot_drill.experiments.trial import DrillingTrial, load_trial_config
    from cobot_drill.world.human import load_human
    from cobot_drill.world.workpiece import load_material

    cfg = load_trial_config()
    args = (robot, AdmittancePair(), load_human(), load_material())
    DrillingTrial(*args, cfg)  # the defaults are within the arm
    too_strong = dataclasses.replace(cfg, safety=dataclasses.replace(cfg.safety, max_F_int_N=200.0))
    with pytest.raises(ConfigError, match=r"max_F_int_N = 200 N is more than the arm can push.*"
                                          r"163 N \(joint 6"):  # fmt: skip
        DrillingTrial(*args, too_strong)
    too_fast = dataclasses.replace(
        cfg, safety=dataclasses.replace(cfg.safety, max_tcp_speed_m_per_s=0.6)
    )
    with pytest.raises(ConfigError, match=r"0\.6 m/s is faster than the joints allow.*joint 4"):
        DrillingTrial(*args, too_fast)
