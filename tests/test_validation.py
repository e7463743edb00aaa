"""Contact-stability episodes, the runner backends, the empirical map and its script."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cobot_drill.analysis import Corner
from cobot_drill.errors import ConfigError
from cobot_drill.experiments.episodes import (
    BatchEpisodeSim,
    EpisodeSettings,
    EpisodeSpec,
    Verdict,
    run_episodes,
)
from cobot_drill.run.backends import LocalBackend, ProcessBackend, RayBackend, make_backend
from cobot_drill.validation.boundary import corner_episode, episode_loop_model, latency_samples
from cobot_drill.validation.empirical import boundary_map, write_boundary_map

ROOT = Path(__file__).resolve().parents[1]

SHORT = EpisodeSettings(duration_s=3.0, preload_ramp_s=0.5, pulse_at_s=0.6, fit_delay_s=0.3)
K_E = 16599.0  # strand board; k_eq = 17000 with k_h = 401


@pytest.fixture(scope="module")
def sim(robot):
    with BatchEpisodeSim(robot, nthread=2) as s:
        yield s


def test_episodes_deterministic_across_chunks_and_backends(sim):
    specs = [
        EpisodeSpec(20.0, 900.0, 2.0, 20.0, 401.0, K_E),
        EpisodeSpec(50.0, 300.0, 0.0, 0.0, 401.0, K_E),
        EpisodeSpec(20.0, 1100.0, 5.0, 41.0, 401.0, K_E),
    ]
    a = sim.run(specs, SHORT)
    a2 = sim.run(specs, SHORT)
    b = sim.run(specs[::-1], SHORT)[::-1]
    c = run_episodes(specs, SHORT, LocalBackend(threads=1), chunk_size=2, robot="iiwa7")
    for x, x2, y, z in zip(a, a2, b, c, strict=True):
        assert x.verdict == x2.verdict == y.verdict == z.verdict
        if x.mode is None:
            continue
        assert x.sigma_per_s == x2.sigma_per_s  # same batch: bit for bit
        # other batch compositions: BLAS summation order only
        np.testing.assert_allclose([y.sigma_per_s, z.sigma_per_s], x.sigma_per_s, rtol=1e-6)
    assert a[0].verdict is Verdict.STABLE and a[0].contact_fraction == 1.0
    assert a[0].mode.sigma_ci[1] < 0
    # Far below every boundary: the bit is thrown off the board right after the pulse.
    assert a[1].verdict is Verdict.LOST_CONTACT and a[1].contact_fraction < 0.9
    assert all(r.finite for r in (a[0], a[2]))


def test_episodes_run_the_trials_blocks(sim, robot):
    """The validated loop is the loop the trials run: one diagram builder, the same blocks of
    the loop (sensors to physics) in the same order; only the world and the observers differ."""
    from cobot_drill.control.admittance import AdmittancePair
    from cobot_drill.experiments.trial import DrillingTrial, load_trial_config
    from cobot_drill.loop import blocks
    from cobot_drill.world.human import load_human
    from cobot_drill.world.workpiece import load_material

    pair = AdmittancePair(20.0, 900.0)
    trial = DrillingTrial(robot, pair, load_human(), load_material(), load_trial_config())
    episodes = sim.diagram([EpisodeSpec(m=20.0, b=900.0)], SHORT)

    def chain(diagram):
        return [type(b).__name__ for b in diagram.blocks if type(b).__module__ == blocks.__name__]

    assert chain(trial.diagram) == chain(episodes)
    loop = "Sensors SensorFaultBlock Safety Admittance IK Recorder References CommandFaultBlock"
    assert chain(episodes) == [*loop.split(), "Servo", "Physics"]


def test_episodes_and_trials_update_their_blocks_at_the_same_rates(sim, robot):
    """The validated loop is the loop the trials run: under the scheduler's timing, an episode and
    a trial update the same blocks, each once per controller sample or once per physics tick."""
    from cobot_drill.control.admittance import AdmittancePair
    from cobot_drill.experiments.trial import DrillingTrial, load_trial_config
    from cobot_drill.loop.scheduler import timing
    from cobot_drill.world.human import load_human
    from cobot_drill.world.workpiece import load_material

    shared = {"Sensors", "Safety", "Admittance", "IK", "References", "Servo", "Recorder"}
    with timing() as episode:
        sim.run([EpisodeSpec(20.0, 900.0, 2.0, 20.0, 401.0, K_E)], SHORT)
    cfg = dataclasses.replace(load_trial_config(), max_duration_s=0.5)
    trial = DrillingTrial(robot, AdmittancePair(20.0, 900.0), load_human(), load_material(), cfg)
    with timing() as drill:
        trial.run(0, np.random.default_rng(0))
    rates = {}
    for times in (episode, drill):
        assert shared <= set(times.calls)
        n_samples, n_ticks = times.calls["Sensors"], times.ticks
        assert 0 < n_samples < n_ticks
        for name in shared:
            assert times.calls[name] in (n_samples, n_ticks), name
        rates[times is episode] = {n: times.calls[n] == n_ticks for n in shared}
    assert rates[True] == rates[False]  # each block at the same rate in both


def test_bad_episode_input():
    with pytest.raises(ConfigError, match=r"EpisodeSpec\.b = -1\.0 is outside the allowed range"):
        EpisodeSpec(m=1.0, b=-1.0)
    with pytest.raises(ConfigError, match="to fit the mode after the pulse"):
        EpisodeSettings(duration_s=5.0)
    with pytest.raises(ConfigError, match="before the feed force has ramped up"):
        EpisodeSettings(pulse_at_s=1.0)
    with pytest.raises(ConfigError, match="unknown backend 'dask'; valid: local, process, ray"):
        make_backend("dask")
    with pytest.raises(ConfigError, match="chunk_size"):
        run_episodes([], SHORT, chunk_size=0)


def test_ray_and_process_backends_give_the_local_results():
    """The one runner: the same chunks on a local Ray instance (2 CPUs) and on a process pool give
    the local backend's results bit for bit (each chunk is self-contained and seeded)."""
    pytest.importorskip("ray")
    import ray

    specs = [EpisodeSpec(20.0, 900.0, 2.0, 20.0, 401.0, K_E), EpisodeSpec(20.0, 700.0)]
    ref = run_episodes(specs, SHORT, LocalBackend(threads=1), chunk_size=1)
    try:
        got = run_episodes(specs, SHORT, RayBackend(num_cpus=2), chunk_size=1)
    finally:
        ray.shutdown()
    procs = run_episodes(specs, SHORT, ProcessBackend(workers=2), chunk_size=1)
    for a, b, c in zip(ref, got, procs, strict=True):
        assert a.verdict == b.verdict == c.verdict
        assert a.sigma_per_s == b.sigma_per_s == c.sigma_per_s


# --- the paper's worked examples, decided by simulation -------------------------------------
@pytest.fixture(scope="module")
def paper_ideal_results():
    """The four worked examples in the paper-ideal scenario (its robot and 1 kHz controller)."""
    from cobot_drill.validation.paper_ideal import ROBOT, WORKED_EXAMPLES, paper_ideal_controller

    settings = EpisodeSettings(controller=paper_ideal_controller())
    specs = [e.spec for e in WORKED_EXAMPLES]
    return run_episodes(specs, settings, LocalBackend(threads=2), robot=ROBOT)


@pytest.mark.parametrize("i", range(4), ids=["m50b780-mh5", "m50b780-released", "soft-bh0",
                                              "soft-bh41"])  # fmt: skip
def test_paper_examples_in_the_paper_ideal_scenario(paper_ideal_results, i):
    """Where the simulation imposes the paper's assumptions, each worked example has the paper's
    verdict, decided by the fitted σ beyond its interval, with the bit on the board throughout."""
    from cobot_drill.validation.paper_ideal import WORKED_EXAMPLES

    res, ex = paper_ideal_results[i], WORKED_EXAMPLES[i]
    assert res.verdict.stable_side is ex.paper_stable, res
    lo, hi = res.mode.sigma_ci
    assert (hi < 0) if ex.paper_stable else (lo > 0)


@pytest.mark.parametrize("i", range(4), ids=["m50b780-mh5", "m50b780-released", "soft-bh0",
                                              "soft-bh41"])  # fmt: skip
def test_paper_examples_on_the_default_robot_follow_its_own_analysis(sim, robot, i):
    """On the default robot (tool at the tip, its mass beyond the sensor, 500 Hz) the examples
    follow the analysis of the robot as simulated, not the paper's: m = 50, b = 780 stays stable
    without the hand (b_min ≈ 657 there), and b = 17 is unstable in the soft case also with
    b_h = 0 (b_min ≈ 24). The simulated σ is within 0.05 /s of that analysis' dominant pole."""
    from cobot_drill.analysis.models import dominant
    from cobot_drill.identification.plant import sim_loop
    from cobot_drill.validation.paper_ideal import WORKED_EXAMPLES

    ex = WORKED_EXAMPLES[i]
    model = sim_loop(robot, label="as simulated")
    sigma, _ = dominant(model, ex.spec.m, ex.spec.b, ex.corner, ex.k_eq)
    (res,) = sim.run([ex.spec], EpisodeSettings())
    assert res.verdict.stable_side is (sigma < 0), (res, sigma)
    if res.mode is not None:
        assert res.sigma_per_s == pytest.approx(sigma, abs=0.05)


def test_boundary_map_at_one_mass_and_corner(tmp_path):
    """The empirical map is a boundary search: a few episodes per (m, corner), its point within
    the goal of the analysis of the robot as simulated, the paper's curves beside it, JSON and
    figure written."""
    bm = boundary_map((30.0,), (Corner(5.0, 41.0),), backend=LocalBackend(threads=2), robot="iiwa7")
    (p,) = bm.points
    assert p.within_goal and len(p.episodes) <= 5, p.as_dict()
    assert p.b_analytic == pytest.approx(bm.curves[bm.reference][0, 0], rel=1e-6)
    assert set(bm.curves) == {"iiwa7 as simulated", "paper's G, continuous",
                              "paper's G, sampled 500 Hz"}  # fmt: skip
    rep = write_boundary_map(bm, tmp_path)
    assert rep["summary"]["within_goal"] == 1 and rep["summary"]["episodes"] == len(p.episodes)
    assert (tmp_path / "empirical_map.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "empirical_map.json").read_text())["points"][0]["within_goal"]
    assert corner_episode(Corner(5.0, 41.0), 17000.0, 1.0, 2.0).k_e == K_E


@pytest.mark.slow
def test_boundary_map_full():
    """The issue's map: 20 masses over 1..60 kg x the four corners at k_eq = 17000 (minutes)."""
    bm = boundary_map(backend=LocalBackend(), robot="iiwa7")
    s = bm.summary()
    assert s["within_goal"] == s["points"] == 80, s


def test_latency_settings_reach_the_analysis(robot):
    from cobot_drill.world.faults import CommandFaults, FaultConfig

    st = dataclasses.replace(SHORT, faults=FaultConfig(command=CommandFaults(latency_ms=4)))
    assert latency_samples(st) == 2
    model = episode_loop_model(robot, st, 17000.0)
    assert model.sampling.delay_samples == 2 and model.sampling.fs_hz == 500.0
    assert episode_loop_model(robot, SHORT, 17000.0).sampling.delay_samples == 0


def _script(*args, cwd=None):
    return subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "empirical_map.py"), *args],
        capture_output=True, text=True, cwd=cwd,
    )  # fmt: skip


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--corner", "5"], "argument --corner"),
        (["--corner=-1,0"], "argument --corner"),
        (["--keq", "-5"], "argument --keq"),
        (["--n-m", "0"], "argument --n-m"),
        (["--m-min", "50", "--m-max", "10"], "--m-min 50 kg must be below --m-max 10 kg"),
        (["--backend", "dask"], "argument --backend"),
        (["--robot", "ur5"], "argument --robot"),
        (["--duration", "0.6"], "outside the allowed range [6.02, 120] s"),
        (["--latency-ms", "500"], "argument --latency-ms"),
    ],
)
def test_script_bad_input(tmp_path, args, match):
    out = tmp_path / "new"
    r = _script(*args, "--out", str(out))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and match in lines[0], r.stderr
    assert not out.exists()


def test_script_writes_json_and_figure(tmp_path):
    out = tmp_path / "em"
    r = _script("--n-m", "1", "--m-min", "30", "--m-max", "30", "--corner", "0,0", "--robot",
                "iiwa7", "--out", str(out))  # fmt: skip
    assert r.returncode == 0, r.stderr
    rep = json.loads((out / "empirical_map.json").read_text())
    assert (out / "empirical_map.png").is_file()
    assert rep["summary"]["points"] == 1 and rep["summary"]["within_goal"] == 1
    assert rep["points"][0]["m_kg"] == 30.0 and rep["robot"] == "iiwa7"
    assert "1/1 points within the goal" in r.stdout


def test_batch_physics_flags_an_element_mujoco_resets(robot):
    """MuJoCo resets a simulation whose state went bad (a warning, its clock back to 0): the
    batch flags that element (its episode is then FAILED), and only that one."""
    import mujoco
    from mujoco import rollout

    from cobot_drill.world.batch import BatchPhysics

    m = robot.new_scene_model()
    datas = []
    for _ in range(2):
        d = mujoco.MjData(m)
        d.qpos[robot.qpos_adr] = robot.q_nom
        mujoco.mj_forward(m, d)
        datas.append(d)
    with rollout.Rollout(nthread=1) as pool:
        phys = BatchPhysics(robot, [m, m], datas, pool, 1)
        tau = np.zeros((2, robot.n_joints))
        phys.apply_torques(tau)
        assert not phys.reset.any()
        phys.qvel[1, 0] = 1e12  # beyond mjMAXVAL: MuJoCo's bad-velocity warning and reset
        phys.apply_torques(tau)
        phys.apply_torques(tau)
    assert phys.reset.tolist() == [False, True]
