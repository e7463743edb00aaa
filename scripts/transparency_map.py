"""Parasitic-impedance cost map C(m, b) and allowable map (cost where robustly stable at k_eq).

C = Σ W(f) log10|ΔZ(j2πf)| / Σ W(f), |ΔZ| = 1/|G Y H| [N*s/m], f log-spaced over 0.01–30 Hz,
W = |5th-order Butterworth at 5 Hz| (paper section "Transparency"; its sum over Σ W: the weighted
mean, independent of the number of frequencies). Writes DIR/transparency_map.json, cost_map.png
and allowable_map.png, the paper's sets I-III and your own pairs (--pair M,B, repeatable) marked,
and prints a table of the sets and pairs: robustly stable at k_eq, the lowest robust b at their m,
the worst-case gain margin over the operator bounds, the cost C (DIR: a new folder under runs/
unless --out; it appears only once complete).
Exit status: 0 done, 2 bad input (one line on stderr, nothing written), 1 failed, 130 interrupted.
"""

# ruff: noqa: E402 (the heavy imports come after the command line is checked)
from __future__ import annotations

from cobot_drill.run.early import hold_signals

hold_signals(__name__)  # a signal while importing waits for cli.run

import argparse
import json

from cobot_drill.analysis.settings import load_analysis_config
from cobot_drill.run import cli
from cobot_drill.run.outputs import RunDir


def build_parser() -> cli.Parser:
    p = cli.Parser(__file__, __doc__)
    p.add_argument(
        "--keq", type=cli.STIFFNESS, default=17000.0, help="k_eq [N/m] of the allowable map"
    )
    cli.add_map_arguments(p)
    return p


@cli.script(build_parser)
def main(args: argparse.Namespace) -> int:
    config, plant, grid = map_inputs(args)
    with RunDir.create("transparency_map", args.out) as run:
        run_transparency_map(plant, args.keq, grid, config, run.path, pairs=pairs_of(args.pair))
        doc = json.loads((run.path / "transparency_map.json").read_text())
        out = run.publish()
    d = config.discrete  # the robot as simulated: allowable where its sampled loop is stable
    loops = (
        f"loop sampled at {d.fs_hz:g} Hz" if isinstance(plant, SimAnalysis) else "continuous loop"
    )
    head = f"{plant_title(plant)}; {loops}"
    print(
        pair_table(
            doc,
            f"{head}\nsets and own pairs at k_eq = {args.keq:g} N/m, over the operator bounds "
            "(GM worst: the smallest gain margin over them):",
        )
    )
    print(f"wrote {out / 'transparency_map.json'}")
    return 0


def check_files(args: argparse.Namespace) -> None:
    """The input files read without the simulator: the analysis settings and the controller (and
    the robot's name)."""
    load_analysis_config(args.config, controller=args.controller)
    cli.check_robot_name(args.robot, option="--robot")


if __name__ == "__main__":
    cli.answer_early(main, check_files)

from cobot_drill.report.maps import (
    SimAnalysis,
    map_inputs,
    pair_table,
    pairs_of,
    plant_title,
    run_transparency_map,
)

if __name__ == "__main__":
    cli.run(main)
