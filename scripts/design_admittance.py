"""Design the admittance: the pair (m, b) with the lowest parasitic cost C whose worst-case gain
margin over the human and workpiece bounds meets a required margin (issue 18).

The loop model is the robot as simulated (--model sim: the multibody arm, tool and hand sampled as
the controller runs, with --delay samples of extra latency), the paper's analysis (--model paper:
its G, continuous) or the paper's G sampled (--model paper-sampled). The controller (rate, force
filter H, discretisation of Y) is the one file --controller that the trials and maps run too
(--rate overrides its rate); --delay defaults to [sampled] delay_samples of --config; design.json
records the controller and the sampling actually used. The uncertainty box is m_eq in
[0, --m-h-max], b_eq in [0, --b-h-max], k_eq in [--k-eq-min, --k-eq-max] (defaults: the [bounds]
of analysis.toml). The margin is a number [dB], or the name of a parameter set of
scenarios/paper_sets.toml (default II: no loss of robustness against set II). Prints the
recommendation, its worst case (and whether the paper's corners are the worst), the sets I-III
on the map; --drive-margin also checks a two-mode schedule (a transparent driving mode with that
margin, the recommendation in contact) for switching stability.
Writes DIR/design.json and DIR/design.png (DIR: a new folder under runs/ unless --out; it
appears only once complete). Exit status: 0 done, 2 bad input (one line on stderr, nothing
written), 1 failed (e.g. no pair of the range meets the margin), 130 interrupted.
"""

# ruff: noqa: E402 (the heavy imports come after the command line is checked)
from __future__ import annotations

from cobot_drill.run.early import hold_signals

hold_signals(__name__)  # a signal while importing waits for cli.run

import argparse
import dataclasses
import re
import time

from cobot_drill.analysis.settings import Bounds, FilterSettings, Sampling, load_analysis_config
from cobot_drill.config import DEFAULT_ROBOT, toml_source
from cobot_drill.control.parameter_sets import load_sets
from cobot_drill.control.spec import ControllerSpec
from cobot_drill.run import cli
from cobot_drill.run.backends import cores
from cobot_drill.run.outputs import RunDir
from cobot_drill.run.provenance import with_provenance
from cobot_drill.run.quantities import REQUIRED_MARGIN

# The analysis and the plotting stack are imported at the end of this file, once the command
# line is checked (cli.answer_early): --help and bad input answer at once.

MODELS = ("sim", "paper", "paper-sampled")


class Margin:
    """``--margin``: a number of dB in [0, CAP_DB), or a parameter set's name (its own worst-case
    margin under the same model: no loss of robustness against it)."""

    bounds = f"a number in {REQUIRED_MARGIN.bounds} or a parameter set's name (e.g. II)"

    def __call__(self, text: str) -> float | str:
        t = text.strip()
        if re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", t) and t.lower() not in ("nan", "inf"):
            return t
        return REQUIRED_MARGIN(t)


def build_parser() -> cli.Parser:
    p = cli.Parser(__file__, __doc__)
    p.add_argument("--model", type=cli.text("a loop model", MODELS), default="sim",
                   help="loop model")  # fmt: skip
    p.add_argument("--margin", type=Margin(), default="II",
                   help="required worst-case gain margin [dB] or a set's name")  # fmt: skip
    p.add_argument("--m-h-max", type=cli.CORNER_MASS, help="m_eq bound [kg] (default: config)")
    p.add_argument("--b-h-max", type=cli.CORNER_DAMPING,
                   help="b_eq bound [N*s/m] (default: config)")  # fmt: skip
    p.add_argument("--k-eq-min", type=cli.STIFFNESS, help="k_eq low [N/m] (default: config)")
    p.add_argument("--k-eq-max", type=cli.STIFFNESS, help="k_eq high [N/m] (default: config)")
    cli.add_controller_argument(p)
    p.add_argument("--rate", type=cli.from_param(ControllerSpec, "admittance_rate_hz"),
                   help="controller rate [Hz] (default: --controller's)")  # fmt: skip
    p.add_argument("--delay", type=cli.from_param(Sampling, "delay_samples"),
                   help="extra latency [samples] (default: --config's [sampled])")  # fmt: skip
    p.add_argument("--m-min", type=cli.ADMITTANCE_MASS, default=1.0, help="lightest m [kg]")
    p.add_argument("--m-max", type=cli.ADMITTANCE_MASS, default=60.0, help="heaviest m [kg]")
    p.add_argument("--b-min", type=cli.ADMITTANCE_DAMPING, default=10.0, help="lowest b [N*s/m]")
    p.add_argument("--b-max", type=cli.ADMITTANCE_DAMPING, default=1600.0, help="highest b [N*s/m]")
    p.add_argument("--n-rays", type=cli.integer(5, 200), default=41, help="rays b/m of the map")
    p.add_argument("--n-masses", type=cli.integer(5, 400), default=41, help="masses per ray")
    p.add_argument("--drive-margin", type=REQUIRED_MARGIN,
                   help="also check a two-mode schedule: driving mode margin [dB]")  # fmt: skip
    p.add_argument("--config", type=cli.scenario("analysis settings file"),
                   help="analysis settings TOML (default analysis.toml)")  # fmt: skip
    p.add_argument("--workers", type=cli.workers(), default=0, help="threads (0: all cores)")
    p.add_argument("--out", type=cli.out_folder(), help="output folder (new; default under runs/)")
    return p


def _settings(args: argparse.Namespace):
    """The inputs read without the analysis: the settings (with --rate), the bounds, the sets."""
    config = load_analysis_config(args.config, controller=args.controller)
    b0 = config.bounds
    bounds = Bounds(
        m_h_max=b0.m_h_max if args.m_h_max is None else args.m_h_max,
        b_h_max=b0.b_h_max if args.b_h_max is None else args.b_h_max,
        k_h_max=b0.k_h_max,
        k_eq_min=b0.k_eq_min if args.k_eq_min is None else args.k_eq_min,
        k_eq_max=b0.k_eq_max if args.k_eq_max is None else args.k_eq_max,
    )
    if args.rate is not None:  # the controller used, recorded as such (design.json)
        config = dataclasses.replace(
            config, controller=dataclasses.replace(config.controller, admittance_rate_hz=args.rate)
        )
    sets = load_sets()
    if isinstance(args.margin, str) and args.margin not in sets:
        raise cli.UsageError(
            f"argument --margin: {args.margin!r} is not a parameter set; valid: {', '.join(sets)}"
        )
    return config, bounds, sets


def _inputs(args: argparse.Namespace):
    """Everything validated before any work: the box, the grid, the model and the cost's G."""
    config, bounds, sets = _settings(args)
    box = rob.UncertaintyBox.from_bounds(bounds)
    grid = rob.RayGrid.covering((args.m_min, args.m_max), (args.b_min, args.b_max), args.n_rays,
                                args.n_masses)  # fmt: skip
    spec = config.controller
    delay = config.sampled.delay_samples if args.delay is None else args.delay
    sampling = Sampling.of(spec, delay)
    if args.model == "sim":
        sim = resolve_plant(DEFAULT_ROBOT, "sim", spec)
        return box, grid, sim.model(sampling), sim.plant, sets, config, sampling
    filt = FilterSettings.of(spec)
    used = sampling if args.model == "paper-sampled" else None
    model = ScalarLoop(paper_plant(), filt=filt, label="paper", sampling=used)
    return box, grid, model, model.plant, sets, config, used


@cli.script(build_parser)
def main(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    box, grid, model, plant, sets, config, sampling = _inputs(args)
    spec = config.controller
    engine = rob.RayEngine(model, workers=args.workers or cores())
    t_in = time.perf_counter()
    dmap = design_map(engine, plant, grid, box, config.cost, engine.filt)
    t_map = time.perf_counter()
    placed = place_sets(sets, engine, dmap, plant, box)
    by_name = {p.name: p for p in placed}
    req = by_name[args.margin].margin_db if isinstance(args.margin, str) else args.margin
    rec = recommend(box, max(0.0, req), engine, plant, dmap)
    t_rec = time.perf_counter()
    verdict = schedule = None
    if args.drive_margin is not None:
        drive = recommend(box, args.drive_margin, engine, plant, dmap).point
        schedule = sw.Schedule(
            modes=(sw.Mode("transparent", drive.m_kg, drive.b_N_s_per_m, args.drive_margin),
                   sw.Mode("robust", rec.point.m_kg, rec.point.b_N_s_per_m, max(0.0, req))),
            rule="phase", phase_modes=("transparent", "robust", "robust"),
        )  # fmt: skip
        verdict = sw.check_schedule(schedule, engine, box)
        if not verdict.accepted and verdict.dwell_required_s < sw.MAX_DWELL_S:
            schedule = dataclasses.replace(schedule, min_dwell_s=verdict.dwell_required_s)
            verdict = sw.check_schedule(schedule, engine, box)
    t_end = time.perf_counter()
    pt = rec.point
    ref = by_name.get("II")
    rep = {
        "model": args.model, "model_label": getattr(model, "label", ""),
        "controller": dataclasses.asdict(spec),
        "sampling": None if sampling is None else dataclasses.asdict(sampling),
        "box": box.to_dict(), "metric": rob.Metric.GAIN_MARGIN.value,
        "required_margin": {"given": args.margin, "db": req},
        "range": {"m_kg": grid.m_range_kg, "b_N_s_per_m": grid.b_range_N_s_per_m},
        "recommendation": rec.to_dict(),
        "sets": {p.name: p.to_dict() for p in placed},
        "versus_II": None if ref is None else {
            "cost_change": pt.cost - ref.cost, "margin_change_db": pt.margin_db - ref.margin_db},
        "map": {"worst_locations": dmap.worst.worst_locations(box),
                "pareto": [{"m_kg": grid.m[i, j], "b_N_s_per_m": grid.b[i, j],
                            "cost": dmap.cost[i, j], "margin_db": dmap.margin_db[i, j]}
                           for i, j in dmap.pareto],
                "front": {"margin_db": dmap.front_margin_db, "cost": dmap.front_cost,
                          "beta_per_s": dmap.front_beta_per_s}},
        "schedule": None if schedule is None else schedule.to_dict(),
        "switching": None if verdict is None else verdict.to_dict(),
        "seconds": {"inputs": t_in - t0, "map": t_map - t_in, "recommend": t_rec - t_map,
                    "schedule": t_end - t_rec, "total": t_end - t0},
    }  # fmt: skip
    from matplotlib.figure import Figure

    fig = Figure(figsize=(13.0, 5.2))
    ax1, ax2 = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.35, 1.0]})
    plot_design(dmap, rec, placed, ax=ax1, title=f"Design map, {args.model}: worst case over "
                f"the box, required {req:.2f} dB")  # fmt: skip
    plot_tradeoff(dmap, rec, placed, ax=ax2)
    fig.tight_layout()
    with RunDir.create("design_admittance", args.out) as run:
        files = {
            "analysis": toml_source(args.config or "analysis"),
            "controller": toml_source(args.controller or "controller"),
        }
        record = {"analysis": config, "controller": spec, "files": files, "box": box}
        run.write_json("design.json", with_provenance(rep, record))
        fig.savefig(run.path / "design.png", dpi=110)
        out = run.publish()
    w = pt.worst
    print(f"model {args.model}; box m_eq [0, {box.m_eq_max_kg:g}] kg, b_eq [0, "
          f"{box.b_eq_max_N_s_per_m:g}] N*s/m, k_eq [{box.k_eq_min_N_per_m:g}, "
          f"{box.k_eq_max_N_per_m:g}] N/m; required margin {req:.3f} dB "
          f"({args.margin})")  # fmt: skip
    loop = (
        "continuous"
        if sampling is None
        else (f"sampled at {sampling.fs_hz:g} Hz, {sampling.delay_samples} extra sample(s)")
    )
    rate = "" if args.rate is None else f" (--rate {args.rate:g} Hz)"
    print(
        f"controller {toml_source(args.controller or 'controller')}{rate}: "
        f"{spec.admittance_rate_hz:g} Hz, H order {spec.filter_order} at "
        f"{spec.filter_cutoff_hz:g} Hz, Y {spec.admittance_method}, references "
        f"{spec.reference_mode}; loop {loop}"
    )
    print(f"recommended m = {pt.m_kg:.4g} kg, b = {pt.b_N_s_per_m:.5g} N*s/m (b/m = "
          f"{pt.beta_per_s:.4g} /s): C = {pt.cost:.2f}, worst-case margin {pt.margin_db:.3f} dB "
          f"at m_eq = {w.point.m_eq_kg:g} kg, b_eq = {w.point.b_eq_N_s_per_m:g} N*s/m, k_eq = "
          f"{w.point.k_eq_N_per_m:.0f} N/m ({w.location}; paper's corners the worst: "
          f"{'yes' if w.corners_are_worst else 'no'})")  # fmt: skip
    for p in placed:
        front = "dominated" if p.dominated else "on the front"
        print(f"set {p.name}: m = {p.m_kg:g} kg, b = {p.b_N_s_per_m:g} N*s/m: C = {p.cost:.2f}, "
              f"margin {p.margin_db:.3f} dB at k_eq = {p.worst.point.k_eq_N_per_m:.0f} N/m "
              f"({p.worst.location}); {front}")  # fmt: skip
    if ref is not None:
        print(f"versus set II: C {pt.cost - ref.cost:+.2f}, margin "
              f"{pt.margin_db - ref.margin_db:+.3f} dB")  # fmt: skip
    if verdict is not None:
        state = "accepted" if verdict.accepted else "rejected: " + verdict.reasons[0]
        print(f"schedule transparent (m = {schedule.modes[0].m_kg:.4g}, b = "
              f"{schedule.modes[0].b_N_s_per_m:.5g}) -> robust: {state}; dwell needed "
              f"{verdict.dwell_required_s:.3g} s")  # fmt: skip
    print(f"{t_end - t0:.1f} s (map {t_map - t_in:.1f} s); wrote {out / 'design.json'}")
    return 0


if __name__ == "__main__":
    cli.answer_early(main, _settings)

from cobot_drill.analysis import robustness as rob
from cobot_drill.analysis import switching as sw
from cobot_drill.analysis.design import (
    design_map,
    place_sets,
    plot_design,
    plot_tradeoff,
    recommend,
)
from cobot_drill.analysis.models import ScalarLoop
from cobot_drill.analysis.plant import paper_plant
from cobot_drill.report.maps import resolve_plant

if __name__ == "__main__":
    cli.run(main)
