"""Run the paper's parameter sets I, II, III and draw its two result figures.

Your own pairs (--pair M,B, repeatable) run beside the sets, with the same operator, workpiece and
seeds. Writes, into a new folder (default under runs/; it appears only once complete): one
sub-folder per set (set_I ...) and pair (pair_35_1100 ...) as run_drill.py, normalised_signals.png
(F_int, F_h, v, E_h vs normalised time per phase, mean ± std over the repetitions), bars.png (A_V
and ε, mean ± standard error; no spread with one trial), findings.json (the findings, the
prediction and the measured numbers of sets and pairs, configuration and provenance); prints the
prediction of each set and pair at the scenario's k_eq = k_e + k_h (robustly stable over the
operator bounds, lowest robust b, worst-case gain margin, cost), what the trials measured, and
whether each of the paper's findings comes out of the simulation (judged on sets I-III only).
The sets and pairs run side by side: repetition r of all of them is one batched loop (each trial
bit for bit what it is alone).

Exit status: 0 done, 2 bad input (one line on stderr, nothing written), 1 the run failed,
130 interrupted (the incomplete folder removed).
"""

# ruff: noqa: E402 (the heavy imports come after the command line is checked)
from __future__ import annotations

from cobot_drill.run.early import hold_signals

hold_signals(__name__)  # a signal while importing waits for cli.run

import argparse
import dataclasses
import time

from cobot_drill.analysis.settings import load_analysis_config
from cobot_drill.config import toml_source
from cobot_drill.control.parameter_sets import load_sets
from cobot_drill.control.spec import load_controller_spec
from cobot_drill.errors import ConfigError
from cobot_drill.run import cli
from cobot_drill.run.outputs import RunDir, to_jsonable
from cobot_drill.run.provenance import with_provenance

#: The paper's sets, in its order.
SETS = ("I", "II", "III")


def build_parser() -> cli.Parser:
    p = cli.Parser(__file__, __doc__)
    p.add_argument("--reps", type=cli.integer(1, 100), default=4, help="trials per set")
    p.add_argument("--seed", type=cli.seed(), default=0, help="random seed")
    p.add_argument("--out", type=cli.out_folder(), help="output folder (default: under runs/)")
    p.add_argument(
        "--human", type=cli.scenario("human scenario"), default="human",
        help="the operator: a name of scenarios/ or your own file",
    )  # fmt: skip
    p.add_argument(
        "--trial", type=cli.scenario("trial scenario"), default="trial",
        help="trial settings and safety limits: a name of scenarios/ or your own file",
    )  # fmt: skip
    p.add_argument(
        "--material", type=cli.material(), help="the workpiece (default: the trial settings')"
    )
    p.add_argument(
        "--controller", type=cli.scenario("controller file"), default="controller",
        help="the controller specification the trials and the prediction share",
    )  # fmt: skip
    p.add_argument(
        "--config", type=cli.scenario("analysis settings file"), default="analysis",
        help="analysis settings of the prediction (bounds, cost)",
    )  # fmt: skip
    cli.add_robot_argument(p, "the arm (scenarios/robots/; one with the drilling scene)")
    cli.add_pair_argument(p, "run beside the sets")
    return p


def prediction_table(predictions: dict, scenario) -> str:
    """Per set and pair and per model: this operator's verdict (dominant σ), robust over the
    operator bounds, the lowest robust b, the worst-case gain margin; and the cost C."""
    head = (f"prediction at the scenario's k_eq = k_e + k_h = {scenario.k_e:g} + "
            f"{scenario.k_h:g} = {scenario.k_eq:g} N/m, m_eq = {scenario.m_eq:g} kg, "
            f"b_eq = {scenario.b_eq:g} N·s/m (this operator; robust: over the operator "
            "bounds):")  # fmt: skip
    rows = [head, f"{'':10s} {'model':52s} {'this op.':>9s} {'σ [1/s]':>8s} {'robust':>7s} "
                  f"{'b_min':>8s} {'GM [dB]':>8s} {'cost C':>8s}"]  # fmt: skip
    for name, p in predictions.items():
        for k, v in enumerate(p.verdicts):
            bmin = "-" if v.b_min_robust is None else f"{v.b_min_robust:.1f}"
            cost = f"{p.cost:.2f}" if k == 0 else ""
            rows.append(f"{name if k == 0 else '':10s} {v.label:52s} "
                        f"{'stable' if v.stable else 'UNSTABLE':>9s} {v.sigma_per_s:+8.2f} "
                        f"{'yes' if v.robust else 'NO':>7s} {bmin:>8s} "
                        f"{v.worst_margin_db:+8.2f} {cost:>8s}")  # fmt: skip
    return "\n".join(rows)


def _folder(name: str, is_pair: bool) -> str:
    return "pair_" + name.replace(",", "_") if is_pair else f"set_{name}"


@cli.script(build_parser)
def main(a: argparse.Namespace) -> int:
    sets = load_sets()
    missing = [n for n in SETS if n not in sets]
    if missing:
        raise ConfigError(f"paper_sets.toml lacks the paper's set(s) {', '.join(missing)}")
    pairs = {n: p for n, p in pairs_of(a.pair).items() if n not in SETS}
    material, human, config, spec, robot = resolve_inputs(
        a.material, a.human, a.trial, a.controller, a.robot
    )
    analysis = load_analysis_config(a.config, controller=spec)
    scenario = scenario_of(human, material)
    k_eq = scenario.k_eq
    runs = {**{n: (sets[n], False) for n in SETS}, **{n: (p, True) for n, p in pairs.items()}}
    # The prediction of the scenario the trials run: this operator on this workpiece, robustly
    # over the bounds of --config, the controller's rate and filter (as run_drill.py).
    models = scenario_models(robot, spec, material.k_e, human.k_h, analysis.sampled.delay_samples)
    cost_plant = scenario_cost_plant(robot, spec)
    predictions = {
        n: predict_scenario(s.m, s.b, scenario, models, analysis,
                            bounds_source=toml_source(a.config), cost_plant=cost_plant)
        for n, (s, _) in runs.items()
    }  # fmt: skip
    files = {"human": toml_source(a.human), "trial": toml_source(a.trial),
             "material": a.material or config.material, "controller": toml_source(a.controller),
             "analysis": toml_source(a.config), "robot": robot.name}  # fmt: skip
    for line in predictions[SETS[0]].lines()[-1:]:
        if predictions[SETS[0]].outside:
            print(line)  # the warning that the scenario lies beyond the analysis' bounds
    with RunDir.create("compare_sets", a.out) as run:
        t0 = time.perf_counter()
        for name, (s, is_pair) in runs.items():
            print(f"{'pair' if is_pair else 'set'} {name}: m = {s.m:g} kg, b = {s.b:g} N·s/m")
        # every set and pair side by side, repetition r of all of them one batched loop (each
        # trial bit for bit what it is alone)
        plans = [
            SetPlan(n, AdmittancePair(m=s.m, b=s.b), human, a.seed) for n, (s, _) in runs.items()
        ]
        batch = run_sets(robot, plans, material, config, a.reps, cli.progress(print), spec)
        results = {}
        for (name, (_, is_pair)), r in zip(runs.items(), batch, strict=True):
            write_set(r, run.path / _folder(name, is_pair), extra={
                "prediction": predictions[name].to_dict(),
                "prediction_vs_trials": prediction_vs_trials(predictions[name], r),
            }, configuration={"files": files, "analysis": analysis})  # fmt: skip
            print(format_table(r))
            results[name] = r
        with run.path_for("normalised_signals.png") as tmp:
            plot_normalised_signals(list(results.values()), tmp)
        with run.path_for("bars.png") as tmp:
            plot_bars(list(results.values()), tmp)
        checks = check_findings({n: results[n] for n in SETS})
        measured = results_record(list(results.values()))
        doc = {
            "findings": [dataclasses.asdict(c) | {"verdict": c.verdict} for c in checks],
            "k_eq_N_per_m": k_eq,
            "prediction": {n: p.to_dict() for n, p in predictions.items()},
            "measured": measured,
            "folders": {n: _folder(n, p) for n, (_, p) in runs.items()},
        }
        record = {
            "robot": robot.name, "operator": human, "material": material, "trial": config,
            "controller": spec, "analysis": analysis, "files": files,
            "reps": a.reps, "seed": a.seed,
            "seeds": "trial r of every set and pair: numpy.random.default_rng([seed, r])",
            "sets": {n: {"m_kg": sets[n].m, "b_N_s_per_m": sets[n].b} for n in SETS},
            "pairs": {n: {"m_kg": p.m, "b_N_s_per_m": p.b} for n, p in pairs.items()},
        }  # fmt: skip
        run.write_json("findings.json", to_jsonable(with_provenance(doc, record)))
        out = run.publish()
    cli.note_mujoco_warnings(run)
    print(prediction_table(predictions, scenario))
    print(format_results_table(list(results.values()), "measured in the trials:"))
    print("paper findings (sets I-III):")
    for c in checks:
        print(f"  {c.line()}")
    print(f"wrote {out} ({time.perf_counter() - t0:.1f} s)")
    return 0


def check_files(a: argparse.Namespace) -> None:
    """The input files read without the simulator: the sets, the controller, the analysis, the
    material."""
    load_sets()
    load_analysis_config(a.config, controller=load_controller_spec(a.controller))
    if a.material is not None:
        cli.material_table(a.material)


if __name__ == "__main__":
    cli.answer_early(main, check_files)

from cobot_drill.analysis.assess import predict_scenario
from cobot_drill.control.admittance import AdmittancePair
from cobot_drill.experiments.api import resolve_inputs
from cobot_drill.experiments.session import SetPlan, run_sets
from cobot_drill.report.compare import (
    check_findings,
    format_results_table,
    plot_bars,
    plot_normalised_signals,
    results_record,
)
from cobot_drill.report.maps import pairs_of, scenario_cost_plant, scenario_models, scenario_of
from cobot_drill.report.sets import format_table, prediction_vs_trials, write_set

if __name__ == "__main__":
    cli.run(main)
