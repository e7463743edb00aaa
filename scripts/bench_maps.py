"""Benchmark: a straightforward python-control per-point loop vs the vectorised stability map.

On the same sub-grid and corners, in the same run: per point, build T(s) = G Y/(1 + G Y H Z_eq)
with python-control (``Loop.closed_loop``) and test its poles; then the batched Routh-Hurwitz
map. Checks point-by-point agreement, prints both times, the speed-up ratio, and the time of the
full 200 x 200 x 4 map.
Exit status 1 if any point disagrees.
"""

# ruff: noqa: E402 (the heavy imports come after the command line is checked)
from __future__ import annotations

from cobot_drill.run.early import hold_signals

hold_signals(__name__)  # a signal while importing waits for cli.run

import argparse
import time

from cobot_drill.run import cli


def build_parser() -> cli.Parser:
    p = cli.Parser(__file__, __doc__)
    p.add_argument("--keq", type=cli.STIFFNESS, default=17000.0, help="k_eq [N/m]")
    p.add_argument(
        "--n",
        type=cli.integer(2, 100),
        default=20,
        help="sub-grid points per axis (python-control)",
    )
    return p


def closed_loop(plant, m: float, b: float, corner, k_eq: float) -> control.TransferFunction:
    """T(s) of one point, built afresh (the per-point baseline)."""
    return Loop(plant, corner, k_eq).closed_loop(m, b)


@cli.script(build_parser)
def main(args: argparse.Namespace) -> int:
    plant = paper_plant()
    corners = corners_from_bounds()
    sub = MapGrid(n_m=args.n, n_b=args.n)
    t0 = time.perf_counter()
    ref = np.array(
        [
            [
                [
                    bool(np.all(control.poles(closed_loop(plant, m, b, c, args.keq)).real < 0))
                    for b in sub.b
                ]
                for m in sub.m
            ]
            for c in corners
        ]
    )
    t_ref = time.perf_counter() - t0
    t0 = time.perf_counter()
    smap = vector_map(ScalarLoop(plant), args.keq, sub, corners)
    t_vec = time.perf_counter() - t0
    got = np.array([cm.stable for cm in smap.corners])
    n_pts = ref.size
    n_bad = int(np.sum(ref != got))
    t0 = time.perf_counter()
    vector_map(ScalarLoop(plant), args.keq, MapGrid(), corners)
    t_full = time.perf_counter() - t0
    print(f"sub-grid {args.n} x {args.n} x {len(corners)} corners = {n_pts} points")
    print(f"python-control per point: {t_ref:.3f} s ({1e3 * t_ref / n_pts:.2f} ms/point)")
    print(f"vectorised:               {t_vec * 1e3:.2f} ms")
    print(f"speed-up:                 {t_ref / t_vec:.0f}x")
    print(f"disagreeing points:       {n_bad} of {n_pts}")
    print(f"full 200 x 200 x 4 map:   {t_full:.3f} s (python-control estimate "
          f"{t_ref / n_pts * 160000 / 60:.1f} min)")  # fmt: skip
    return 0 if n_bad == 0 else 1


if __name__ == "__main__":
    cli.answer_early(main)

import control
import numpy as np

from cobot_drill.analysis import Loop, MapGrid, ScalarLoop, corners_from_bounds, paper_plant
from cobot_drill.analysis import model_stability_map as vector_map

if __name__ == "__main__":
    cli.run(main)
