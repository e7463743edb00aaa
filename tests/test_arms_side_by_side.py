"""B arms side by side (world.arms, issue 25): the stacked JPC and the threaded physics give each
arm the numbers it has alone, bit for bit (robot named: iiwa7)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from cobot_drill import THETA_NOM
from cobot_drill.control.jpc import JointPositionController, JPCError, load_joint_dynamics
from cobot_drill.model.robots import load_named_robot
from cobot_drill.run.backends import PHYSICS_THREADS_ENV, physics_threads
from cobot_drill.world import arms
from cobot_drill.world.arms import ArmBatch, side_by_side
from cobot_drill.world.sim import ArmSimulator

ROBOT = "iiwa7"
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def iiwa7():
    return load_named_robot(ROBOT)


def _arms(robot, B: int):
    dyn = load_joint_dynamics(robot.joint_dynamics, robot.n_joints)
    jpcs = [JointPositionController(robot, dyn) for _ in range(B)]
    return [ArmSimulator(robot, j) for j in jpcs], jpcs


def test_stacked_jpc_rows_are_the_arms_alone(iiwa7):
    """Five one-arm controllers stacked against five alone, 100 ticks of random inputs; arm 2
    retired after 50 (its row is held, the others go on)."""
    B = 5
    _, jpcs = _arms(iiwa7, B)
    _, alone = _arms(iiwa7, B)
    stack = JointPositionController.stack(jpcs)
    rng = np.random.default_rng(3)
    q0 = THETA_NOM + 0.01 * rng.standard_normal((B, 7))
    for j, a, q in zip(jpcs, alone, q0, strict=True):
        j.reset(q)  # the one-arm controller's reset acts on its row of the stack
        a.reset(q)
    live = list(range(B))
    stack.follow(live)
    for k in range(100):
        if k == 50:
            live.remove(2)
        q_ref = THETA_NOM + 0.01 * rng.standard_normal((B, 7))
        q = THETA_NOM + 0.01 * rng.standard_normal((B, 7))
        qd = 0.1 * rng.standard_normal((B, 7))
        stack.compute(q_ref, q, qd)
        for i in live:
            alone[i].compute(q_ref[i : i + 1].copy(), q[i : i + 1].copy(), qd[i : i + 1].copy())
            np.testing.assert_array_equal(stack.tau_cmd_buffer[i], alone[i].tau_cmd_buffer[0])
            np.testing.assert_array_equal(stack.tau_buffer[i], alone[i].tau_buffer[0])
            np.testing.assert_array_equal(stack.q_des_buffer[i], alone[i].q_des_buffer[0])


def test_a_stacked_arm_held_by_its_stack_computes_alone_afterwards(iiwa7):
    """Arm 1 held by its stack (live = [0]) for three ticks, then reset and computed by its own
    one-arm controller: the numbers of an arm alone (the row's live flag is cleared only during
    the stack's compute)."""
    _, jpcs = _arms(iiwa7, 2)
    _, (alone,) = _arms(iiwa7, 1)
    stack = JointPositionController.stack(jpcs)
    stack.reset(THETA_NOM)
    stack.follow([0])
    rng = np.random.default_rng(4)
    for _ in range(3):
        u = THETA_NOM + 0.01 * rng.standard_normal((2, 7))
        stack.compute(u, u, np.zeros((2, 7)))
    jpcs[1].reset(THETA_NOM)
    alone.reset(THETA_NOM)
    for _ in range(3):
        u = THETA_NOM + 0.01 * rng.standard_normal((1, 7))
        jpcs[1].compute(u, u, np.zeros((1, 7)))
        alone.compute(u.copy(), u.copy(), np.zeros((1, 7)))
        np.testing.assert_array_equal(jpcs[1].tau_cmd_buffer, alone.tau_cmd_buffer)


def test_stack_refuses_elastic_joints():
    robot = load_named_robot("iiwa7_physical")
    _, jpcs = _arms(robot, 2)
    with pytest.raises(JPCError, match="rigid computed-torque"):
        JointPositionController.stack(jpcs)


@pytest.mark.parametrize("threads", [1, 2, 3])
def test_threaded_physics_is_each_arm_alone(iiwa7, threads, monkeypatch):
    """Six arms stepped on ``threads`` threads (two arms each at least; one retired after 20
    ticks) against each arm stepped alone: the same states and sensors, bit for bit, over 60
    ticks."""
    monkeypatch.setattr(arms, "MIN_ARMS_PER_THREAD", 2)
    B = 6
    sims, _ = _arms(iiwa7, B)
    ref, _ = _arms(iiwa7, B)
    for s in (*sims, *ref):
        s.reset(THETA_NOM)
    batch = ArmBatch(sims, threads=threads)
    live = list(range(B))
    batch.follow(live)
    rng = np.random.default_rng(5)
    for k in range(60):
        if k == 20:
            live.remove(4)
        tau = 5.0 * rng.standard_normal((B, 7))
        batch.xfrc[:, -1, :3] = rng.standard_normal((B, 3))
        batch.apply_torques(tau)
        for i in live:
            ref[i].data.xfrc_applied[-1] = batch.xfrc[i, -1]
            ref[i].apply_torques(tau[i])
            np.testing.assert_array_equal(batch.qpos[i], ref[i].data.qpos)
            np.testing.assert_array_equal(batch.sensordata[i], ref[i].data.sensordata)


class _Interrupted(Exception):
    pass


def _interrupt(signum, frame):
    raise _Interrupted


@pytest.mark.skipif(
    threading.current_thread() is not threading.main_thread(), reason="signals: main thread"
)
def test_a_run_interrupted_while_waiting_leaves_no_end_to_the_next():
    """A signal (Ctrl-C) lands while the caller waits for a helper still stepping: the next run
    waits for that helper's job and its own, and returns only once its part is done (before,
    it took the interrupted job's end for its own and returned at once: 'fast' not yet run)."""
    helpers, done = arms._Helpers(1), []

    def slow(part):
        if part == [1]:
            time.sleep(0.05)
            os.kill(os.getpid(), signal.SIGUSR1)  # the caller is waiting by now
            time.sleep(0.3)
            done.append("slow")

    def fast(part):
        if part == [1]:
            time.sleep(0.05)
            done.append("fast")

    old = signal.signal(signal.SIGUSR1, _interrupt)
    try:
        with pytest.raises(_Interrupted):
            helpers.run(slow, [[0], [1]])
    finally:
        signal.signal(signal.SIGUSR1, old)
    assert done == []  # interrupted while the helper still worked
    helpers.run(fast, [[0], [1]])
    assert done == ["slow", "fast"]


def test_side_by_side_stacks_rigid_controllers(iiwa7):
    sims, jpcs = _arms(iiwa7, 3)
    physics, jpc = side_by_side(sims, jpcs)
    assert isinstance(physics, ArmBatch) and isinstance(jpc, JointPositionController)
    assert jpc.batch == 3


def test_physics_threads_from_the_environment(monkeypatch):
    monkeypatch.setenv(PHYSICS_THREADS_ENV, "3")
    assert physics_threads() == 3
    monkeypatch.setenv(PHYSICS_THREADS_ENV, "zero")
    with pytest.raises(Exception, match=PHYSICS_THREADS_ENV):
        physics_threads()


@pytest.mark.parametrize("script", ["compare_sets.py", "run_drill.py"])
def test_a_bad_physics_threads_variable_is_refused_before_work(script, tmp_path):
    """Before, compare_sets.py (a batch) refused it only once its trials were built (the sets
    already printed) and run_drill.py (one trial) ran without reading it."""
    env = {**os.environ, PHYSICS_THREADS_ENV: "two"}
    out = tmp_path / "x"
    argv = [sys.executable, str(ROOT / "scripts" / script), "--reps", "1", "--out", str(out)]
    r = subprocess.run(argv, capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 2 and r.stdout == "", (r.stdout, r.stderr)
    assert r.stderr == f"{script}: error: {PHYSICS_THREADS_ENV} = 'two' must be an integer >= 1\n"
    assert not out.exists()


def test_trials_on_two_physics_threads_are_the_trials_alone(iiwa7, monkeypatch):
    """Four trials of set II (seeds 0-3) in one batch stepped on two threads, against each alone
    (the threads' hand-off exercised at two arms a thread, down to one as the trials end)."""
    from cobot_drill.control.admittance import AdmittancePair
    from cobot_drill.control.parameter_sets import get_set
    from cobot_drill.experiments.trial import DrillingTrial, TrialBatch, load_trial_config
    from cobot_drill.world.human import load_human
    from cobot_drill.world.workpiece import load_material
    from test_trial_batch import _same_outcome

    monkeypatch.setattr(arms, "MIN_ARMS_PER_THREAD", 2)
    monkeypatch.setenv(PHYSICS_THREADS_ENV, "2")
    s = get_set("II")
    pair, human, material, cfg = AdmittancePair(s.m, s.b), load_human(), load_material(), (
        load_trial_config())  # fmt: skip
    batch = TrialBatch(iiwa7, [pair] * 4, [human] * 4, [material] * 4, cfg)
    assert batch.physics.threads == 2
    together = batch.run_all([0] * 4, [np.random.default_rng([seed, 0]) for seed in range(4)])
    for seed, o in enumerate(together):
        alone = DrillingTrial(iiwa7, pair, human, material, cfg)
        _same_outcome(o, alone.run(0, np.random.default_rng([seed, 0])))
