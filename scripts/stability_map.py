"""Stability map of the admittance-controlled drilling loop over (m, b) for one k_eq.

Per corner (m_eq, b_eq) of the human bounds (--config): the stable grid points and the boundary
b_min(m); the robust region (stable for every corner); the paper's sets I-III and your own pairs
(--pair M,B, repeatable) with their margins; the same for the loop sampled at the controller
rate; the smallest gain margin over the corners as a map.
Writes DIR/stability_map.json and PNG figures, the sets and pairs marked, and prints a table of
the sets and pairs: robustly stable, the lowest robust b at their m, the worst-case gain margin
over the operator bounds, the parasitic cost C (DIR: a new folder under runs/ unless --out; it
appears only once complete). Exit status: 0 done, 2 bad input (one line on stderr, nothing
written), 1 failed, 130 interrupted.
"""

# ruff: noqa: E402 (the heavy imports come after the command line is checked)
from __future__ import annotations

from cobot_drill.run.early import hold_signals

hold_signals(__name__)  # a signal while importing waits for cli.run

import argparse
import dataclasses
import json

from cobot_drill.analysis.settings import Sampling, load_analysis_config
from cobot_drill.control.spec import ADMITTANCE_METHODS
from cobot_drill.run import cli
from cobot_drill.run.outputs import RunDir
from cobot_drill.run.quantities import JPC_RATE_HZ


def build_parser() -> cli.Parser:
    p = cli.Parser(__file__, __doc__)
    p.add_argument("--keq", type=cli.STIFFNESS, default=17000.0, help="k_eq [N/m]")
    cli.add_map_arguments(p)
    p.add_argument(
        "--discrete",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="also the loop sampled at --fs (default on)",
    )
    p.add_argument(
        "--fs",
        type=cli.from_param(Sampling, "fs_hz", lo=10.0),
        help="controller rate [Hz] (default: config)",
    )
    p.add_argument(
        "--delay",
        type=cli.from_param(Sampling, "delay_samples"),
        help="extra samples (default: config)",
    )
    p.add_argument(
        "--admittance",
        type=cli.text("a method", ADMITTANCE_METHODS),
        help="discretisation of Y (default: config)",
    )
    p.add_argument(
        "--n-robust",
        type=cli.count_or_off(2, 200),
        default=40,
        help="robustness map points per axis",
    )
    return p


@cli.script(build_parser)
def main(args: argparse.Namespace) -> int:
    config, plant, grid = map_inputs(args)
    d = config.discrete  # the controller's sampled loop, overridden by the options given
    sampling = None
    if args.discrete:
        changes: dict = {}
        if args.fs is not None:
            changes |= {"fs_hz": args.fs, "ticks_per_sample": ticks_per_sample(args.fs)}
        if args.delay is not None:
            changes["delay_samples"] = args.delay
        if args.admittance is not None:
            changes["admittance_method"] = args.admittance
        sampling = dataclasses.replace(d, **changes)
    rgrid = None
    if args.n_robust:
        rgrid = MapGrid(
            args.m_max, args.b_max, args.n_robust, args.n_robust, args.m_min, args.b_min
        )
    with RunDir.create("stability_map", args.out) as run:
        run_stability_map(
            plant,
            args.keq,
            grid,
            config,
            run.path,
            sampling,
            rgrid,
            pairs=pairs_of(args.pair),
            record={"n_robust": args.n_robust},
        )
        doc = json.loads((run.path / "stability_map.json").read_text())
        out = run.publish()
    head = f"{plant_title(plant)}; {loops_title(sampling)}"
    print(
        pair_table(
            doc,
            f"{head}\nsets and own pairs at k_eq = {args.keq:g} N/m, over the operator bounds "
            "(GM worst: the smallest gain margin over them):",
        )
    )
    print(f"wrote {out / 'stability_map.json'}")
    return 0


def ticks_per_sample(fs_hz: float) -> int:
    """JPC ticks per sample at ``--fs`` [Hz] (the JPC runs at 1 kHz: a whole number of them)."""
    ticks = JPC_RATE_HZ / fs_hz
    if abs(ticks - round(ticks)) > 1e-9:
        raise cli.UsageError(
            f"argument --fs: {fs_hz:g} Hz is not {JPC_RATE_HZ} Hz divided by a whole number of "
            "JPC ticks (e.g. 1000, 500, 250, 200)"
        )
    return round(ticks)


def check_files(args: argparse.Namespace) -> None:
    """The input files read without the simulator: the analysis settings and the controller (and
    the robot's name, --fs)."""
    load_analysis_config(args.config, controller=args.controller)
    cli.check_robot_name(args.robot, option="--robot")
    if args.discrete and args.fs is not None:
        ticks_per_sample(args.fs)


if __name__ == "__main__":
    cli.answer_early(main, check_files)

from cobot_drill.analysis import MapGrid
from cobot_drill.report.maps import (
    loops_title,
    map_inputs,
    pair_table,
    pairs_of,
    plant_title,
    run_stability_map,
)

if __name__ == "__main__":
    cli.run(main)
