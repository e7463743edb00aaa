"""Parasitic-impedance cost map C(m, b) and allowable map (cost where robustly stable at k_eq).

C = Σ W(f) log10|ΔZ(j2πf)|, |ΔZ| = 1/|G Y H|, f log-spaced over 0.01–30 Hz, W = |5th-order
Butterworth at 5 Hz| (paper section "Transparency"). Writes DIR/transparency_map.json, cost_map.png
and allowable_map.png (DIR: a new folder under runs/ unless --out).
"""

from __future__ import annotations

import argparse
import sys

from cobot_drill.analysis import MapGrid, load_analysis_config
from cobot_drill.analysis.runs import resolve_plant, run_transparency_map
from cobot_drill.errors import CobotDrillError

_GRID = MapGrid()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--keq", type=float, default=17000.0, help="k_eq [N/m] of the allowable map")
    ap.add_argument("--robot", default="iiwa7", help="arm of scenarios/robots/ (default iiwa7)")
    ap.add_argument(
        "--plant", default=None,
        help="'paper', 'model' or an identification.json path (default: the robot's)",
    )  # fmt: skip
    ap.add_argument("--m-max", type=float, default=_GRID.m_max, help="largest m [kg]")
    ap.add_argument("--b-max", type=float, default=_GRID.b_max, help="largest b [N*s/m]")
    ap.add_argument("--n-m", type=int, default=_GRID.n_m, help="number of m values")
    ap.add_argument("--n-b", type=int, default=_GRID.n_b, help="number of b values")
    ap.add_argument("--m-min", type=float, default=None, help="smallest m [kg] (default m_max/n_m)")
    ap.add_argument("--b-min", type=float, default=None, help="smallest b (default b_max/n_b)")
    ap.add_argument("--config", default=None, help="analysis settings TOML (default analysis.toml)")
    ap.add_argument("--out", default=None, help="output folder (new; default under runs/)")
    args = ap.parse_args(argv)
    try:
        config = load_analysis_config(args.config)
        plant = resolve_plant(args.robot, args.plant)
        grid = MapGrid(args.m_max, args.b_max, args.n_m, args.n_b, args.m_min, args.b_min)
        out = run_transparency_map(plant, args.keq, grid, config, args.out)
    except (CobotDrillError, ValueError) as exc:
        print(f"transparency_map.py: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {out / 'transparency_map.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
