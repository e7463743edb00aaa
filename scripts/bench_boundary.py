"""Benchmark of the empirical stability boundary (issue: the whole map in <= 10 min on 2 cores):
the secant search of scripts/empirical_map.py at --masses masses x the paper's four corners,
its wall time against the budget, and, as the baseline measured in the same run, the time a grid
of the same episodes would take (--grid x --grid x 4 episodes at the search's own episodes/s).
Prints the ratio grid / search."""

# ruff: noqa: E402 (the heavy imports come after the command line is checked)
from __future__ import annotations

from cobot_drill.run.early import hold_signals

hold_signals(__name__)  # a signal while importing waits for cli.run

import argparse
import time

from cobot_drill.run import cli
from cobot_drill.run.backends import LocalBackend, cores

BUDGET_S = 600.0


def build_parser() -> cli.Parser:
    p = cli.Parser(__file__, __doc__)
    p.add_argument("--masses", type=cli.integer(1, 100), default=20, help="masses over 1..60 kg")
    p.add_argument("--grid", type=cli.integer(2, 200), default=40, help="baseline grid per axis")
    p.add_argument("--threads", type=cli.workers(), default=0, help="rollout threads")
    return p


@cli.script(build_parser)
def main(args: argparse.Namespace) -> int:
    n_thr = args.threads or cores()
    masses = tuple(float(m) for m in np.linspace(1.0, 60.0, args.masses))
    t0 = time.perf_counter()
    bm = boundary_map(masses, backend=LocalBackend(threads=n_thr), progress=cli.progress())
    wall = time.perf_counter() - t0
    s = bm.summary()
    eps = s["episodes"] / wall
    grid_s = args.grid**2 * len(bm.corners) / eps
    print(
        f"{s['points']} boundary points, {s['episodes']} episodes on {n_thr} thread(s): "
        f"{wall:.0f} s ({eps:.2f} episodes/s); {s['within_goal']}/{s['points']} within the goal"
    )
    print(f"budget {BUDGET_S:.0f} s: {'met' if wall <= BUDGET_S else 'NOT met'}")
    print(
        f"baseline, a {args.grid} x {args.grid} x {len(bm.corners)} grid at the same rate: "
        f"{grid_s:.0f} s; ratio grid / search = {grid_s / wall:.1f}"
    )
    return 0


if __name__ == "__main__":
    cli.answer_early(main)

import numpy as np

from cobot_drill.validation.empirical import boundary_map

if __name__ == "__main__":
    cli.run(main)
