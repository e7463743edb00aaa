"""How robust each of the paper's findings is, and the mechanism behind "A_V larger for III".

Runs sets I-III (--reps trials each) for every operator variant of --variants
(scenarios/operator_variants.toml: push force, reaction delay, driving plan, pecking and its
tolerance, the display) and every seed 0..--seeds-1 through the project's parallel runner
(--backend, --workers), and writes the effect size of each finding per variant with its 95 %
confidence interval and a verdict per finding (holds in all / some / none):
robustness.json, robustness.md, robustness.png. Then (unless --no-mechanism) the mechanism check:
A_V of the trials at b = 900 N·s/m, m in {10, 20, 35, 50, 65} kg, and the sets I-III, against the
damping ratio of the loop's dominant pole from the analysis of the robot as simulated, with
Spearman's rank correlation: mechanism.json, mechanism.png. Prints the verdicts, the correlation
and the timings. Output: a new folder (default under runs/), which appears only once complete.

Exit status: 0 done, 2 bad input (one line on stderr, nothing written), 1 the run failed,
130 interrupted (the incomplete folder removed).
"""

# ruff: noqa: E402 (the heavy imports come after the command line is checked)
from __future__ import annotations

from cobot_drill.run.early import hold_signals

hold_signals(__name__)  # a signal while importing waits for cli.run

import argparse
import time

from cobot_drill.config import load_toml, toml_source
from cobot_drill.control.spec import load_controller_spec
from cobot_drill.run import cli
from cobot_drill.run.outputs import RunDir


def build_parser() -> cli.Parser:
    p = cli.Parser(__file__, __doc__)
    p.add_argument("--seeds", type=cli.integer(1, 20), default=3, help="seeds 0..N-1")
    p.add_argument("--reps", type=cli.integer(2, 20), default=4, help="trials per set and seed")
    p.add_argument(
        "--variants",
        type=cli.scenario("variants file"),
        default="operator_variants",
        help="operator variants file",
    )
    p.add_argument(
        "--only",
        type=cli.text("a variant name"),
        action="append",
        default=None,
        help="run only this variant (repeatable)",
    )
    p.add_argument(
        "--human", type=cli.scenario("human scenario"), default="human", help="human scenario"
    )
    p.add_argument(
        "--trial", type=cli.scenario("trial scenario"), default="trial", help="trial scenario"
    )
    p.add_argument("--no-mechanism", action="store_true", help="skip the mechanism check")
    cli.add_runner_arguments(p, "process", "threads/processes")
    cli.add_controller_argument(p)
    p.add_argument("--out", type=cli.out_folder(), help="output folder (default: under runs/)")
    return p


@cli.script(build_parser)
def main(a: argparse.Namespace) -> int:
    human = load_human(a.human)
    config = load_trial_config(a.trial)
    material = load_material(config.material)
    variants = load_variants(a.variants, human, config)
    if a.only:
        check_only([v.name for v in variants], a.only)
        variants = tuple(v for v in variants if v.name in a.only)
    backend = cli.backend_of(a)
    spec = load_controller_spec(a.controller)  # the trials' and the mechanism's analysis'
    seeds = tuple(range(a.seeds))
    n_trials = len(variants) * 3 * len(seeds) * a.reps
    with RunDir.create("findings_robustness", a.out) as run:
        t0 = time.perf_counter()
        print(
            f"{len(variants)} variants x {len(seeds)} seeds x 3 sets x {a.reps} trials = "
            f"{n_trials} trials on the {backend.name} backend"
        )

        def every_ninth(i: int, n: int) -> None:
            if i % 9 == 0 or i == n:
                print(f"  {i}/{n} sets done ({time.perf_counter() - t0:.0f} s)", flush=True)

        study = RobustnessStudy(variants, human, config, material, seeds, a.reps, controller=spec)
        rob = run_robustness(study, backend, cli.progress(every_ninth))
        record = {"operator": human, "trial": config, "material": material,
                  "variants_file": a.variants, "seeds": seeds, "reps": a.reps,
                  "backend": a.backend, "workers": a.workers, "controller": spec,
                  "controller_file": toml_source(a.controller or "controller")}  # fmt: skip
        verdicts, _ = write_robustness(rob, run.path, record)
        print(f"robustness: {n_trials} trials in {rob.wall_s:.1f} s wall")
        mech = None
        if not a.no_mechanism:
            mech = run_mechanism(
                human, config, material, seed=0, reps=a.reps, backend=backend, controller=spec
            )
            write_mechanism(mech, run.path, record)
            print(f"mechanism: {len(mech.points) * a.reps} trials in {mech.wall_s:.1f} s wall")
        out = run.publish()
    cli.note_mujoco_warnings(run)
    print("verdicts:")
    for line in format_verdicts(verdicts).splitlines():
        print(f"  {line}")
    if mech is not None:
        print(
            f"mechanism: Spearman ρ(ζ, A_V) = {mech.rho:+.2f} (p = {mech.p_value:.3f}; A_V_rms "
            f"{mech.rho_rms:+.2f}, broadband {mech.rho_broadband:+.2f}, per trial "
            f"{mech.rho_trials:+.2f}): A_V {'rises' if mech.holds else 'does not rise'} as the "
            "damping falls"
        )
        for p in sorted(mech.points, key=lambda p: p.zeta):
            print(
                f"  {p.label:<22} ζ = {p.zeta:.3f} ({p.f_hz:.2f} Hz)  A_V = "
                f"{1e3 * p.mean_A_V:.3f} ± {1e3 * p.se_A_V:.3f} mm/s"
            )
    print(f"wrote {out} ({time.perf_counter() - t0:.1f} s in all)")
    return 0


def check_only(names: list[str], only: list[str]) -> None:
    """Every ``--only`` one of the variants' ``names`` (their file's tables, in order)."""
    unknown = [n for n in only if n not in names]
    if unknown:
        raise cli.UsageError(f"unknown variant {unknown[0]!r}; valid: {', '.join(names)}")


def check_files(a: argparse.Namespace) -> None:
    """The controller file and ``--only`` (the variants file's tables), read without the
    simulator."""
    load_controller_spec(a.controller)
    if a.only:
        check_only(list(load_toml(a.variants)), a.only)


if __name__ == "__main__":
    cli.answer_early(main, check_files)

from cobot_drill.experiments.trial import load_trial_config
from cobot_drill.experiments.variants import load_variants
from cobot_drill.report.findings import (
    RobustnessStudy,
    format_verdicts,
    run_robustness,
    write_robustness,
)
from cobot_drill.report.mechanism import run_mechanism, write_mechanism
from cobot_drill.world.human import load_human
from cobot_drill.world.workpiece import load_material

if __name__ == "__main__":
    cli.run(main)
