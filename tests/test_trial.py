"""Closed-loop drilling trials: the admittance loop, the operator and the board together."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cobot_drill.control.admittance import AdmittancePair
from cobot_drill.control.parameter_sets import get_set
from cobot_drill.control.safety import StopReason
from cobot_drill.experiments.metrics import compute_metrics
from cobot_drill.experiments.trial import SIGNALS, DrillingTrial, TrialPhase, load_trial_config
from cobot_drill.loop.events import EventKind
from cobot_drill.world.human import ReleaseParams, load_human
from cobot_drill.world.workpiece import load_material


def _trial(robot, m, b, human=None):
    return DrillingTrial(
        robot,
        AdmittancePair(m=m, b=b),
        human or load_human(),
        load_material(),
        load_trial_config(),
    )


def _finite(log) -> bool:
    """Every logged signal is finite (x_plan is NaN by design once the hand has let go)."""
    keep = [i for i, name in enumerate(SIGNALS) if name != "x_plan"]
    return bool(np.all(np.isfinite(log.data[:, keep])))


@pytest.fixture(scope="module")
def set_II_outcome(robot):
    s = get_set("II")
    return _trial(robot, s.m, s.b).run(0, np.random.default_rng([0, 0]))


def test_set_II_trial_completes(set_II_outcome):
    o = set_II_outcome
    log = o.log
    assert o.completed and o.safety_stop is None
    assert _finite(log)
    assert abs(o.final_depth - 0.005) <= 0.001
    for kind in (EventKind.CONTACT, EventKind.TARGET_REACHED, EventKind.COMPLETE):
        assert log.has(kind)
    phases = log["phase"]
    # Phases come in the task's order: driving, penetration, withdrawal.
    changes = phases[np.flatnonzero(np.diff(phases)) + 1]
    assert list(changes) == [TrialPhase.PENETRATION, TrialPhase.WITHDRAWAL]
    # Tared sensors read ~0 before the operator acts.
    assert abs(log["F_int"][0]) < 0.5 and abs(log["F_h"][0]) < 0.5


def test_a_default_set_II_trial_has_one_penetration(set_II_outcome):
    """The paper's one penetration phase: no contact loss from the first contact until the
    operator withdraws, one push, one decision."""
    log = set_II_outcome.log
    ev = {e.kind: e.t for e in log.events if e.kind in (EventKind.CONTACT,
                                                          EventKind.TARGET_REACHED)}  # fmt: skip
    t = log["t"]
    span = (t >= ev[EventKind.CONTACT]) & (t <= ev[EventKind.TARGET_REACHED])
    assert np.all(log["F_contact"][span] > 0.0)
    assert compute_metrics(set_II_outcome, 0).contact_losses == 0
    pushes = [e for e in log.events if e.kind is EventKind.OPERATOR_PHASE]
    assert [e.data["phase"] for e in pushes] == ["penetration", "withdrawal", "done"]
    assert sum(e.kind is EventKind.TARGET_REACHED for e in log.events) == 1


def test_the_display_shows_the_hole_not_the_boards_give(set_II_outcome):
    """The compensated display (travel from touch-off minus F_board / k_e, F_board = F_h - F_int)
    reads the hole depth; the raw travel includes the board's elastic give, ~F/k_e = 2 mm."""
    log = set_II_outcome.log
    pen = log["phase"] == TrialPhase.PENETRATION
    steady = pen & (log["depth"] > 0.001)
    err = log["display_depth"][steady] - log["depth"][steady]
    # Within 0.3 mm: the bit meets its cutting face below the face's centre (the tip sits ~7 mm
    # low after driving), so the tip travels ~0.25 mm beyond the face's front plane.
    assert np.all(np.abs(err) < 3e-4)
    give = log["tip_depth"][steady] - log["depth"][steady]
    assert np.median(give) == pytest.approx(np.median(log["F_h"][steady]) / 16599.0, rel=0.2)
    assert np.all(log["display_depth"][log["phase"] == TrialPhase.DRIVING] == 0.0)


def test_the_pecking_variant_on_the_raw_display_pecks(robot):
    """The earlier operator (ease off at the target, check, push again) on the raw tip-travel
    display: the board springs back, the operator pushes again, the bit leaves the board."""
    human = dataclasses.replace(load_human(), penetration="pecking")
    cfg = dataclasses.replace(load_trial_config(), display_depth="tip_travel")
    t = DrillingTrial(robot, AdmittancePair(m=20.0, b=900.0), human, load_material(), cfg)
    o = t.run(0, np.random.default_rng([0, 0]))
    m = compute_metrics(o, 0)
    assert m.contact_losses >= 2
    assert m.depth_error_mm > 0.1  # the raw display stops the operator short


def test_set_II_trial_physics(set_II_outcome):
    log = set_II_outcome.log
    drive = log["phase"] == TrialPhase.DRIVING
    # Pushing forward moves the robot forward: F_int and v share sign, and without contact the
    # flange sensor sees the hand's force (plus the tool's small inertia).
    assert np.mean(log["v"][drive]) > 0.01
    corr = np.corrcoef(log["F_int"][drive], log["F_h"][drive])[0, 1]
    assert corr > 0.95
    # The admittance: in steady pushing v_ref ~ F_filt / b.
    b = get_set("II").b
    k = np.argmax(log["v_ref"])
    assert log["v_ref"][k] == pytest.approx(log["F_filt"][k] / b, rel=0.1)
    # Contact: the flange sensor sees human + board, the board pushes back.
    pen = log["phase"] == TrialPhase.PENETRATION
    assert np.max(log["F_contact"][pen]) > 10.0
    m = compute_metrics(set_II_outcome, 0)
    assert m.E_h_drive > 0 and m.duration_pen_s > 0.5 and m.A_V > 0


def test_trials_are_reproducible_from_the_seed(robot, set_II_outcome):
    s = get_set("II")
    again = _trial(robot, s.m, s.b).run(0, np.random.default_rng([0, 0]))
    np.testing.assert_array_equal(again.log.data, set_II_outcome.log.data)
    other = _trial(robot, s.m, s.b).run(0, np.random.default_rng([1, 0]))
    assert not np.array_equal(other.log.data[:, 1], set_II_outcome.log.data[:, 1])


def test_unstable_pair_is_stopped_by_the_safety_layer(robot):
    """m = 50, b = 200 is far outside the robust region; in contact the loop chatters. (While the
    bit cuts, material removal is a damper in series with the board's spring, b = 1/cut_rate:
    it keeps m = 50, b = 400, unstable on the uncut board, from chattering in one continuous
    penetration; the pecking operator, resting on the board between pushes, still excites it.)"""
    o = _trial(robot, 50.0, 200.0).run(0, np.random.default_rng([0, 0]))
    assert not o.completed
    # It chatters on the board (the contact is unilateral) until an oscillation rule fires or the
    # contact force it builds up asks J2 for more than its 176 N*m: either stops the arm.
    assert o.safety_stop in (
        StopReason.SUSTAINED_OSCILLATION,
        StopReason.OSCILLATION,
        StopReason.TORQUE_LIMIT,
    )
    log = o.log
    assert _finite(log)
    assert log.has(EventKind.SAFETY_STOP)
    # After the controlled stop the robot holds still.
    assert np.max(np.abs(log["v"][-25:])) < 2e-3
    assert log["phase"][-1] == TrialPhase.STOPPED


def test_release_mid_penetration_does_not_crash(robot):
    human = dataclasses.replace(load_human(), release=ReleaseParams(mode="depth", at=0.002))
    trial = dataclasses.replace(load_trial_config(), max_duration_s=10.0)
    t = DrillingTrial(robot, AdmittancePair(m=20.0, b=900.0), human, load_material(), trial)
    o = t.run(1, np.random.default_rng([0, 1]))
    assert o.log.has(EventKind.RELEASE)
    assert _finite(o.log)
    assert 0.0019 < o.final_depth < 0.005


def test_stage_slides_the_board_between_trials(robot):
    """The second trial starts with the board where the first left it; the stage slides it to the
    next hole before the operator starts (no teleport)."""
    cfg = dataclasses.replace(load_trial_config(), max_duration_s=0.2)
    t = DrillingTrial(robot, AdmittancePair(m=20.0, b=900.0), load_human(), load_material(), cfg)
    first = t.run(0, np.random.default_rng(0))
    assert not first.log.has(EventKind.STAGE_MOVED)
    second = t.run(1, np.random.default_rng(0))
    (moved,) = [e for e in second.log.events if e.kind is EventKind.STAGE_MOVED]
    assert moved.data["hole"] == 1 and moved.data["distance_mm"] == pytest.approx(100.0)
    assert "hole 1 (100 mm in" in moved.text
    stage = robot.mj_model.joint("stage_y").qposadr[0]
    assert second.log.qpos[0, stage] == pytest.approx(t.workpiece.stage_target(1), abs=1e-4)


def test_operator_feels_the_handle_velocity_every_tick(robot, monkeypatch):
    """The hand's velocity is differentiated from the handle position each 1 ms tick; a position
    left one physics substep behind on every other tick made it alternate (55 / 18 mm/s at a true
    37 mm/s). In smooth driving it now changes by little from one tick to the next."""
    from cobot_drill.loop import world_blocks
    from cobot_drill.world.human import C_DT, H_XPREV, X_IN

    seen = []
    kernel = world_blocks.step_operators

    def spy(st, *args):  # the velocity the kernel derives: (x - x_prev) / dt
        seen.append((st[0, X_IN] - st[0, H_XPREV]) / st[0, C_DT])
        return kernel(st, *args)

    monkeypatch.setattr(world_blocks, "step_operators", spy)
    cfg = dataclasses.replace(load_trial_config(), max_duration_s=2.0)
    t = DrillingTrial(robot, AdmittancePair(m=20.0, b=900.0), load_human(), load_material(), cfg)
    t.run(0, np.random.default_rng(0))
    v = np.array(seen[500:2000])  # driving, moving at tens of mm/s
    assert np.max(np.abs(v)) > 0.01
    assert np.max(np.abs(np.diff(v))) < 0.003


def test_a_set_is_reproducible_from_the_seed(robot):
    """run_set reuses one trial object over the holes (the stage slides between them): the same
    seed gives the same numbers, another seed other numbers."""
    from cobot_drill.experiments.session import run_set

    cfg = dataclasses.replace(load_trial_config(), max_duration_s=3.0)
    args = (robot, "II", AdmittancePair(m=20.0, b=900.0), load_human(), load_material(), cfg, 2)
    a, b, c = run_set(*args, seed=3), run_set(*args, seed=3), run_set(*args, seed=4)
    for oa, ob in zip(a.outcomes, b.outcomes, strict=True):
        np.testing.assert_array_equal(oa.log.data, ob.log.data)
        np.testing.assert_array_equal(oa.log.qpos, ob.log.qpos)
    assert a.metrics == b.metrics
    assert not np.array_equal(a.outcomes[1].log.data, c.outcomes[1].log.data)


# --- the loop's machinery, as the trial uses it ------------------------------------------------
def test_a_timed_run_equals_the_untimed_one_and_counts_every_update(robot):
    """scheduler.timing() (bench_trial.py --blocks) only observes: the same numbers, and one
    update per sample or tick of each block."""
    from cobot_drill.loop.scheduler import timing

    cfg = dataclasses.replace(load_trial_config(), max_duration_s=1.0)

    def run():
        t = DrillingTrial(robot, AdmittancePair(20.0, 900.0), load_human(), load_material(), cfg)
        return t.run(0, np.random.default_rng(2))

    plain = run()
    with timing() as times:
        timed = run()
    np.testing.assert_array_equal(timed.log.data, plain.log.data)
    np.testing.assert_array_equal(timed.log.qpos, plain.log.qpos)
    n = len(plain.log.data)
    assert times.ticks == 2 * n == times.calls["Servo"] == times.calls["Operator"]
    assert times.calls["Sensors"] == times.calls["Recorder"] == n
    assert 0 < sum(times.seconds.values()) < times.run_s


def test_the_recorder_keeps_each_signal_and_its_dtype():
    """Recorded rows come back per signal, in the signal's own dtype and shape."""
    from cobot_drill.loop.blocks import Recorder
    from cobot_drill.loop.scheduler import Block, Loop, Rate

    class Source(Block):
        rate = Rate.SAMPLE
        outputs = ("f", "flag", "count", "vec")

        def declare(self, bus):
            self.f, self.flag = bus.add("f"), bus.add("flag", dtype=bool)
            self.count, self.vec = bus.add("count", dtype=int), bus.add("vec", (3,))

        def update(self, k, j):
            self.f[:] = [0.1 * k, -1e-300]
            self.flag[:] = [k % 2 == 0, True]
            self.count[:] = [k, -k]
            self.vec[:] = [[k, np.nan, 1.0 / 3.0], [-0.0, 2.0**60, -k]]

    class Tick(Block):
        rate = Rate.TICK

        def update(self, k, j):
            pass

    rec = Recorder(("f", "flag", "count", "vec"), 10)
    loop = Loop([Source(), rec, Tick()], 2, batch=2)
    loop.reset()
    assert loop.run(4) == 4
    k = np.arange(4)
    np.testing.assert_array_equal(rec.series("f"), np.column_stack([0.1 * k, np.full(4, -1e-300)]))
    assert rec.series("flag").dtype == bool and rec.series("count").dtype == int
    np.testing.assert_array_equal(rec.series("flag"), np.column_stack([k % 2 == 0, [True] * 4]))
    np.testing.assert_array_equal(rec.series("count"), np.column_stack([k, -k]))
    vec = rec.series("vec")
    assert vec.shape == (4, 2, 3)
    np.testing.assert_array_equal(vec[:, 0, 0], k)
    assert np.all(np.isnan(vec[:, 0, 1])) and np.all(vec[:, 1, 1] == 2.0**60)
    assert np.all(np.signbit(vec[:, 1, 0]))  # -0.0 kept


@pytest.mark.parametrize("picked", [(0, 1, 2, 3), (0, 5, 69), (3, 40), (64, 66), (7,)])
def test_the_recorder_reads_arena_and_own_signals_alike(picked):
    """Scalar float signals live in the bus's arena (64 rows; later ones get arrays of their
    own): a dense, a sparse and an overflowing selection come back as written, and a sparse one
    does not store the arena rows between its signals."""
    from cobot_drill.loop.blocks import Recorder
    from cobot_drill.loop.scheduler import Block, Loop, Rate

    names = tuple(f"s{i}" for i in range(70))

    class Source(Block):
        rate = Rate.SAMPLE
        outputs = names

        def declare(self, bus):
            self.sig = [bus.add(nm) for nm in names]

        def update(self, k, j):
            for i, a in enumerate(self.sig):
                a[:] = [1000.0 * k + i, -(1000.0 * k + i)]

    class Tick(Block):
        rate = Rate.TICK

        def update(self, k, j):
            pass

    rec = Recorder(tuple(names[i] for i in picked), 8)
    loop = Loop([Source(), rec, Tick()], 2, batch=2)
    loop.reset()
    assert loop.run(5) == 5
    k = np.arange(5)
    for i in picked:
        np.testing.assert_array_equal(
            rec.series(f"s{i}"), np.column_stack([1000.0 * k + i, -(1000.0 * k + i)])
        )
    in_arena = [i for i in picked if i < 64]
    span = max(in_arena) - min(in_arena) + 1 if in_arena else 0
    stored = rec._rows.shape[2]
    assert stored == (
        span + len(picked) - len(in_arena)
        if 1 < len(in_arena) and span <= 2 * len(in_arena)
        else len(picked)
    )


def test_a_scheduled_admittance_switches_bumplessly_at_contact(robot):
    """Variable admittance: a one-mode schedule of the fixed pair is that pair bit for bit; the
    shipped phase schedule (checked stable on the robot as simulated) starts light, switches to
    the robust pair at first contact (one event, the logged mode), and drills the hole; a
    schedule whose modes cannot share a Lyapunov function without a dwell time is refused."""
    from cobot_drill.analysis.switching import Mode, Schedule, ScheduleError, load_schedule
    from cobot_drill.control.admittance import AdmittancePair
    from cobot_drill.experiments.trial import DrillingTrial, TrialPhase, load_trial_config
    from cobot_drill.loop.events import EventKind
    from cobot_drill.validation.schedule import check_schedule_on
    from cobot_drill.world.human import load_human
    from cobot_drill.world.workpiece import load_material

    args = (robot, AdmittancePair(20.0, 900.0), load_human(), load_material(), load_trial_config())
    fixed = DrillingTrial(*args).run(0, np.random.default_rng(0))
    one = Schedule(modes=(Mode("II", 20.0, 900.0),), rule="phase", phase_modes=("II",) * 3)
    same = DrillingTrial(*args, schedule=one).run(0, np.random.default_rng(0))
    np.testing.assert_array_equal(same.log.data, fixed.log.data)
    sch = load_schedule("schedules/transparent_robust")
    assert check_schedule_on(robot, sch).accepted
    o = DrillingTrial(*args, schedule=sch).run(0, np.random.default_rng(0))
    switches = [e for e in o.log.events if e.kind is EventKind.ADMITTANCE_MODE]
    assert [e.data["mode"] for e in switches] == ["robust"]
    contact = next(e.t for e in o.log.events if e.kind is EventKind.CONTACT)
    assert switches[0].t == pytest.approx(contact, abs=0.003)
    mode, phase = o.log["admittance_mode"], o.log["phase"]
    assert set(mode[phase == TrialPhase.DRIVING]) == {0.0}
    assert set(mode[phase == TrialPhase.PENETRATION]) == {1.0}
    v_ref = o.log["v_ref"]
    k = int(np.argmax(mode == 1.0))
    assert abs(v_ref[k] - v_ref[k - 1]) < 2e-4  # no jump of the reference at the switch [m/s]
    assert o.completed and abs(o.final_depth - 0.005) < 5e-4
    bad = Schedule(modes=(Mode("a", 0.5, 700.0), Mode("b", 40.0, 1000.0)), rule="phase",
                   phase_modes=("a", "b", "a"))  # fmt: skip
    with pytest.raises(ScheduleError):
        check_schedule_on(robot, bad)
