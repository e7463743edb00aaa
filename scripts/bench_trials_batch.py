"""Benchmark batched trials: B trials of one set through one loop, beside a bare mj_step loop of B
elements of the same scene, in the same run (issue 25, item 2).

For every B of --batches (default 1, 8, 32): B trials of --set (seeds 0..B-1, hole 0, a fresh
batch object each repeat) run as one TrialBatch; then B MjData of the same scene step with zero
torque, one mj_step call of all substeps each, for the same simulated time per element. Prints
the wall time per simulated trial-second of both and their ratio (goal at B = 32: <= 1.5), the
same in CPU time (immune to other processes), and the machine's load average (other sessions
share its cores). Times: the best of --repeat runs (the bare loop's: of three times as many).
``--blocks`` also prints, from a separate timed run at the largest B, each block's time per arm
and 1 ms tick. The arms' physics steps on COBOT_DRILL_PHYSICS_THREADS threads (default: the
cores; the bare loop on one).
"""

# ruff: noqa: E402 (the heavy imports come after the command line is checked)
from __future__ import annotations

from cobot_drill.run.early import hold_signals

hold_signals(__name__)  # a signal while importing waits for cli.run

import argparse
import os

from cobot_drill.control.parameter_sets import get_set
from cobot_drill.run import benchmark, cli

#: The largest batch the benchmark runs (memory: about 10 MB per trial).
MAX_BATCH = 128


def _batches(text: str) -> tuple[int, ...]:
    """``--batches``: comma-separated batch sizes, each 1 .. MAX_BATCH."""
    try:
        out = tuple(int(t) for t in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a comma-separated list of integers (e.g. 1,8,32)"
        ) from None
    if not out or any(not 1 <= b <= MAX_BATCH for b in out):
        raise argparse.ArgumentTypeError(f"batch sizes must be 1 .. {MAX_BATCH}, got {text!r}")
    return out


def build_parser() -> cli.Parser:
    p = cli.Parser(__file__, __doc__)
    p.add_argument(
        "--set", dest="set_name", type=cli.text("a set name"), default="II",
        help="parameter set of the paper: I, II or III",
    )  # fmt: skip
    p.add_argument(
        "--batches", type=_batches, default=(1, 8, 32), help="batch sizes B (comma-separated)"
    )
    p.add_argument("--repeat", type=cli.integer(1, 50), default=1, help="timed runs, best kept")
    p.add_argument("--blocks", action="store_true", help="also print the time per block")
    cli.add_robot_argument(p, "the arm (scenarios/robots/; one with the drilling scene)")
    return p


def _bare(model, datas, q0, qpos_adr, steps: list[int]) -> tuple[float, float]:
    """(wall, CPU) time of element i stepping ``steps[i]`` physics steps in one mj_step call."""
    for d in datas:
        mujoco.mj_resetData(model, d)
        d.qpos[qpos_adr] = q0

    def run() -> None:
        for d, n in zip(datas, steps, strict=True):
            mujoco.mj_step(model, d, nstep=n)

    return benchmark.timed(run)


@cli.script(build_parser)
def main(a: argparse.Namespace) -> int:
    s = get_set(a.set_name)
    check_drilling_robot(a.robot)  # the trials need the drilling scene (bad input: exit 2)
    robot = load_named_robot(a.robot)
    human, material, cfg = load_human(), load_material(), load_trial_config()
    pair = AdmittancePair(m=s.m, b=s.b)
    load = os.getloadavg()
    print(
        f"set {a.set_name} (m = {s.m:g} kg, b = {s.b:g} N*s/m) on {robot.name}; load average "
        f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f} on {os.cpu_count()} cores"
    )
    print(
        f"  {'B':>3} {'trial-s':>8} {'batch s':>8} {'bare s':>7} {'us/trial-ms':>11} "
        f"{'bare us':>8} {'ratio':>6} {'CPU ratio':>9}"
    )
    model = robot.mj_model
    for B in a.batches:
        runs = []
        for _ in range(a.repeat):
            cli.checkpoint()
            batch = TrialBatch(robot, [pair] * B, [human] * B, [material] * B, cfg)
            rngs = [np.random.default_rng([seed, 0]) for seed in range(B)]
            outcomes = []
            runs.append(
                benchmark.timed(
                    lambda b=batch, r=rngs, o=outcomes, h=[0] * B: o.extend(b.run_all(h, r))
                )
            )
        wall, cpu = benchmark.best(runs)
        sim_s = [float(o.log["t"][-1]) + cfg.settle_s for o in outcomes]
        steps = [round(t / model.opt.timestep) for t in sim_s]
        datas = [mujoco.MjData(model) for _ in range(B)]
        q0 = batch.q_start
        bare, bare_cpu = benchmark.best(
            _bare(model, datas, q0, robot.qpos_adr, steps) for _ in range(3 * a.repeat)
        )
        total_ms = 1e3 * sum(sim_s)
        print(
            f"  {B:3d} {sum(sim_s):8.1f} {wall:8.2f} {bare:7.2f} {1e6 * wall / total_ms:11.2f} "
            f"{1e6 * bare / total_ms:8.2f} {wall / bare:6.2f} {cpu / bare_cpu:9.2f}"
        )
    print(
        "  (us/trial-ms: wall time per simulated trial-millisecond; ratio: batch / bare mj_step "
        "wall time, goal <= 1.5 at B = 32)"
    )
    if a.blocks:
        B = max(a.batches)
        batch = TrialBatch(robot, [pair] * B, [human] * B, [material] * B, cfg)
        with timing() as t:
            outcomes = batch.run_all([0] * B, [np.random.default_rng([s, 0]) for s in range(B)])
        arm_ms = 1e3 * sum(float(o.log["t"][-1]) + cfg.settle_s for o in outcomes)
        print(f"where the time goes at B = {B} (one timed run; us per arm and 1 ms tick):")
        rows = sorted(t.seconds.items(), key=lambda kv: -kv[1])
        for name, sec in [*rows, ("scheduler", t.run_s - sum(t.seconds.values()))]:
            print(f"  {name:<20} {1e6 * sec / arm_ms:6.2f}")
    return 0


if __name__ == "__main__":  # the parameter set read without the simulator
    cli.answer_early(main, lambda a: get_set(a.set_name))

import mujoco
import numpy as np

from cobot_drill.control.admittance import AdmittancePair
from cobot_drill.experiments.trial import TrialBatch, load_trial_config
from cobot_drill.loop.scheduler import timing
from cobot_drill.model.robots import check_drilling_robot, load_named_robot
from cobot_drill.world.human import load_human
from cobot_drill.world.workpiece import load_material

if __name__ == "__main__":
    cli.run(main)
