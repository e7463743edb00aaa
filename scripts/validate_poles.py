"""Pole for pole: the dominant closed-loop mode of MuJoCo contact episodes beside the analysis of
the robot as simulated.

Points: the four corners of the paper's human bounds x m in --masses x three b around each
corner's boundary (b_min - 40, b_min, b_min + 40 N*s/m) at k_eq = --keq, and the soft case k_e = 0
(m = 0.5 kg, k_h = 401 N/m, b_h in {0, 41}; --no-soft drops it). Per point: the simulated growth
rate sigma [1/s] and frequency f [Hz] (fitted to the episode's response, 95 % interval) beside the
analysis' dominant pole; the goal |d sigma| <= 0.05 /s and |d f| <= 2 % at every point.
Writes DIR/poles.json (summary and every point) and DIR/poles.png (sigma against b, both) (DIR: a
new folder under runs/ unless --out; it appears only once complete).

--axes x,y,z,xyz (any directions named by their base axes): the Cartesian check instead, per
direction the contact episodes along it (the admittance along it, the orthogonal plane held, a
stiff face along it, the hand isotropic at the tip) beside the MIMO analysis (MimoLoop) linearised
where the feed force holds the tip; per point the goal above, per group of three b the boundary
(sigma's zero crossing) within 2 % of the analysis'; no soft case. Writes DIR/cartesian_poles.json
and DIR/cartesian_poles.png (ideal or physical joints: iiwa7, iiwa7_physical). --all-axes:
the admittance (m, b) on all three axes of that frame instead, none held.
Exit status: 0 done (every point within the goal), 3 done with points outside it, 2 bad input
(one line on stderr, nothing written), 1 failed, 130 interrupted.
"""

from __future__ import annotations

import os
import sys

try:
    import argparse
    import time

    from cobot_drill.control.spec import direction_of, load_controller_spec
    from cobot_drill.errors import ConfigError
    from cobot_drill.run import cli
    from cobot_drill.run.outputs import RunDir
except KeyboardInterrupt:  # Ctrl-C while starting (here, or in a worker process importing us)
    if __name__ == "__main__":
        print(f"{os.path.basename(__file__)}: interrupted while starting", file=sys.stderr)
    sys.exit(130)

#: Exit status when the run completed but some point misses the goal.
EXIT_OUTSIDE_GOAL = 3


def directions(text: str) -> tuple[str, ...]:
    """Converter of --axes: comma-separated direction names (x, y, z, xz, xyz, ...), distinct."""
    names = tuple(t.strip() for t in text.split(","))
    for n in names:
        try:
            direction_of(n)
        except ConfigError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    if len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(f"{text!r} names a direction twice")
    return names


def build_parser() -> cli.Parser:
    p = cli.Parser(__file__, __doc__)
    cli.add_robot_argument(p, "robot definition (scenarios/robots/) with the drilling scene")
    p.add_argument("--keq", type=cli.STIFFNESS, default=17000.0, help="k_eq [N/m]")
    p.add_argument(
        "--masses", type=cli.ADMITTANCE_MASS, nargs="+", default=[10.0, 20.0, 35.0, 50.0],
        help="admittance masses m [kg]",
    )  # fmt: skip
    p.add_argument("--no-soft", action="store_true", help="without the soft case k_e = 0")
    p.add_argument(
        "--axes", type=directions, default=None,
        help="the Cartesian check along these directions (e.g. x,y,z,xyz) instead",
    )  # fmt: skip
    p.add_argument(
        "--all-axes", action="store_true",
        help="with --axes: the admittance on every axis (M = m I, B = b I), none held",
    )  # fmt: skip
    cli.add_controller_argument(p)
    cli.add_runner_arguments(p, "local")
    p.add_argument("--out", type=cli.out_folder(), help="output folder (default: under runs/)")
    return p


@cli.script(build_parser)
def main(args: argparse.Namespace) -> int:
    check_drilling_robot(args.robot)  # the episodes need the drilling scene (bad input: exit 2)
    backend = cli.backend_of(args)
    spec = load_controller_spec(args.controller)  # the episodes' and the analysis' controller
    settings = EpisodeSettings(controller=spec)
    if args.axes:
        return cartesian(args, backend, settings)
    if args.all_axes:
        raise cli.UsageError("--all-axes goes with --axes (the Cartesian check)")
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
    print_points(cmp)
    print(
        f"{s['within_goal']}/{s['points']} points within |d sigma| <= 0.05 /s and |d f| <= 2 %; "
        f"max |d sigma| {s['max_abs_d_sigma_per_s']:.3f} /s, max |d f| "
        f"{s['max_abs_d_f_rel']:.2%} ({el:.0f} s)"
    )
    print(f"wrote {out / 'poles.json'} and {out / 'poles.png'}")
    return 0 if s["within_goal"] == s["points"] else EXIT_OUTSIDE_GOAL


def print_points(cmp) -> None:
    """The table: per point sigma and f of the episode and the analysis, and the goal."""
    print(f"{'point':<58} {'sigma sim':>10} {'sigma an.':>10} {'f sim':>7} {'f an.':>7}  goal")
    for c in cmp:
        lab = f"{c.point.group}, b={c.point.b:g}"
        print(
            f"{lab:<58} {c.episode.sigma_per_s:>+10.3f} {c.sigma_analytic:>+10.3f} "
            f"{c.episode.f_hz:>7.3f} {c.f_analytic_hz:>7.3f}  {'ok' if c.within_goal else 'MISS'}"
        )


def cartesian(args: argparse.Namespace, backend, settings) -> int:
    """The Cartesian check (--axes): run, write, print; the exit status."""
    spec = settings.controller
    robot = load_named_robot(args.robot)
    bounds = Bounds()
    k_e = args.keq - min(bounds.k_h_max, args.keq)
    if not k_e > 0:
        raise cli.UsageError(f"--keq {args.keq:g} leaves no board beyond the hand's "
                             f"{bounds.k_h_max:g} N/m (the episodes need one)")  # fmt: skip

    def factory(q):
        return sim_mimo_loop(robot, spec, k_e, bounds.k_h_max, 0.0, q0=q,
                             delay_samples=latency_samples(settings))  # fmt: skip

    with RunDir.create("validate_poles", args.out) as run:
        t0 = time.perf_counter()
        cmp = run_cartesian_poles(
            factory, args.robot, args.axes, args.keq, tuple(args.masses), settings, backend,
            bounds, progress=cli.progress(print), all_axes=args.all_axes,
        )  # fmt: skip
        record = {"robot": args.robot, "axes": list(args.axes), "all_axes": args.all_axes,
                  "k_eq_N_per_m": args.keq,
                  "masses_kg": list(args.masses), "backend": args.backend, "controller": spec,
                  "controller_file": toml_source(args.controller or "controller")}  # fmt: skip
        write_cartesian_poles(cmp, run.path, args.robot, record)
        el = time.perf_counter() - t0
        out = run.publish()
    cli.note_mujoco_warnings(run)
    s = cartesian_summary(cmp)
    print_points(cmp)
    for b in boundaries(cmp):
        print(f"boundary {b.group:<49} analysis {b.b_analysis:7.1f}, episodes {b.b_sim:7.1f} "
              f"N*s/m ({b.rel:+.2%})  {'ok' if b.within_goal else 'MISS'}")  # fmt: skip
    print(
        f"{s['within_goal']}/{s['points']} points within |d sigma| <= 0.05 /s and |d f| <= 2 %; "
        f"max |d sigma| {s['max_abs_d_sigma_per_s']:.3f} /s, max |d f| "
        f"{s['max_abs_d_f_rel']:.2%}; {s['boundaries_within_goal']}/{s['boundaries']} "
        f"boundaries within 2 % (max {s['max_abs_boundary_rel']:.2%}) ({el:.0f} s)"
    )
    print(f"wrote {out / 'cartesian_poles.json'} and {out / 'cartesian_poles.png'}")
    return 0 if met(cmp) else EXIT_OUTSIDE_GOAL


def check_files(args: argparse.Namespace) -> None:
    """The controller file, read without the simulator."""
    load_controller_spec(args.controller)


if __name__ == "__main__":
    # --help and bad options: answered before the simulator is imported
    cli.answer_early(main, check_files)

try:
    from cobot_drill.analysis.settings import Bounds
    from cobot_drill.config import toml_source
    from cobot_drill.experiments.episodes import EpisodeSettings
    from cobot_drill.model.robots import check_drilling_robot, load_named_robot
    from cobot_drill.report.cartesian import sim_mimo_loop
    from cobot_drill.validation.boundary import latency_samples
    from cobot_drill.validation.cartesian_poles import (
        boundaries,
        cartesian_summary,
        met,
        run_cartesian_poles,
        write_cartesian_poles,
    )
    from cobot_drill.validation.poles import run_poles, summary, write_poles
except KeyboardInterrupt:  # Ctrl-C while importing
    if __name__ == "__main__":
        print(f"{os.path.basename(__file__)}: interrupted while starting", file=sys.stderr)
    sys.exit(130)

if __name__ == "__main__":
    cli.run(main)
