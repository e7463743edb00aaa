"""Benchmark the default identification sweep: wall time, simulated seconds and real-time factor,
beside a bare mj_step loop of the same model in the same run."""

# ruff: noqa: E402 (the heavy imports come after the command line is checked)
from __future__ import annotations

from cobot_drill.run.early import hold_signals

hold_signals(__name__)  # a signal while importing waits for cli.run

import argparse
import time

from cobot_drill.run import cli


def bare_mj_step_rtf(seconds: float) -> tuple[float, float]:
    """Real-time factor and µs per 1 ms of a bare mj_step loop (no controller) of the scene."""
    robot = load_robot()
    m = robot.mj_model
    d = mujoco.MjData(m)
    d.qpos[robot.qpos_adr] = THETA_NOM
    n = round(seconds / m.opt.timestep)
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d)
    wall = time.perf_counter() - t0
    return seconds / wall, wall / seconds * 1e3


def build_parser() -> cli.Parser:
    p = cli.Parser(__file__, __doc__)
    p.add_argument("--workers", type=cli.workers(), default=0, help="processes")
    p.add_argument(
        "--bare-seconds",
        type=cli.real(0.1, 600.0, "s"),
        default=20.0,
        help="simulated s of the bare loop",
    )
    return p


@cli.script(build_parser)
def main(a: argparse.Namespace) -> int:
    cfg = SweepConfig(workers=a.workers)
    dyn = load_joint_dynamics()
    t0 = time.perf_counter()
    res = run_sweep(cfg, dyn, progress=cli.progress(print))
    wall = time.perf_counter() - t0
    rtf_bare, us_bare = bare_mj_step_rtf(a.bare_seconds)
    n_freq = sum(len(f.freqs_hz) for f in res.frf.values())
    print(
        f"sweep: {len(cfg.joints)} joints x {n_freq // len(cfg.joints)} frequencies "
        f"({cfg.fmin}-{cfg.fmax} Hz)"
    )
    print(f"  wall time        {wall:8.2f} s")
    print(f"  simulated        {res.sim_seconds:8.1f} s")
    print(f"  real-time factor {res.sim_seconds / wall:8.1f} x (all workers)")
    print(
        f"bare mj_step loop, 1 process, same model: real-time factor {rtf_bare:.1f} x "
        f"({us_bare:.1f} µs per simulated ms)"
    )
    return 0


if __name__ == "__main__":
    cli.answer_early(main)

import mujoco

from cobot_drill import THETA_NOM, load_robot
from cobot_drill.control.jpc import load_joint_dynamics
from cobot_drill.identification import SweepConfig, run_sweep

if __name__ == "__main__":
    cli.run(main)
