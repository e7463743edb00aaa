"""Batched trials (issue 25, item 1): B trials through one diagram, each bit for bit the trial it
is alone, each ending alone (robot named: iiwa7)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cobot_drill.control.admittance import AdmittancePair
from cobot_drill.control.parameter_sets import get_set
from cobot_drill.errors import ConfigError
from cobot_drill.experiments.session import SetPlan, run_set, run_sets
from cobot_drill.experiments.trial import TrialBatch, load_trial_config
from cobot_drill.model.robots import load_named_robot
from cobot_drill.world.human import load_human
from cobot_drill.world.workpiece import load_material

ROBOT = "iiwa7"


@pytest.fixture(scope="module")
def iiwa7():
    return load_named_robot(ROBOT)


def _same_outcome(a, b) -> None:
    """Every logged array equal (np.array_equal, NaN where NaN), events and summary alike."""
    la, lb = a.log.as_dict(), b.log.as_dict()
    assert la.keys() == lb.keys()
    for name in la:
        assert np.array_equal(la[name], lb[name], equal_nan=True), name
    assert a.log.events == b.log.events
    assert (a.completed, a.stop, a.stop_time, a.final_depth, a.hole) == (
        b.completed, b.stop, b.stop_time, b.final_depth, b.hole,
    )  # fmt: skip


def test_sets_side_by_side_are_the_sets_alone(iiwa7):
    """Two seeds of set II, one of set III and an unstable pair (m = 50, b = 200: stopped by the
    safety layer, so it ends early and alone), two repetitions (the second slides the stage, a
    settle of its own length per trial) in one batch, against run_set one by one."""
    human, material, cfg = load_human(), load_material(), load_trial_config()
    II, III = (get_set(n) for n in ("II", "III"))
    plans = [
        SetPlan("II", AdmittancePair(II.m, II.b), human, 0),
        SetPlan("II", AdmittancePair(II.m, II.b), human, 1),
        SetPlan("III", AdmittancePair(III.m, III.b), human, 0),
        SetPlan("50,200", AdmittancePair(50.0, 200.0), human, 0),
    ]
    batch = run_sets(iiwa7, plans, material, cfg, reps=2)
    alone = [run_set(iiwa7, p.name, p.admittance, p.human, material, cfg, 2, p.seed) for p in plans]
    assert alone[3].outcomes[0].stop is not None  # the early end is exercised
    durations = {len(o.log.data) for r in alone for o in r.outcomes}
    assert len(durations) > 2  # the trials end at different samples
    for b, a in zip(batch, alone, strict=True):
        for ob, oa in zip(b.outcomes, a.outcomes, strict=True):
            _same_outcome(ob, oa)
        assert [dataclasses.asdict(m) for m in b.metrics] == [
            dataclasses.asdict(m) for m in a.metrics
        ]


def test_batch_refuses_mismatched_inputs(iiwa7):
    with pytest.raises(ConfigError, match="one pair, operator and material per trial"):
        TrialBatch(
            iiwa7, [AdmittancePair(20.0, 900.0)] * 2, [load_human()], [load_material()] * 2,
            load_trial_config(),
        )  # fmt: skip


def test_batch_with_faults_on_elastic_joints():
    """The physical arm (elastic joints, their JPC) with sensor and command faults: three trials
    of one batch against each alone (one generator per trial feeds its faults; the trials end at
    different samples)."""
    from cobot_drill.experiments.trial import DrillingTrial
    from cobot_drill.world.faults import CommandFaults, FaultConfig, SensorFaults

    robot = load_named_robot("iiwa7_physical")
    faults = FaultConfig(
        SensorFaults(noise_std_N=0.5, spike_rate_hz=2.0, spike_amplitude_N=5.0),
        CommandFaults(latency_ms=1),
    )
    human, material, cfg = load_human(), load_material(), load_trial_config()
    pairs = [
        AdmittancePair(35.0, 1100.0),
        AdmittancePair(20.0, 900.0),
        AdmittancePair(35.0, 1100.0),
    ]
    seeds = [0, 0, 5]
    batch = TrialBatch(robot, pairs, [human] * 3, [material] * 3, cfg, faults=faults)
    together = batch.run_all([0, 0, 0], [np.random.default_rng([s, 0]) for s in seeds])
    for pair, seed, ob in zip(pairs, seeds, together, strict=True):
        alone = DrillingTrial(robot, pair, human, material, cfg, faults=faults)
        oa = alone.run(0, np.random.default_rng([seed, 0]))
        _same_outcome(ob, oa)
        assert ob.fault_counts == oa.fault_counts and ob.fault_counts


def test_run_batch_is_run_trial():
    """The API: sets I, II, III and II again (four seeds) in batches of 3 (a batch of one at the
    end), against run_trial one by one."""
    from cobot_drill import run_batch, run_trial

    pairs = [(s.m, s.b) for s in (get_set(n) for n in ("I", "II", "III", "II"))]
    seeds = [0, 1, 2, 3]
    together = run_batch(pairs, seeds, robot=ROBOT, batch=3)
    for (m, b), s, r in zip(pairs, seeds, together, strict=True):
        alone = run_trial(m, b, seed=s, robot=ROBOT)
        _same_outcome(r.outcome, alone.outcome)
        assert dataclasses.asdict(r.metrics) == dataclasses.asdict(alone.metrics)
        assert (r.pair, r.seed) == (alone.pair, alone.seed)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"pairs": [(35.0, 1100.0)], "seeds": [0, 1]}, "one seed per pair"),
        ({"pairs": [(35.0, 1100.0)], "seeds": [0], "batch": 0}, "batch"),
        ({"pairs": [(0.0, 1100.0)], "seeds": [0]}, "m"),
        ({"pairs": [(35.0, 1100.0)], "seeds": [-1]}, "seed"),
    ],
)
def test_run_batch_refuses_bad_input(kwargs, match):
    from cobot_drill import run_batch
    from cobot_drill.errors import InputError

    with pytest.raises(InputError, match=match):
        run_batch(robot=ROBOT, **kwargs)


def test_each_trial_settles_for_its_own_ticks(iiwa7):
    """Holes 1 and 3 after hole 0: the stages slide 100 and 300 mm, so one trial's settle ends
    while the other's goes on (it is paused, not stepped); both equal the trials alone."""
    from cobot_drill.experiments.trial import DrillingTrial
    from cobot_drill.loop.events import EventKind

    human, material, cfg = load_human(), load_material(), load_trial_config()
    pair = AdmittancePair(35.0, 1100.0)
    batch = TrialBatch(iiwa7, [pair] * 2, [human] * 2, [material] * 2, cfg)
    first = batch.run_all([0, 0], [np.random.default_rng([s, 0]) for s in (0, 1)])
    second = batch.run_all([1, 3], [np.random.default_rng([s, 1]) for s in (0, 1)])
    slides = [
        [e.data["duration_s"] for e in o.log.events if e.kind is EventKind.STAGE_MOVED]
        for o in second
    ]
    assert slides[0][0] < slides[1][0]  # the settles differ in length
    for seed, hole, o0, o1 in zip((0, 1), (1, 3), first, second, strict=True):
        alone = DrillingTrial(iiwa7, pair, human, material, cfg)
        _same_outcome(o0, alone.run(0, np.random.default_rng([seed, 0])))
        _same_outcome(o1, alone.run(hole, np.random.default_rng([seed, 1])))


def test_a_loop_of_a_rollout_batch_cannot_end_alone(iiwa7):
    """The episodes' physics steps its loops together (one rollout call): retiring one of them is
    refused, not silently ignored."""
    from cobot_drill.experiments.episodes import BatchEpisodeSim, EpisodeSettings, EpisodeSpec

    with BatchEpisodeSim(iiwa7) as sim:
        d = sim.diagram([EpisodeSpec(m=20.0, b=900.0)] * 2, EpisodeSettings())
        with pytest.raises(ConfigError, match="cannot stop alone"):
            d.retire(0)
