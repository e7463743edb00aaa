"""Stage 3: the drilling trials of sets I-III, the paper's findings, how robust each finding is
over operator variants, and the mechanism behind 'A_V larger for set III'."""

from __future__ import annotations

import dataclasses

from cobot_drill.experiments.session import SetResult, run_sets
from cobot_drill.experiments.variants import load_variants
from cobot_drill.report.compare import (
    FindingCheck,
    check_findings,
    plot_bars,
    plot_normalised_signals,
)
from cobot_drill.report.findings import (
    RobustnessRun,
    RobustnessStudy,
    Verdict,
    robustness_table,
    run_robustness,
    write_robustness,
)
from cobot_drill.report.mechanism import MechanismResult, run_mechanism, write_mechanism
from cobot_drill.report.sets import write_set
from cobot_drill.report.stages.common import Context, Figures, Row, Section, paper_experiment
from cobot_drill.run.backends import make_backend
from cobot_drill.run.outputs import write_json

TITLE = "drilling trials of sets I-III"


@dataclasses.dataclass(frozen=True)
class Result:
    sets: dict[str, SetResult]  # by the paper's set name
    findings: tuple[FindingCheck, ...]  # the paper's findings on these trials
    robustness: RobustnessRun  # the findings over operator variants x seeds
    verdicts: tuple[Verdict, ...]  # one per finding over the variants
    mechanism: MechanismResult


def compute(ctx: Context) -> Result:
    cfg = ctx.cfg
    human, trial_cfg, material, plans = paper_experiment(cfg.seed)
    batch = run_sets(ctx.robot, plans, material, trial_cfg, cfg.reps, ctx.progress)
    sets = {p.name: r for p, r in zip(plans, batch, strict=True)}  # each set as it is alone
    variants = load_variants()
    if cfg.robust_variants is not None:
        variants = variants[: cfg.robust_variants]
    backend = make_backend("process", 0)
    study = RobustnessStudy(variants, human, trial_cfg, material, cfg.robust_seeds, cfg.robust_reps)
    rob = run_robustness(study, backend)
    mech = run_mechanism(
        human, trial_cfg, material, seed=cfg.seed, reps=cfg.mechanism_reps, backend=backend
    )
    return Result(sets, tuple(check_findings(sets)), rob, robustness_table(rob)[1], mech)


def plot(res: Result, ctx: Context) -> Figures:
    tdir = ctx.out / "trials"
    for name, r in res.sets.items():
        write_set(r, tdir / f"set_{name}")
    plot_normalised_signals(list(res.sets.values()), tdir / "normalised_signals.png")
    plot_bars(list(res.sets.values()), tdir / "bars.png")
    write_json(tdir / "findings.json", {"findings": [dataclasses.asdict(c) for c in res.findings]})
    _, robust_png = write_robustness(res.robustness, tdir / "robustness")
    mech_png = write_mechanism(res.mechanism, tdir / "mechanism")
    several = ctx.cfg.reps > 1
    return {
        "signals": ctx.figure(
            tdir / "normalised_signals.png",
            "trials_normalised_signals.png",
            "F_int, F_h, v, E_h vs normalised time per phase ("
            + ("mean ± std over the reps" if several else "one trial per set")
            + "): the paper's time-plot Figure, with a scripted operator instead of a person.",
        ),
        "bars": ctx.figure(
            tdir / "bars.png",
            "trials_bars.png",
            "A_V and ε per set ("
            + ("mean ± standard error" if several else "one trial per set: no spread")
            + "): the paper's bar Figure.",
        ),
        "robustness": ctx.figure(
            robust_png,
            "findings_robustness.png",
            "Each finding's effect (a set's metric minus another's, 95 % interval) under each "
            "operator variant: right of the dashed line is the paper's direction.",
        ),
        "mechanism": ctx.figure(
            mech_png,
            "trials_mechanism.png",
            "A_V in penetration against the damping ratio ζ of the loop's dominant pole "
            "(analysis of the robot as simulated): the paper's mechanism for 'A_V larger for "
            "set III'.",
        ),
    }


def _known(quantity: str, verdicts: tuple[Verdict, ...]) -> str:
    """Why a finding may fail here: it is not robust over the operator variants."""
    known = ""
    for v in verdicts:
        if quantity.startswith(f"finding: {v.statement}") and v.verdict != "holds in all":
            known = (
                f"the finding {v.verdict.replace('holds in none', 'holds in no')} operator "
                "variant(s) (see 'finding robustness')"
            )
    return known


def section(res: Result, ctx: Context, figs: Figures) -> Section:
    cfg = ctx.cfg
    note = " (one trial per set: noisy)" if cfg.reps == 1 else ""
    rows = []
    for c in res.findings:
        q = f"finding: {c.finding}{note}"
        rows.append(Row(q, "holds", c.detail, "qualitative", c.holds, _known(q, res.verdicts)))
    n_var, n_seeds = len(res.robustness.variants), len(cfg.robust_seeds)
    runs = f"{n_var} operator variants x {n_seeds} seeds x {cfg.robust_reps} trials"
    for v in res.verdicts:
        where = f"; contradicted in {', '.join(v.contradicted_in)}" if v.contradicted_in else ""
        rows.append(
            Row(f"finding robustness: {v.statement}", "-", f"{v.verdict}{where}", runs, None)
        )
    mech = res.mechanism
    rows.append(
        Row(
            "mechanism: A_V rises as the loop's damping falls (b = 900, m = 10..65, set I)",
            "A_V larger for larger m",
            f"Spearman ρ(ζ, A_V) = {mech.rho:+.2f}",
            "ρ < 0",
            mech.holds,
        )
    )
    return Section(
        rows=tuple(rows),
        figures=(figs["signals"], figs["bars"]),
        beyond=(figs["robustness"], figs["mechanism"]),
    )
