"""Stage 4, beyond the paper: the paper's analysis, the analysis of the robot as simulated and the
simulation side by side (worked examples, boundary, poles); then the fault scenarios."""

from __future__ import annotations

import dataclasses

from cobot_drill.analysis import Corner
from cobot_drill.analysis.models import boundary_shift_table
from cobot_drill.experiments.episodes import EpisodeSettings, run_episodes
from cobot_drill.identification.plant import paper_loop, simulation_steps
from cobot_drill.model.robots import load_named_robot
from cobot_drill.report.agreement import step_table, worked_examples_table
from cobot_drill.report.document import Heading, Paragraph, Table
from cobot_drill.report.stages.common import Context, Figures, Row, Section, info
from cobot_drill.run.outputs import write_json
from cobot_drill.validation.boundary import episode_loop_model
from cobot_drill.validation.empirical import BoundaryMap, boundary_map, write_boundary_map
from cobot_drill.validation.paper_ideal import (
    BOUNDARY_CASES,
    WORKED_EXAMPLES,
    PaperIdealReport,
    run_paper_ideal,
)
from cobot_drill.validation.poles import run_poles, write_poles
from cobot_drill.validation.poles import summary as pole_summary
from cobot_drill.validation.scenarios import (
    ScenarioTrial,
    fault_scenario_files,
    load_fault_scenario,
    run_fault_scenario,
)

TITLE = "beyond the paper: simulation vs analysis, faults"
THREE_MODELS = (
    "Three models of one loop: the paper's analysis (its G at the paper's point, no tool mass, a "
    "rigid arm, continuous time); the analysis of the robot as simulated (G at the bit tip, the "
    "2.15 kg of tool beyond the F_int sensor, the multibody arm, tool and hand held by the JPC, "
    "the contact, the 500 Hz loop sampled as the simulation runs it, the episodes' operating "
    "point); and the MuJoCo simulation, whose contact-stability episodes are decided by the "
    "fitted growth rate σ of their dominant mode and its 95 % interval. The paper-ideal scenario "
    "(robot iiwa7_paper_ideal) imposes the paper's assumptions in simulation as far as it can: "
    "tip, handle line and board at the paper's point, the tool's mass before the sensor, a servo "
    "stiff enough that the arm is 300 times stiffer than the board, the loop at 1 kHz."
)


def _robots(ctx: Context) -> str:
    """Which robot this section's episodes run on, and which its fault scenarios."""
    ideal, default = ctx.cfg.ideal_robot, ctx.robot.name
    return (
        f"This section's episodes run on {ideal} (the paper's T_i imposed on ideal joints: the "
        f"paper's assumptions), its fault scenarios on the default robot {default}."
    )


@dataclasses.dataclass(frozen=True)
class Result:
    sim_plant: object  # analysis LoopModel of the ideal arm as simulated, k_eq = 17000 N/m
    paper: object  # the paper's LoopModel
    ideal: PaperIdealReport  # the paper-ideal scenario
    default_results: tuple  # the worked examples' episodes on the ideal arm
    boundary: BoundaryMap  # the simulated boundary b_min(m) per corner
    steps: tuple[dict, ...]  # b_min under the paper's analysis, one assumption dropped at a time
    poles: object  # validation.poles result: simulated vs analysed dominant mode
    faults: tuple[tuple[str, ScenarioTrial], ...]  # (scenario, trial), one trial per set


def compute(ctx: Context) -> Result:
    cfg, robot = ctx.cfg, load_named_robot(ctx.cfg.ideal_robot)
    settings, name = EpisodeSettings(), ctx.cfg.ideal_robot
    sim_plant = episode_loop_model(robot, settings, 17000.0, label=f"{name} as simulated")
    cases = BOUNDARY_CASES if cfg.ideal_soft_case else BOUNDARY_CASES[:1]
    ideal = run_paper_ideal(cases=cases, progress=ctx.progress)
    default_res = run_episodes([e.spec for e in WORKED_EXAMPLES], settings, robot=name)
    masses = tuple(sorted(set(cfg.boundary_masses)))
    bmap = boundary_map(masses=masses, settings=settings, progress=ctx.progress, robot=name)
    poles = run_poles(masses=cfg.pole_masses, settings=settings, progress=None, robot=name)
    steps = boundary_shift_table(
        simulation_steps(robot), (20.0, 50.0), (Corner(0.0, 0.0), Corner(5.0, 41.0)), 17000.0
    )
    names = cfg.fault_scenarios
    faults = []
    for path in fault_scenario_files():
        if names is None or path.stem in names:
            sc = load_fault_scenario(path)
            faults += [(sc.name, t) for t in run_fault_scenario(ctx.robot, sc)]
    return Result(
        sim_plant, paper_loop(), ideal, tuple(default_res), bmap, tuple(steps), poles, tuple(faults)
    )


def plot(res: Result, ctx: Context) -> Figures:
    write_json(ctx.folder("paper_ideal") / "paper_ideal.json", res.ideal.as_dict())
    folder = ctx.folder("empirical_map")
    write_boundary_map(res.boundary, folder)
    write_json(folder / "steps.json", {"steps": list(res.steps)})
    pfolder = ctx.folder("poles")
    write_poles(res.poles, pfolder, ctx.cfg.ideal_robot)
    return {
        "empirical_map": ctx.figure(
            folder / "empirical_map.png",
            "empirical_map.png",
            "The simulated boundary b_min(m) per corner (secant search on the episodes' σ(b); "
            "bars: the final bracket) over the analysis of the robot as simulated and the "
            "paper's G, continuous and sampled; below, the offset from the analysis with the "
            "goal band.",
        ),
        "poles": ctx.figure(
            pfolder / "poles.png",
            "poles.png",
            "Growth rate σ of the dominant mode against b around each corner's boundary: "
            "episodes (markers, 95 % interval) and the analysis of the robot as simulated "
            "(lines).",
        ),
    }


def _boundary_rows(res: Result) -> list[Row]:
    ideal, rows = res.ideal, []
    for p in (p for p in ideal.boundary if p.k_eq == 17000.0):
        q = (
            f"paper-ideal boundary, m={p.m:g}, {p.corner.label}: simulated vs the "
            "paper's continuous analysis"
        )
        ours = f"{p.b_sim:.1f} N·s/m ({p.offset / p.b_analytic:+.1%})"
        rows.append(Row(q, f"{p.b_analytic:.1f} N·s/m", ours, "±2 %", ideal.boundary_within(p)))
    for p in (p for p in ideal.boundary if p.k_eq != 17000.0):
        rows.append(
            info(
                f"paper-ideal boundary, k_e=0, m={p.m:g}, {p.corner.label}",
                f"{p.b_analytic:.2f} N·s/m (continuous)",
                f"{p.b_sim:.2f} N·s/m ({p.offset:+.2f}; the 1 kHz sampled loop's "
                "share in the table above)",
            )
        )
    sm = res.boundary.summary()
    rows.append(
        Row(
            f"simulated boundary vs the analysis of the robot as simulated "
            f"({len(res.boundary.masses)} masses x {len(res.boundary.corners)} corners)",
            "-",
            f"{sm['within_goal']}/{sm['points']} within; max |offset| "
            f"{sm['offset_max_abs_N_s_per_m']:.1f} N·s/m, median "
            f"{sm['offset_median_N_s_per_m']:+.1f}",
            "2 % or 10 N·s/m",
            sm["within_goal"] == sm["points"],
        )
    )
    ps = pole_summary(res.poles)
    rows.append(
        Row(
            "pole for pole: simulated vs analysed dominant mode",
            "-",
            f"{ps['within_goal']}/{ps['points']} within; max |Δσ| "
            f"{ps['max_abs_d_sigma_per_s']:.3f} /s, max |Δf| {ps['max_abs_d_f_rel']:.2%}",
            "|Δσ| ≤ 0.05 /s, |Δf| ≤ 2 %",
            ps["within_goal"] == ps["points"],
        )
    )
    return rows


def section(res: Result, ctx: Context, figs: Figures) -> Section:
    table, checks = worked_examples_table(
        WORKED_EXAMPLES, res.paper, res.sim_plant, list(res.default_results), res.ideal
    )
    faults = tuple(
        (
            name,
            t.label,
            "yes" if t.completed else "no",
            t.safety_stop or "-",
            f"{t.final_depth_mm:.2f}",
            f"{t.max_osc_rms_mm_s:.1f}",
            "yes" if t.finite else "NO",
        )
        for name, t in res.faults
    )
    n_finite, n = sum(r[-1] == "yes" for r in faults), len(faults)
    rows = [Row(*c) for c in checks] + _boundary_rows(res)
    ok = n_finite == n
    rows.append(
        Row("fault scenarios: no NaN, no crash", "-", f"{n_finite}/{n} trials finite", "all", ok)
    )
    iboundary = [p for p in res.ideal.boundary if p.k_eq == 17000.0]
    beyond = [
        Heading("Theory against simulation", 3),
        Paragraph(f"{THREE_MODELS} {_robots(ctx)}"),
        Paragraph("The paper's worked examples (σ of the dominant mode, 1/s):"),
        table,
        *step_table(
            res.steps,
            res.boundary.points,
            f"Every difference from the paper, measured ({ctx.cfg.ideal_robot}, k_eq = 17000 "
            "N/m): b_min [N·s/m] under the paper's analysis, then one assumption dropped at a time "
            "(in brackets the step's shift), then the simulation.",
        ),
        *step_table(
            res.ideal.steps,
            iboundary,
            "The same for the paper-ideal scenario: the residual steps are what a "
            "simulation cannot impose (a finite servo and contact stiffness, the 1 kHz "
            "sampled loop).",
        ),
        figs["empirical_map"],
        figs["poles"],
        Paragraph("Fault scenarios (scenarios/faults/), one trial per set:"),
        Table(
            (
                "scenario",
                "set",
                "completed",
                "safety stop",
                "depth [mm]",
                "max osc. RMS [mm/s]",
                "finite",
            ),
            faults,
        ),
    ]
    return Section(rows=tuple(rows), beyond=tuple(beyond))
