"""Benchmark one drilling trial: its real-time factor beside a bare mj_step loop of the same scene,
and the cost of its Rerun recording.

Runs a trial of set II (logging included; a fresh trial object each repeat, so that every repeat
runs the same trial), then steps the same scene with zero torque for the same simulated time, and
prints both real-time factors and their ratio (goal: <= 3, issue 25). Beside it, clearly labelled, a
second baseline: the same physics stepped from a Python loop, one mj_step call per 1 ms tick (what
any Python controller at 1 kHz pays before computing anything). The trial's time is the best of
``--repeat`` runs, the baselines' the best of five times as many. Then records the trial
(trial_XX.rrd, as run_drill.py does) and prints the trial's time without and with recording and
the recording's share. Goal: <= 15 %.

``--blocks`` also prints where a trial's time goes: per block of the loop, µs per call and per
1 ms tick (from a separate, timed run: the timer itself adds a little to every block).
"""

# ruff: noqa: E402 (the heavy imports come after the command line is checked)
from __future__ import annotations

from cobot_drill.run.early import hold_signals

hold_signals(__name__)  # a signal while importing waits for cli.run

import argparse
import tempfile
import time
from pathlib import Path

from cobot_drill.control.parameter_sets import get_set
from cobot_drill.run import benchmark, cli

# The simulator and the recording are imported at the end of this file, once the command line is
# checked (cli.answer_early): --help and bad input answer at once.


def build_parser() -> cli.Parser:
    p = cli.Parser(__file__, __doc__)
    p.add_argument(
        "--set", dest="set_name", type=cli.text("a set name"), default="II",
        help="parameter set of the paper: I, II or III",
    )  # fmt: skip
    p.add_argument("--repeat", type=cli.integer(1, 50), default=2, help="timed runs, best kept")
    p.add_argument("--blocks", action="store_true", help="also print the time per block")
    return p


def _bare(model: mujoco.MjModel, data: mujoco.MjData, q0, qpos_adr, n: int):
    """(wall, CPU) time of ``n`` physics steps in one mj_step call [s]."""
    mujoco.mj_resetData(model, data)
    data.qpos[qpos_adr] = q0
    return benchmark.timed(lambda: mujoco.mj_step(model, data, nstep=n))


def _ticks(model: mujoco.MjModel, data: mujoco.MjData, q0, qpos_adr, n: int, sub: int):
    """(wall, CPU) time of ``n`` physics steps as ``n / sub`` mj_step calls of ``sub`` steps."""
    mujoco.mj_resetData(model, data)
    data.qpos[qpos_adr] = q0

    def run() -> None:
        step = mujoco.mj_step
        for _ in range(n // sub):
            step(model, data, sub)

    return benchmark.timed(run)


def _median(times) -> tuple[float, float]:
    """Median wall and median CPU time of ``(wall, cpu)`` pairs."""
    walls, cpus = zip(*times, strict=True)
    return float(np.median(walls)), float(np.median(cpus))


def _block_table(make_trial) -> None:
    trial = make_trial()
    t0 = time.perf_counter()
    with timing() as t:
        trial.run(0, np.random.default_rng(0))
    wall = time.perf_counter() - t0
    ticks = max(1, t.ticks)
    print(f"where the time goes (one timed trial: {wall:.3f} s wall, {t.ticks} ticks of 1 ms):")
    print(f"  {'block':<12} {'ms':>7} {'us/call':>8} {'us/tick':>8} {'share':>6}")
    rows = sorted(t.seconds.items(), key=lambda kv: -kv[1])
    rows += [("scheduler", t.run_s - sum(t.seconds.values())), ("outside loop", wall - t.run_s)]
    for name, s in rows:
        per_call = f"{1e6 * s / t.calls[name]:8.2f}" if name in t.calls else " " * 8
        print(
            f"  {name:<12} {1e3 * s:7.1f} {per_call} {1e6 * s / ticks:8.2f} {100 * s / wall:5.1f}%"
        )
    print("  (Servo is the JPC and the physics: mj_step over the tick's substeps, mj_kinematics)")


@cli.script(build_parser)
def main(a: argparse.Namespace) -> int:
    s = get_set(a.set_name)
    robot = load_robot()

    def make_trial() -> DrillingTrial:
        return DrillingTrial(
            robot, AdmittancePair(m=s.m, b=s.b), load_human(), load_material(), load_trial_config()
        )

    runs = []
    for _ in range(a.repeat):
        cli.checkpoint()
        trial = make_trial()
        w0, c0 = time.perf_counter(), time.process_time()
        outcome = trial.run(0, np.random.default_rng(0))
        runs.append((time.perf_counter() - w0, time.process_time() - c0))
    best, best_cpu = benchmark.best(runs)
    sim_s = float(outcome.log["t"][-1]) + trial.config.settle_s
    model = robot.mj_model
    data = mujoco.MjData(model)
    n = round(sim_s / model.opt.timestep)
    sub = trial.sim.substeps
    # The baselines are short: best of 5x as many runs, so that a moment of load on the machine
    # does not flatter the ratio.
    reps = range(5 * a.repeat)
    bare_runs = [_bare(model, data, trial.q_start, robot.qpos_adr, n) for _ in reps]
    bare, bare_cpu = benchmark.best(bare_runs)
    loop, loop_cpu = benchmark.best(
        _ticks(model, data, trial.q_start, robot.qpos_adr, n, sub) for _ in reps
    )
    print(
        f"trial of set {a.set_name}: {sim_s:.2f} s simulated in {best:.2f} s wall "
        f"-> real-time factor {sim_s / best:.1f}x (goal >= 25x)"
    )
    print(
        f"bare mj_step loop, same scene and time: {bare:.3f} s wall "
        f"-> real-time factor {sim_s / bare:.1f}x"
    )
    print(f"ratio trial / bare mj_step wall time: {best / bare:.1f} (goal <= 3)")
    med, med_cpu = _median(runs)
    bare_med, bare_med_cpu = _median(bare_runs)
    print(
        f"  medians over the runs (a loaded machine): trial {med:.3f} s, bare {bare_med:.3f} s, "
        f"ratio {med / bare_med:.2f} wall, {med_cpu / bare_med_cpu:.2f} CPU"
    )
    print(
        f"  the same in CPU time (other processes on the machine do not count): trial "
        f"{best_cpu:.3f} s, bare {bare_cpu:.3f} s, ratio {best_cpu / bare_cpu:.1f}"
    )
    print(
        f"second baseline, a Python loop of mj_step({sub} substeps) per 1 ms tick: {loop:.3f} s "
        f"wall -> ratio trial / tick loop {best / loop:.1f} (CPU time {best_cpu / loop_cpu:.1f})"
    )
    if a.blocks:
        _block_table(make_trial)
    rec_best = np.inf
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "trial_00.rrd"
        for _ in range(a.repeat):
            path.unlink(missing_ok=True)
            t0 = time.perf_counter()
            record_trial(TrialScene.of(trial), outcome, path, recording_id="bench")
            rec_best = min(rec_best, time.perf_counter() - t0)
        size_mb = path.stat().st_size / 1e6
    print(
        f"trial without recording: {best:.3f} s wall, with recording: {best + rec_best:.3f} s "
        f"(recording {rec_best:.3f} s = {100 * rec_best / best:.1f} % of the trial, goal <= 15 %; "
        f"{size_mb:.1f} MB .rrd)"
    )
    return 0


def check_set(a: argparse.Namespace) -> None:
    """The parameter set, read without the simulator."""
    get_set(a.set_name)


if __name__ == "__main__":
    cli.answer_early(main, check_set)

import mujoco
import numpy as np

from cobot_drill import load_robot
from cobot_drill.control.admittance import AdmittancePair
from cobot_drill.experiments.trial import DrillingTrial, load_trial_config
from cobot_drill.loop.scheduler import timing
from cobot_drill.recording import TrialScene, record_trial
from cobot_drill.world.human import load_human
from cobot_drill.world.workpiece import load_material

if __name__ == "__main__":
    cli.run(main)
