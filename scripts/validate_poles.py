"""Pole for pole: the dominant closed-loop mode of MuJoCo contact episodes beside the analysis of
the robot as simulated.

Points: the four corners of the paper's human bounds x m in --masses x three b around each
corner's boundary (b_min - 40, b_min, b_min + 40 N*s/m) at k_eq = --keq, and the soft case k_e = 0
(m = 0.5 kg, k_h = 401 N/m, b_h in {0, 41}; --no-soft drops it). Per point: the simulated growth
rate sigma [1/s] and frequency f [Hz] (fitted to the episode's response, 95 % interval) beside the
analysis' dominant pole; the goal |d sigma| <= 0.05 /s and |d f| <= 2 % at every point.
Writes DIR/poles.json (summary and every point) and DIR/poles.png (sigma against b, both) (DIR: a
new folder under runs/ unless --out; it appears only once complete). Exit status: 0 done (every
point within the goal), 3 done with points outside it, 2 bad input (one line on stderr, nothing
written), 1 failed, 130 interrupted.
"""

from __future__ import annotations

import os
import sys

from cobot_drill.config import DEFAULT_ROBOT

try:
    import argparse
    import time

    from cobot_drill.control.spec import load_controller_spec
    from cobot_drill.run import cli
    from cobot_drill.run.outputs import RunDir
except KeyboardInterrupt:  # Ctrl-C while starting (here, or in a worker process importing us)
    if __name__ == "__main__":
        print(f"{os.path.basename(__file__)}: interrupted while starting", file=sys.stderr)
    sys.exit(130)

#: Exit status when the run completed but some point misses the goal.
EXIT_OUTSIDE_GOAL = 3


def build_parser() -> cli.Parser:
    p = cli.Parser(__file__, __doc__)
    p.add_argument(
        "--robot", type=cli.text("a robot name", cli.robot_names()), default=DEFAULT_ROBOT,
        help="robot definition (scenarios/robots/) with the drilling scene",
    )  # fmt: skip
    p.add_argument("--keq", type=cli.STIFFNESS, default=17000.0, help="k_eq [N/m]")
    p.add_argument(
        "--masses", type=cli.ADMITTANCE_MASS, nargs="+", default=[10.0, 20.0, 35.0, 50.0],
        help="admittance masses m [kg]",
    )  # fmt: skip
    p.add_argument("--no-soft", action="store_true", help="without the soft case k_e = 0")
    cli.add_controller_argument(p)
    cli.add_runner_arguments(p, "local")
    p.add_argument("--out", type=cli.out_folder(), help="output folder (default: under runs/)")
    return p


@cli.script(build_parser)
def main(args: argparse.Namespace) -> int:
    backend = cli.backend_of(args)
    spec = load_controller_spec(args.controller)  # the episodes' and the analysis' controller
    settings = EpisodeSettings(controller=spec)
    with RunDir.create("validate_poles", args.out) as run:
        t0 = time.perf_counter()
        cmp = run_poles(
            robot=args.robot, k_eq=args.keq, masses=tuple(args.masses), settings=settings,
            backend=backend, soft=not args.no_soft, progress=cli.progress(lambda *a: None),
        )  # fmt: skip
        record = {"robot": args.robot, "k_eq_N_per_m": args.keq, "masses_kg": list(args.masses),
                  "soft_case": not args.no_soft, "backend": args.backend, "controller": spec,
                  "controller_file": toml_source(args.controller or "controller")}  # fmt: skip
        write_poles(cmp, run.path, args.robot, record)
        el = time.perf_counter() - t0
        out = run.publish()
    cli.note_mujoco_warnings(run)
    s = summary(cmp)
    print(f"{'point':<58} {'sigma sim':>10} {'sigma an.':>10} {'f sim':>7} {'f an.':>7}  goal")
    for c in cmp:
        p = c.point
        lab = f"{p.group}, b={p.b:g}"
        print(
            f"{lab:<58} {c.episode.sigma_per_s:>+10.3f} {c.sigma_analytic:>+10.3f} "
            f"{c.episode.f_hz:>7.3f} {c.f_analytic_hz:>7.3f}  {'ok' if c.within_goal else 'MISS'}"
        )
    print(
        f"{s['within_goal']}/{s['points']} points within |d sigma| <= 0.05 /s and |d f| <= 2 %; "
        f"max |d sigma| {s['max_abs_d_sigma_per_s']:.3f} /s, max |d f| "
        f"{s['max_abs_d_f_rel']:.2%} ({el:.0f} s)"
    )
    print(f"wrote {out / 'poles.json'} and {out / 'poles.png'}")
    return 0 if s["within_goal"] == s["points"] else EXIT_OUTSIDE_GOAL


def check_files(args: argparse.Namespace) -> None:
    """The controller file, read without the simulator."""
    load_controller_spec(args.controller)


if __name__ == "__main__":
    # --help and bad options: answered before the simulator is imported
    cli.answer_early(main, check_files)

try:
    from cobot_drill.config import toml_source
    from cobot_drill.experiments.episodes import EpisodeSettings
    from cobot_drill.validation.poles import run_poles, summary, write_poles
except KeyboardInterrupt:  # Ctrl-C while importing
    if __name__ == "__main__":
        print(f"{os.path.basename(__file__)}: interrupted while starting", file=sys.stderr)
    sys.exit(130)

if __name__ == "__main__":
    cli.run(main)
