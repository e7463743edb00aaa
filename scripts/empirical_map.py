"""Empirical stability boundary: b_min(m) per corner found by MuJoCo contact episodes.

For each admittance mass (--m-min .. --m-max, --n-m values) and corner (m_eq, b_eq) of the human
bounds (--config's [bounds], or --corner), a secant search on the zero crossing of the episodes'
fitted growth rate σ(b) finds the lowest stable damping
(cobot_drill.validation.empirical.boundary_map: a few contact-stability episodes per point - the
bit preloaded on the board, a small force pulse), drawn beside the
analysis of the robot as the episodes run it (the goal: within 2 % or 10 N·s/m) and the paper's
G, continuous and sampled. --latency-ms adds command latency (FRI path) to the episodes and, in
whole controller samples, to the analysis. --config sets the bounds (the corners, k_h_max) and the
sampled loop's extra delay ([sampled] delay_samples: in the episodes as command latency, too);
--controller the controller of episodes and analysis alike. The paper's sets I-III and your own
pairs (--pair M,B, repeatable) are marked, and a table says for each whether it lies above the
simulated boundary at each corner (interpolated between the searched masses at its m).
Writes DIR/empirical_map.json and DIR/empirical_map.png (DIR: a new folder under runs/ unless
--out; it appears only once complete; MuJoCo's log, if it warned, goes into it too).
Exit status: 0 done, 2 bad input (one line on stderr, nothing written), 1 failed, 130 interrupted.
"""

# ruff: noqa: E402 (the heavy imports come after the command line is checked)
from __future__ import annotations

from cobot_drill.run.early import hold_signals

hold_signals(__name__)  # a signal while importing waits for cli.run

import argparse
import time

from cobot_drill.analysis.settings import load_analysis_config
from cobot_drill.errors import ConfigError
from cobot_drill.run import cli
from cobot_drill.run.outputs import RunDir
from cobot_drill.run.quantities import (
    COMMAND_LATENCY,
    DEFAULT_EPISODE_DURATION,
    EMPIRICAL_MASSES,
    EPISODE_DEFAULTS,
    FEED_FORCE,
    MIN_FIT_S,
)

# The simulator, the episodes and the plotting stack are imported at the end of this file, once
# the command line is checked (cli.answer_early): --help and bad input answer at once.

_EP = EPISODE_DEFAULTS


def build_parser() -> cli.Parser:
    p = cli.Parser(__file__, __doc__)
    p.add_argument("--keq", type=cli.STIFFNESS, default=17000.0, help="k_eq [N/m]")
    p.add_argument(
        "--corner",
        type=cli.vector(
            ("m_eq", cli.CORNER_MASS), ("b_eq", cli.CORNER_DAMPING), example="5,41", what="corner"
        ),
        action="append",
        default=None,
        help="corner m_eq,b_eq [kg, N*s/m], repeatable (default: the four of --config's bounds)",
    )
    cli.add_robot_argument(p, "arm whose drilling scene the episodes run")
    p.add_argument(
        "--m-min",
        type=cli.ADMITTANCE_MASS,
        default=EMPIRICAL_MASSES["m_min"],
        help="smallest mass [kg]",
    )
    p.add_argument(
        "--m-max",
        type=cli.ADMITTANCE_MASS,
        default=EMPIRICAL_MASSES["m_max"],
        help="largest mass [kg]",
    )
    p.add_argument(
        "--n-m",
        type=cli.integer(1, 100),
        default=EMPIRICAL_MASSES["n_m"],
        help="masses, evenly spaced",
    )
    p.add_argument(
        "--k-h-max", type=cli.real(0.0, 1e4, "N/m"), default=None,
        help="hand stiffness k_h [N/m] (default: --config's k_h_max, 401)",
    )  # fmt: skip
    p.add_argument(
        "--duration",
        type=DEFAULT_EPISODE_DURATION,
        default=_EP["duration_s"],
        help=f"episode length [s] (the pulse at {_EP['pulse_at_s']:g} s, {_EP['fit_delay_s']:g} s "
        f"delay, then at least {MIN_FIT_S:g} s to fit the mode: 3 periods at 2 Hz)",
    )
    p.add_argument("--preload", type=FEED_FORCE, default=_EP["preload_N"], help="feed force [N]")
    p.add_argument(
        "--latency-ms", type=COMMAND_LATENCY, default=0, help="extra command latency [ms]"
    )
    cli.add_runner_arguments(p, "local")
    p.add_argument(
        "--config", type=cli.scenario("analysis settings file"), default=None,
        help="analysis settings: [bounds] (the corners, k_h_max) and [sampled] delay_samples "
             "(extra delay, in the episodes too); a name of scenarios/ or your own file, with or "
             "without .toml (default analysis)",
    )  # fmt: skip
    cli.add_controller_argument(p)
    cli.add_pair_argument(p, "mark and compare with the simulated boundary")
    p.add_argument(
        "--out", type=cli.out_folder(), default=None, help="output folder (default: under runs/)"
    )
    return p


def check_masses(args: argparse.Namespace) -> None:
    """--m-min below --m-max (equal: one mass, --n-m 1)."""
    if args.m_min > args.m_max or (args.n_m > 1 and args.m_min == args.m_max):
        raise ConfigError(
            f"--m-min {args.m_min:g} kg must be below --m-max {args.m_max:g} kg (one mass: --n-m 1)"
        )


@cli.script(build_parser)
def main(args: argparse.Namespace) -> int:
    check_masses(args)
    check_drilling_robot(args.robot)  # the episodes need the drilling scene
    config = load_analysis_config(args.config, controller=args.controller)
    source = config_source(args.config, "analysis")
    masses = tuple(float(m) for m in np.linspace(args.m_min, args.m_max, args.n_m))
    corners = (
        tuple(Corner(m_eq=m, b_eq=b) for m, b in args.corner)
        if args.corner
        else corners_from_bounds(config.bounds)
    )
    k_h_max = config.bounds.k_h_max if args.k_h_max is None else args.k_h_max
    for c in corners:
        warn_beyond(f"corner {c.label} at k_eq = {args.keq:g} N/m",
                    config.bounds.outside(c.m_eq, c.b_eq, args.keq), source)  # fmt: skip
    # the controller's rate divides the 1 kHz joint rate: an extra sample is whole milliseconds
    extra_ms = round(config.sampled.delay_samples * 1e3 / config.controller.admittance_rate_hz)
    faults = FaultConfig(command=CommandFaults(latency_ms=args.latency_ms + extra_ms))
    settings = EpisodeSettings(
        duration_s=args.duration, preload_N=args.preload, faults=faults,
        controller=config.controller,
    )  # fmt: skip
    pairs = pairs_of(args.pair)
    record = {
        "robot": args.robot, "k_eq_N_per_m": args.keq, "k_h_max_N_per_m": k_h_max,
        "masses_kg": masses, "corners": [{"m_eq_kg": c.m_eq, "b_eq_N_s_per_m": c.b_eq}
                                         for c in corners],
        "episode": settings, "analysis_settings": source, "bounds": config.bounds,
        "sampled_extra_delay": config.sampled,
        "controller_file": config_source(args.controller, "controller"),
        "backend": args.backend, "workers": args.workers, "ray_address": args.ray_address,
        "pairs": {n: {"m_kg": s.m, "b_N_s_per_m": s.b} for n, s in pairs.items()},
    }  # fmt: skip
    backend = cli.backend_of(args)
    with RunDir.create("empirical_map", args.out) as run:
        t0 = time.perf_counter()
        bmap = boundary_map(
            masses, corners, args.keq, settings, backend, args.robot, k_h_max,
            progress=cli.progress(print),
        )  # fmt: skip
        el = time.perf_counter() - t0
        rep = write_empirical_map(bmap, run.path, pairs, record)
        out = run.publish()
    cli.note_mujoco_warnings(run)
    s = rep["summary"]
    med, big = (
        "n/a" if v is None else f"{v:.2f}"
        for v in (s["offset_median_N_s_per_m"], s["offset_max_abs_N_s_per_m"])
    )
    print(
        f"{s['within_goal']}/{s['points']} points within the goal of {bmap.reference} "
        f"({s['without_a_bracket']} without a bracket); offset median {med}, largest {big} N*s/m"
    )
    print(format_empirical_pair_table(
        {**rep["sets"], **rep["pairs"]},
        "sets and own pairs against the simulated boundary (b_sim interpolated at their m; "
        f"analysis: {bmap.reference}):",
    ))  # fmt: skip
    print(f"{s['episodes']} episodes in {el:.1f} s ({s['episodes'] / el:.1f} episodes/s)")
    print(f"wrote {out / 'empirical_map.json'}")
    return 0


def check_files(args: argparse.Namespace) -> None:
    """The input files read without the simulator: the analysis settings and the controller (after
    the masses)."""
    check_masses(args)
    load_analysis_config(args.config, controller=args.controller)


if __name__ == "__main__":
    cli.answer_early(main, check_files)

import numpy as np

from cobot_drill.analysis import Corner, corners_from_bounds
from cobot_drill.analysis.settings import warn_beyond
from cobot_drill.experiments.episodes import EpisodeSettings
from cobot_drill.model.robots import check_drilling_robot
from cobot_drill.report.maps import (
    config_source,
    format_empirical_pair_table,
    pairs_of,
    write_empirical_map,
)
from cobot_drill.validation.empirical import boundary_map
from cobot_drill.world.faults import CommandFaults, FaultConfig

if __name__ == "__main__":
    cli.run(main)
