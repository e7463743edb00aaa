"""``scripts/reproduce_paper.py``: the whole chain at paper settings, and a report beside the paper.

Stages (each prints a progress line and is timed): identification of T2, T4, T6 and G on the
simulated arm; the analytic maps (stability at k_eq = 17000 and 401 N/m, continuous and sampled;
parasitic cost; allowable); the drilling trials of sets I-III; and the beyond-the-paper results
available in the package, the last of them the arm's physics (robot iiwa7_physical: T_i with and
without payload, the tip stiffness, b_min's sensitivity to the joints) and the robust region over
the task's workspace. Every number the paper states is put beside ours with a stated tolerance
and a verdict; nothing is written down instead of computed.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import platform
import shutil
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure as MplFigure

from cobot_drill import constants as C
from cobot_drill import load_robot
from cobot_drill.analysis import (
    Corner,
    MapGrid,
    load_analysis_config,
    paper_plant,
)
from cobot_drill.analysis.design import plot_design
from cobot_drill.analysis.models import ScalarLoop, boundary_shift_table
from cobot_drill.analysis.plant import paper_phase_margin_deg, paper_weights
from cobot_drill.analysis.stability import corners_from_bounds
from cobot_drill.analysis.workspace import (
    plot_workspace,
    pose_terms,
    robust_at_poses,
    select_poses,
    task_poses,
    workspace_map,
)
from cobot_drill.control.admittance import AdmittancePair
from cobot_drill.control.joint_dynamics import paper_joint_tfs
from cobot_drill.control.jpc import load_joint_dynamics
from cobot_drill.control.parameter_sets import load_sets
from cobot_drill.experiments.episodes import EpisodeSettings, run_episodes
from cobot_drill.experiments.session import run_set
from cobot_drill.experiments.trial import load_trial_config
from cobot_drill.experiments.variants import load_variants
from cobot_drill.identification import SweepConfig, identify, write_outputs
from cobot_drill.identification.fit import tf21_response
from cobot_drill.identification.payload import (
    STIFFNESS_FREQS_HZ,
    case_check,
    payload_study,
    plot_payload_study,
    study_to_dict,
    tip_stiffness_table,
)
from cobot_drill.identification.plant import episode_loop_at, paper_loop, simulation_steps
from cobot_drill.identification.sensitivity import (
    MASSES_KG,
    STIFFNESS_SCALES,
    TOOL_EXTRA_KG,
    sensitivity_report,
    sensitivity_rows,
)
from cobot_drill.model.kinematics import Kinematics
from cobot_drill.model.robots import load_named_robot
from cobot_drill.report.agreement import step_table, worked_examples_table
from cobot_drill.report.compare import check_findings, plot_bars, plot_normalised_signals
from cobot_drill.report.document import (
    Block,
    Figure,
    Heading,
    Paragraph,
    Table,
    to_html,
    to_markdown,
)
from cobot_drill.report.findings import run_robustness, write_robustness
from cobot_drill.report.maps import run_stability_map, run_transparency_map
from cobot_drill.report.mechanism import run_mechanism, write_mechanism
from cobot_drill.report.sets import write_set
from cobot_drill.run.backends import make_backend
from cobot_drill.run.outputs import write_json
from cobot_drill.validation.boundary import episode_loop_model
from cobot_drill.validation.design_check import METRICS, check_design
from cobot_drill.validation.empirical import DEFAULT_MASSES, boundary_map, write_boundary_map
from cobot_drill.validation.paper_ideal import BOUNDARY_CASES, WORKED_EXAMPLES, run_paper_ideal
from cobot_drill.validation.poles import run_poles, write_poles
from cobot_drill.validation.poles import summary as pole_summary
from cobot_drill.validation.scenarios import (
    fault_scenario_files,
    load_fault_scenario,
    run_fault_scenario,
)
from cobot_drill.world.human import load_human
from cobot_drill.world.workpiece import load_material

#: The task's poses of the quick report: the drive's start, θ_nom, the outer holes and the least
#: favourable poses of the full map (41 poses) for iiwa7 and for iiwa7_physical.
QUICK_TASK_POSES = ("drive -95 mm", "drive +0 mm", "hole y=-0.15", "hole y=+0.15",
                    "grid dx=-95 dy=+150 dz=+50 mm", "grid dx=+30 dy=+0 dz=+50 mm")  # fmt: skip


@dataclasses.dataclass(frozen=True)
class ReproduceConfig:
    """What to run. ``quick`` (CI): coarse sweep and grids, one trial per set."""

    quick: bool = False
    seed: int = 0
    reps: int = 4
    grid_n: int = 200

    # The simulated boundary: masses [kg] at the paper's four corners, k_eq = 17000 N/m (it holds
    # the step table's m = 20 and 50). The pole comparison's masses; the paper-ideal scenario's
    # soft-case boundary (k_e = 0) besides its m = 20, 50 boundary.
    boundary_masses: tuple[float, ...] = DEFAULT_MASSES + (20.0, 50.0)
    pole_masses: tuple[float, ...] = (10.0, 20.0, 35.0, 50.0)
    ideal_soft_case: bool = True
    sim_grid_n: int = 100  # grid points per axis of the map of the robot as simulated
    # The findings' robustness over operator variants (None: all of operator_variants.toml),
    # seeds and trials per (variant, set); the mechanism check's trials per pair; the design
    # check's seeds and trials per candidate.
    robust_variants: int | None = None
    robust_seeds: tuple[int, ...] = (0, 1, 2)
    robust_reps: int = 4
    mechanism_reps: int = 4
    design_seeds: tuple[int, ...] = (0, 1, 2)
    design_reps: int = 4
    fault_scenarios: tuple[str, ...] | None = None  # None: every file of scenarios/faults/
    # The arm's physics and the task's workspace (issue 14), for the physical robot: the tip
    # stiffness's frequencies [Hz]; the sensitivity's joint-stiffness scales, tool masses added
    # [kg] and whether one assumption is changed at a time; the task's poses (None: all of
    # analysis.workspace.task_poses) and the (m, b) grid of the robust set over them.
    physical_robot: str = "iiwa7_physical"
    physics_sweep_config: SweepConfig | None = None  # None: by mode (physics_sweep)
    stiffness_freqs_hz: tuple[float, ...] = STIFFNESS_FREQS_HZ
    sens_scales: tuple[float, ...] = STIFFNESS_SCALES
    sens_tool_extra_kg: tuple[float, ...] = TOOL_EXTRA_KG
    sens_assumptions: bool = True
    workspace_poses: tuple[str, ...] | None = None
    workspace_n_m: int = 24
    workspace_n_b: int = 48

    @classmethod
    def make(cls, quick: bool, seed: int = 0) -> ReproduceConfig:
        if quick:
            return cls(quick=True, seed=seed, reps=1, grid_n=60, boundary_masses=(20.0, 50.0),
                       pole_masses=(20.0,), ideal_soft_case=False, sim_grid_n=40,
                       robust_variants=3, robust_seeds=(0,), robust_reps=2, mechanism_reps=1,
                       design_seeds=(0,), design_reps=1,
                       fault_scenarios=("release", "sensor_noise"),
                       stiffness_freqs_hz=(0.0, 1.0, 5.0, 10.0, 20.0),
                       sens_scales=(0.4, 1.0, 3.0), sens_tool_extra_kg=(0.0, 2.0),
                       sens_assumptions=False, workspace_poses=QUICK_TASK_POSES,
                       workspace_n_m=8, workspace_n_b=16)  # fmt: skip
        return cls(seed=seed)

    def sweep(self) -> SweepConfig:
        # Quick: 10 frequencies from 0.05 Hz (no 100 s multisine), the same fidelity checks.
        return (
            SweepConfig(fmin=0.05, nfreq=10, multisine_below_hz=0.0)
            if self.quick
            else SweepConfig()
        )

    def physics_sweep(self) -> SweepConfig:
        """The physical robot's sweeps (three cases): quick, 5 frequencies from 0.2 Hz."""
        if self.physics_sweep_config is not None:
            return self.physics_sweep_config
        return (
            SweepConfig(fmin=0.2, nfreq=5, multisine_below_hz=0.0) if self.quick else SweepConfig()
        )


@dataclasses.dataclass
class Row:
    quantity: str
    paper: str
    ours: str
    tolerance: str
    passed: bool | None  # None: informational
    known: str = ""  # a failed row's known explanation (where the report explains it)

    def cells(self) -> tuple[str, ...]:
        verdict = "-" if self.passed is None else ("pass" if self.passed else "FAIL")
        if self.passed is False and self.known:
            verdict = f"known deviation: {self.known}"
        return (self.quantity, self.paper, self.ours, self.tolerance, verdict)


class Reproduction:
    """Runs the stages into ``out`` and collects the report."""

    def __init__(self, out: Path, cfg: ReproduceConfig, progress: Callable[[str], None] = print):
        self.out = out
        self.cfg = cfg
        self.progress = progress
        self.rows: list[Row] = []
        self.blocks: list[Block] = []
        self.figures: list[Block] = []
        self.beyond: list[Block] = []
        self.stage_times: dict[str, float] = {}
        self.robot = load_robot()

    # --- helpers -------------------------------------------------------------------------
    def _stage(self, name: str, fn: Callable[[], None]) -> None:
        self.progress(f"[{len(self.stage_times) + 1}] {name} ...")
        t0 = time.perf_counter()
        fn()
        dt = time.perf_counter() - t0
        self.stage_times[name] = dt
        self.progress(f"    {name}: done in {dt:.1f} s")

    def _fig(self, src: Path, name: str, caption: str, into: list[Block] | None = None) -> None:
        dst = self.out / "figures" / name
        dst.parent.mkdir(exist_ok=True)
        shutil.copyfile(src, dst)
        (self.figures if into is None else into).append(Figure(dst.relative_to(self.out), caption))

    def row(self, quantity, paper, ours, tolerance, passed) -> None:
        self.rows.append(Row(quantity, paper, ours, tolerance, passed))

    # --- stages --------------------------------------------------------------------------
    def stage_identification(self) -> None:
        kin = Kinematics(self.robot)
        k = kin.jacobian_coefficients(self.robot.q_nom, C.SITE_PAPER_REF)
        for j, kp in paper_weights().items():
            self.row(
                f"k{j} (eq. G = Σ k_i T_i)",
                f"{kp:+.4f}",
                f"{k[j - 1]:+.4f}",
                "±0.0005",
                abs(k[j - 1] - kp) <= 5e-4,
            )
        ident = identify(self.robot, load_joint_dynamics(), self.cfg.sweep(), self.robot.q_nom)
        folder = self.out / "identification"
        write_outputs(ident, folder)
        f_chk = np.logspace(np.log10(0.01), np.log10(20.0), 200)
        for j, fit in ident.fits.items():
            tp = paper_joint_tfs()[j]
            b1, b0, a1, a0 = tp.b1, tp.b0, tp.a1, tp.a0
            for name, ours, paper in (
                ("b1", fit.b1, b1),
                ("b0", fit.b0, b0),
                ("a1", fit.a1, a1),
                ("a0", fit.a0, a0),
            ):
                self.row(
                    f"T{j} {name}",
                    f"{paper:g}",
                    f"{ours:.4g}",
                    "±5 %",
                    abs(ours / paper - 1) <= 0.05,
                )
            H_fit = tf21_response(np.array([fit.b1, fit.b0, fit.a1, fit.a0]), f_chk)
            H_pap = tf21_response(np.array([b1, b0, a1, a0]), f_chk)
            ddb = np.max(np.abs(20 * np.log10(np.abs(H_fit) / np.abs(H_pap))))
            ddeg = np.max(np.abs(np.degrees(np.angle(H_fit / H_pap))))
            self.row(
                f"T{j}(jω) 0.01–20 Hz, fit vs paper",
                "-",
                f"{ddb:.3f} dB, {ddeg:.2f}°",
                "≤ 0.5 dB, ≤ 3°",
                ddb <= 0.5 and ddeg <= 3.0,
            )
        pm = ident.G.phase_margin_deg()
        self.row(
            "phase margin of identified G",
            f"{paper_phase_margin_deg():g}°",
            f"{pm:.1f}°",
            "±2°",
            abs(pm - paper_phase_margin_deg()) <= 2.0,
        )
        captions = {
            "bode_joints.png": "Magnitude and phase of joints 2, 4, 6, measured points and "
            "2/1 fits (the paper's Figure 'Magnitude and phase angle ... for joints 2, 4, 6'). "
            "Ours measure "
            "the simulated arm, whose JPC has the paper's T_i as reference dynamics, so the fits "
            "land on the paper's; the data scatter of a real robot is absent.",
            "G_rootlocus_bode.png": "Root locus and Bode plot of the identified G with the phase "
            "margin marked (the paper's Figure on G, 136°).",
        }
        for png in sorted(folder.glob("*.png")):
            self._fig(
                png,
                f"identification_{png.name}",
                captions.get(png.name, f"{png.stem} (identification output)"),
            )
        self.ident = ident

    def stage_analysis(self) -> None:
        G = paper_plant()
        pm = G.phase_margin_deg()
        self.row(
            "phase margin of the paper's G",
            f"{paper_phase_margin_deg():g}°",
            f"{pm:.2f}°",
            "±1°",
            abs(pm - paper_phase_margin_deg()) <= 1.0,
        )
        c50, c00 = Corner(5.0, 0.0), Corner(0.0, 0.0)
        loop = ScalarLoop(G)
        s5 = loop.stable(50.0, 780.0, c50, 17000.0)
        s0 = loop.stable(50.0, 780.0, c00, 17000.0)
        self.row(
            "m=50, b=780, k_eq=17000: stable with m_eq=5, unstable with m_eq=0",
            "stable / unstable",
            f"{'stable' if s5 else 'unstable'} / {'stable' if s0 else 'unstable'}",
            "exact",
            s5 and not s0,
        )
        bmin = loop.lowest_stable_b(0.5, (Corner(0.0, 41.0), Corner(5.0, 41.0)), 401.0)
        self.row(
            "k_eq=401, m=0.5: lowest allowable b with b_eq=41",
            "23 N·s/m",
            f"{bmin:.2f} N·s/m",
            "±1",
            bmin is not None and abs(bmin - 23.0) <= 1.0,
        )
        a = loop.stable(0.5, 17.0, Corner(5.0, 0.0), 401.0)
        b = loop.stable(0.5, 17.0, Corner(5.0, 41.0), 401.0)
        self.row(
            "k_eq=401, m=0.5, b=17: stable with b_eq=0, unstable with b_eq=41",
            "stable / unstable",
            f"{'stable' if a else 'unstable'} / {'stable' if b else 'unstable'}",
            "exact",
            a and not b,
        )
        for name, s in load_sets().items():
            st = [loop.stable(s.m, s.b, c, 17000.0) for c in corners_from_bounds()]
            self.row(
                f"set {name} (m={s.m:g}, b={s.b:g}) robustly stable at k_eq=17000",
                "yes",
                "yes" if all(st) else "no",
                "exact",
                all(st),
            )
        cfg = load_analysis_config()
        n = self.cfg.grid_n
        grid = MapGrid(n_m=n, n_b=n)
        for k_eq, name, what in (
            (17000.0, "stability_17000", "k_eq = 17000 N/m"),
            (401.0, "stability_401", "k_e = 0 (k_eq = 401 N/m)"),
        ):
            d = run_stability_map(G, k_eq, grid, cfg, self.out / name, sampling=cfg.discrete)
            self._fig(
                d / "stability_map.png",
                f"{name}.png",
                f"Stability map, {what}: the paper's Figure (boundary per corner, robust "
                "region shaded, sets marked), from the paper's G.",
            )
            self._fig(
                d / "stability_continuous_vs_sampled.png",
                f"{name}_sampled.png",
                f"Beyond the paper, {what}: continuous-time boundaries with the 500 Hz "
                "sampled loop's (H, Y discretised as the controller runs them, ZOH).",
                into=self.beyond,
            )
        d = run_transparency_map(G, 17000.0, grid, cfg, self.out / "transparency")
        for png in sorted(d.glob("*.png")):
            self._fig(
                png,
                f"transparency_{png.name}",
                f"{png.stem}: the paper's parasitic-impedance cost map / allowable-parameter "
                "map (cost where robustly stable). The paper gives neither the log base nor "
                "the number of frequencies: only differences of C are comparable.",
            )

    def stage_trials(self) -> None:
        human, trial_cfg = load_human(), load_trial_config()
        material = load_material(trial_cfg.material)
        results = {}
        for name, s in load_sets().items():
            r = run_set(
                self.robot,
                name,
                AdmittancePair(m=s.m, b=s.b),
                human,
                material,
                trial_cfg,
                self.cfg.reps,
                self.cfg.seed,
                self.progress,
            )
            write_set(r, self.out / "trials" / f"set_{name}")
            results[name] = r
        tdir = self.out / "trials"
        plot_normalised_signals(list(results.values()), tdir / "normalised_signals.png")
        plot_bars(list(results.values()), tdir / "bars.png")
        self._fig(
            tdir / "normalised_signals.png",
            "trials_normalised_signals.png",
            "F_int, F_h, v, E_h vs normalised time per phase ("
            + ("mean ± std over the reps" if self.cfg.reps > 1 else "one trial per set")
            + "): the paper's time-plot Figure, with a scripted operator instead of a person.",
        )
        self._fig(
            tdir / "bars.png",
            "trials_bars.png",
            "A_V and ε per set ("
            + ("mean ± standard error" if self.cfg.reps > 1 else "one trial per set: no spread")
            + "): the paper's bar Figure.",
        )
        note = " (one trial per set: noisy)" if self.cfg.reps == 1 else ""
        for c in check_findings(results):
            self.row(f"finding: {c.finding}{note}", "holds", c.detail, "qualitative", c.holds)
        write_json(
            tdir / "findings.json",
            {"findings": [dataclasses.asdict(c) for c in check_findings(results)]},
        )
        # How robust each finding is: operator variants x seeds x sets x trials.
        variants = load_variants()
        if self.cfg.robust_variants is not None:
            variants = variants[: self.cfg.robust_variants]
        backend = make_backend("process", 0)
        rob = run_robustness(variants, human, trial_cfg, material, self.cfg.robust_seeds,
                             self.cfg.robust_reps, backend)  # fmt: skip
        verdicts, png = write_robustness(rob, tdir / "robustness")
        for row in self.rows:  # a finding that fails here and is not robust: a known deviation
            for v in verdicts:
                robust = v.verdict == "holds in all"
                if row.quantity.startswith(f"finding: {v.statement}") and not robust:
                    row.known = (f"the finding {v.verdict.replace('holds in none', 'holds in no')}"
                                 " operator variant(s) (see 'finding robustness')")  # fmt: skip
        for v in verdicts:
            where = f"; contradicted in {', '.join(v.contradicted_in)}" if v.contradicted_in else ""
            self.row(f"finding robustness: {v.statement}", "-", f"{v.verdict}{where}",
                     f"{len(variants)} operator variants x {len(self.cfg.robust_seeds)} seeds "
                     f"x {self.cfg.robust_reps} trials", None)  # fmt: skip
        self._fig(png, "findings_robustness.png",
                  "Each finding's effect (a set's metric minus another's, 95 % interval) under "
                  "each operator variant: right of the dashed line is the paper's direction.",
                  into=self.beyond)  # fmt: skip
        mech = run_mechanism(human, trial_cfg, material, seed=self.cfg.seed,
                             reps=self.cfg.mechanism_reps, backend=backend)  # fmt: skip
        mpng = write_mechanism(mech, tdir / "mechanism")
        self.row("mechanism: A_V rises as the loop's damping falls (b = 900, m = 10..65, set I)",
                 "A_V larger for larger m", f"Spearman ρ(ζ, A_V) = {mech.rho:+.2f}",
                 "ρ < 0", mech.holds)  # fmt: skip
        self._fig(mpng, "trials_mechanism.png",
                  "A_V in penetration against the damping ratio ζ of the loop's dominant pole "
                  "(analysis of the robot as simulated): the paper's mechanism for 'A_V larger "
                  "for set III'.", into=self.beyond)  # fmt: skip

    def stage_validation(self) -> None:
        """Beyond the paper: the paper's analysis, the analysis of the robot as simulated and the
        simulation side by side; then the fault scenarios."""
        B = self.beyond
        settings = EpisodeSettings()
        sim_plant = episode_loop_model(self.robot, settings, 17000.0, label="iiwa7 as simulated")
        paper = paper_loop()
        # The paper-ideal scenario: the paper's assumptions imposed in simulation.
        cases = BOUNDARY_CASES if self.cfg.ideal_soft_case else BOUNDARY_CASES[:1]
        ideal = run_paper_ideal(cases=cases, progress=self.progress)
        (self.out / "paper_ideal").mkdir()
        write_json(self.out / "paper_ideal" / "paper_ideal.json", ideal.as_dict())
        # The default robot: the worked examples, the boundary, the poles.
        default_res = run_episodes([e.spec for e in WORKED_EXAMPLES], settings)
        bmap = boundary_map(
            masses=tuple(sorted(set(self.cfg.boundary_masses))), settings=settings,
            progress=self.progress,
        )  # fmt: skip
        folder = self.out / "empirical_map"
        folder.mkdir()
        write_boundary_map(bmap, folder)
        poles = run_poles(masses=self.cfg.pole_masses, settings=settings, progress=None)
        pfolder = self.out / "poles"
        pfolder.mkdir()
        write_poles(poles, pfolder, "iiwa7")

        B.append(Heading("Theory against simulation", 3))
        B.append(Paragraph(
            "Three models of one loop: the paper's analysis (its G at the paper's point, no tool "
            "mass, a rigid arm, continuous time); the analysis of the robot as simulated (G at "
            "the bit tip, the 2.15 kg of tool beyond the F_int sensor, the multibody arm, tool "
            "and hand held by the JPC, the contact, the 500 Hz loop sampled as the simulation "
            "runs it, the episodes' operating point); and the MuJoCo simulation, whose "
            "contact-stability episodes are decided by the fitted growth rate σ of their "
            "dominant mode and its 95 % interval. The paper-ideal scenario (robot "
            "iiwa7_paper_ideal) imposes the paper's assumptions in simulation as far as it can: "
            "tip, handle line and board at the paper's point, the tool's mass before the "
            "sensor, a servo stiff enough that the arm is 300 times stiffer than the board, "
            "the loop at 1 kHz."
        ))  # fmt: skip
        table, checks = worked_examples_table(WORKED_EXAMPLES, paper, sim_plant, default_res,
                                              ideal)  # fmt: skip
        B.append(Paragraph("The paper's worked examples (σ of the dominant mode, 1/s):"))
        B.append(table)
        for c in checks:
            self.row(*c)
        iboundary = [p for p in ideal.boundary if p.k_eq == 17000.0]
        steps = boundary_shift_table(simulation_steps(self.robot), (20.0, 50.0),
                                     (Corner(0.0, 0.0), Corner(5.0, 41.0)), 17000.0)  # fmt: skip
        write_json(self.out / "empirical_map" / "steps.json", {"steps": steps})
        B += step_table(
            steps, bmap.points,
            "Every difference from the paper, measured (iiwa7, k_eq = 17000 N/m): b_min "
            "[N·s/m] under the paper's analysis, then one assumption dropped at a time "
            "(in brackets the step's shift), then the simulation.",
        )  # fmt: skip
        B += step_table(
            ideal.steps, iboundary,
            "The same for the paper-ideal scenario: the residual steps are what a simulation "
            "cannot impose (a finite servo and contact stiffness, the 1 kHz sampled loop).",
        )  # fmt: skip
        for p in iboundary:
            self.row(
                f"paper-ideal boundary, m={p.m:g}, {p.corner.label}: simulated vs the paper's "
                "continuous analysis",
                f"{p.b_analytic:.1f} N·s/m",
                f"{p.b_sim:.1f} N·s/m ({p.offset / p.b_analytic:+.1%})",
                "±2 %", ideal.boundary_within(p),
            )  # fmt: skip
        for p in ideal.boundary:
            if p.k_eq != 17000.0:
                self.row(
                    f"paper-ideal boundary, k_e=0, m={p.m:g}, {p.corner.label}",
                    f"{p.b_analytic:.2f} N·s/m (continuous)",
                    f"{p.b_sim:.2f} N·s/m ({p.offset:+.2f}; the 1 kHz sampled loop's share in "
                    "the table above)", "informational", None,
                )  # fmt: skip
        sm = bmap.summary()
        self.row(
            "simulated boundary vs the analysis of the robot as simulated "
            f"({len(bmap.masses)} masses x {len(bmap.corners)} corners)",
            "-", f"{sm['within_goal']}/{sm['points']} within; max |offset| "
            f"{sm['offset_max_abs_N_s_per_m']:.1f} N·s/m, "
            f"median {sm['offset_median_N_s_per_m']:+.1f}",
            "2 % or 10 N·s/m", sm["within_goal"] == sm["points"],
        )  # fmt: skip
        self._fig(folder / "empirical_map.png", "empirical_map.png",
                  "The simulated boundary b_min(m) per corner (secant search on the episodes' "
                  "σ(b); bars: the final bracket) over the analysis of the robot as simulated "
                  "and the paper's G, continuous and sampled; below, the offset from the "
                  "analysis with the goal band.", into=B)  # fmt: skip
        ps = pole_summary(poles)
        self.row(
            "pole for pole: simulated vs analysed dominant mode", "-",
            f"{ps['within_goal']}/{ps['points']} within; max |Δσ| "
            f"{ps['max_abs_d_sigma_per_s']:.3f} /s, max |Δf| {ps['max_abs_d_f_rel']:.2%}",
            "|Δσ| ≤ 0.05 /s, |Δf| ≤ 2 %", ps["within_goal"] == ps["points"],
        )  # fmt: skip
        self._fig(pfolder / "poles.png", "poles.png",
                  "Growth rate σ of the dominant mode against b around each corner's boundary: "
                  "episodes (markers, 95 % interval) and the analysis of the robot as simulated "
                  "(lines).", into=B)  # fmt: skip
        names = self.cfg.fault_scenarios
        files = [p for p in fault_scenario_files() if names is None or p.stem in names]
        rows = []
        for path in files:
            sc = load_fault_scenario(path)
            for t in run_fault_scenario(self.robot, sc):
                rows.append((sc.name, t.label, "yes" if t.completed else "no",
                             t.safety_stop or "-", f"{t.final_depth_mm:.2f}",
                             f"{t.max_osc_rms_mm_s:.1f}", "yes" if t.finite else "NO"))  # fmt: skip
        self.beyond.append(Paragraph("Fault scenarios (scenarios/faults/), one trial per set:"))
        self.beyond.append(Table(("scenario", "set", "completed", "safety stop", "depth [mm]",
                                  "max osc. RMS [mm/s]", "finite"), tuple(rows)))  # fmt: skip
        self.row("fault scenarios: no NaN, no crash", "-",
                 f"{sum(r[-1] == 'yes' for r in rows)}/{len(rows)} trials finite", "all",
                 all(r[-1] == "yes" for r in rows))  # fmt: skip

    def stage_design(self) -> None:
        """Beyond the paper, its future work: the robustness metric, the design map, the
        recommended pair and a variable schedule, checked in simulation."""
        B = self.beyond
        dc = check_design(self.cfg.design_seeds, self.cfg.design_reps,
                          make_backend("process", 0), progress=self.progress)  # fmt: skip
        folder = self.out / "design"
        folder.mkdir()
        write_json(folder / "design_check.json", dc.to_dict())
        fig = MplFigure(figsize=(8.0, 5.6))
        ax = fig.subplots()
        plot_design(
            dc.design,
            dc.recommendation,
            dc.placed,
            ax=ax,
            title="Design map, iiwa7 as simulated: worst-case gain margin over the box",
        )
        fig.tight_layout()
        fig.savefig(folder / "design_map.png", dpi=110)
        B.append(Heading("Design: a robustness metric and an optimal admittance", 3))
        B.append(Paragraph(
            "The paper's future work. The robustness metric is the worst-case gain margin over "
            "the whole uncertainty box (m_eq ∈ [0, 5] kg, b_eq ∈ [0, 41] N·s/m, k_eq ∈ [401, "
            "17000] N/m), searched beyond the corners; for every pair here the worst case is the "
            "corner m_eq = b_eq = 0, k_eq = 17000. The recommendation is the pair with the "
            "lowest parasitic cost C that keeps set II's margin, on the robot as simulated; the "
            "schedule is light while driving and robust from contact on (its switching checked "
            "stable by a common quadratic Lyapunov function). The measured margin is the scale of "
            "(m, b) at which contact episodes at the worst case lose stability."
        ))  # fmt: skip
        rows = []
        for c in dc.candidates:
            cells = [c.name, f"{c.pair.m:.3g}", f"{c.pair.b:.4g}", f"{c.margin_db:.2f}"]
            meas = [m for m in dc.margins if m.name == c.name or m.name.startswith(c.name + ":")]
            cells.append(" / ".join(f"{m.measured_db:.2f}" for m in meas) or "-")
            for f, _, _, scale, _ in METRICS:
                mean, sd, n = dc.stats(c.name, f)
                cells.append(f"{mean * scale:.3g}" + (f" ± {sd * scale:.2g}" if n > 1 else ""))
            rows.append(tuple(cells))
        B.append(Table(("pair", "m [kg]", "b [N·s/m]", "predicted margin [dB]",
                        "measured margin [dB]",
                        *[f"{label} [{unit}]" for _, label, unit, _, _ in METRICS]),
                       tuple(rows)))  # fmt: skip
        n = len(self.cfg.design_seeds) * self.cfg.design_reps
        B.append(Paragraph(f"Trials per pair: {n} (mean ± standard deviation"
                           + (")." if n > 1 else "; one trial: no spread).")))  # fmt: skip
        ok, why = dc.beats_set_ii()
        rec = dc.recommended
        self.row(
            "design: the recommended pair beats set II on driving at no loss of robustness",
            "(future work)", f"m = {rec.m_kg:.2f} kg, b = {rec.b_N_s_per_m:.1f} N·s/m: "
            + ("yes" if ok else "no: " + "; ".join(why)),
            "F_h, E_h lower, v higher; margin ≥ set II's", ok if n > 1 else None,
        )  # fmt: skip
        for m in dc.margins:
            self.row(f"design: measured vs predicted worst-case gain margin, {m.name}",
                     f"{m.predicted_db:.2f} dB", f"{m.measured_db:.2f} dB", "±0.2 dB",
                     abs(m.measured_db - m.predicted_db) <= 0.2)  # fmt: skip
        self._fig(folder / "design_map.png", "design_map.png",
                  "The design map: worst-case gain margin over the box (filled), the parasitic "
                  "cost C (lines), the Pareto set, the recommended pair and sets I–III.",
                  into=B)  # fmt: skip

    def stage_arm_physics(self) -> None:
        """Beyond the paper (issue 14): the arm as physical as public data allow
        (``cfg.physical_robot``): T_i at θ_nom with and without payload beside the paper's, the
        arm's stiffness at the tip, b_min's sensitivity to the joints' physics, and the robust
        region over the task's workspace."""
        B, cfg, name = self.beyond, self.cfg, self.cfg.physical_robot
        sw = cfg.physics_sweep()
        folder = self.out / "arm_physics"
        folder.mkdir()
        B.append(Heading(f"The arm's physics and the task's workspace (robot {name})", 3))
        B.append(Paragraph(
            f"Everything else in this report is the default robot {self.robot.name}, whose "
            "joints are ideal (no friction, armature or elasticity). Robot "
            f"{name} has the same kinematics, tool and scene with joint friction (Coulomb + "
            "viscous), armature and series elasticity (a rotor, a spring and a damper to each "
            "link) as parameters of its definition, each with its source or stated assumption "
            f"(scenarios/robots/{name}.toml; none is an iiwa 7 measurement). Its JPC measures "
            "and drives the motor side, as a real joint servo: the command prefilter is the "
            "paper's T_i (what FRI's interpolation and trajectory smoothing do to a command, "
            "identified by the paper from commanded to measured position), the servo is a "
            "stiff computed-torque loop on the rotor that adds nothing measurable to T_i below "
            "20 Hz; the link behind the spring has dynamics of its own."
            + (f" Quick mode: the sweeps have {sw.nfreq} frequencies from {sw.fmin:g} Hz "
               f"(full: 25 from 0.01 Hz), the tip stiffness {len(cfg.stiffness_freqs_hz)} "
               f"frequencies, the sensitivity {len(cfg.sens_scales)} joint stiffnesses and "
               f"{len(cfg.sens_tool_extra_kg)} tool masses"
               + ("" if cfg.sens_assumptions else " without the one-at-a-time assumptions")
               + f", the workspace {len(cfg.workspace_poses or ())} of the task's poses "
               f"(full: all) on a {cfg.workspace_n_m} x {cfg.workspace_n_b} (m, b) grid "
               "(full: 24 x 48)." if cfg.quick else "")
        ))  # fmt: skip
        self._physics_identification(folder / "identification", name)
        self._physics_stiffness(folder / "tip_stiffness", name)
        self._physics_sensitivity(folder / "sensitivity", name)
        self._physics_workspace(folder / "workspace", name)

    def _physics_identification(self, folder: Path, name: str) -> None:
        B = self.beyond
        folder.mkdir()
        study = payload_study(name, config=self.cfg.physics_sweep())
        write_json(folder / "payload_study.json", study_to_dict(study))
        paper = paper_joint_tfs()
        rows = []
        for label, cases in study.items():
            for jc in cases:
                t, f = paper[jc.joint], jc.fit
                db, deg, ok = case_check(jc)
                # The check is the arm as the paper identified it (no payload); with a
                # payload the deviation is what the sweep measures the arm change: no verdict.
                nominal = label == "nominal"
                self.row(
                    f"{name}: T{jc.joint} at θ_nom, {label} (motor side), 0.01–20 Hz vs paper",
                    f"({t.b1:g} s + {t.b0:g})/(s² + {t.a1:g} s + {t.a0:g})",
                    f"({f.b1:.4g} s + {f.b0:.4g})/(s² + {f.a1:.4g} s + {f.a0:.4g}); "
                    f"{db:.2f} dB, {deg:.2f}°",
                    "≤ 0.5 dB, ≤ 3°" if nominal else "- (the payload's effect, measured)",
                    ok if nominal else None,
                )  # fmt: skip
                rows.append((label, f"T{jc.joint}", "motor", f"{f.b1:.2f}", f"{f.b0:.1f}",
                             f"{f.a1:.2f}", f"{f.a0:.1f}", f"{db:.2f}", f"{deg:.2f}"))  # fmt: skip
                if jc.fit_link is not None:
                    fl = jc.fit_link
                    rows.append((label, f"T{jc.joint}", "link", f"{fl.b1:.2f}", f"{fl.b0:.1f}",
                                 f"{fl.a1:.2f}", f"{fl.a0:.1f}", f"{jc.max_db_link:.2f}",
                                 f"{jc.max_deg_link:.2f}"))  # fmt: skip
        for j, t in paper.items():
            rows.append(("paper", f"T{j}", "-", f"{t.b1:g}", f"{t.b0:g}", f"{t.a1:g}",
                         f"{t.a0:g}", "-", "-"))  # fmt: skip
        B.append(Paragraph(
            "T_i identified at θ_nom by the sine sweep on the physical arm: without payload, with "
            "a 5 kg hand the controller's model does not know, and with a 2 kg heavier tool (its "
            "load data not updated). The motor side is what the JPC and FRI measure and what the "
            "paper's T_i are compared with (the larger of the fit's deviation over 0.01–20 Hz and "
            "the measured points'); the link side (measured points' deviation) shows the joints' "
            "own resonance, which the motor-side measurement does not see."
        ))  # fmt: skip
        B.append(Table(("case", "T_i", "side", "b1", "b0", "a1", "a0", "max dB vs paper",
                        "max deg vs paper"), tuple(rows)))  # fmt: skip
        plot_payload_study(study, folder / "payload_bode.png")
        self._fig(folder / "payload_bode.png", "arm_physics_payload_bode.png",
                  f"{name}: T2, T4, T6 measured (markers) and fitted (dashed) on the motor side "
                  "without payload, with the hand and with the heavier tool, beside the paper's "
                  "(grey). Measured points near the links' resonance can exceed the tolerance "
                  "where the smooth 2/1 fit does not; the check takes the larger.",
                  into=B)  # fmt: skip

    def _physics_stiffness(self, folder: Path, name: str) -> None:
        B = self.beyond
        folder.mkdir()
        robots = (self.robot.name, name)
        tab = tip_stiffness_table(robots, self.cfg.stiffness_freqs_hz)
        write_json(folder / "tip_stiffness.json", tab)
        f = tab[name]["f_hz"]
        rows = []
        for i, fi in enumerate(f):
            cells = ["static" if fi == 0.0 else f"{fi:g}", "∞ (rigid arm assumed)"]
            for r in robots:
                cells += [
                    f"{tab[r]['model_N_per_m'][i]:.3g}",
                    f"{tab[r]['simulated_N_per_m'][i]:.3g}",
                ]
            rows.append(tuple(cells))
        B.append(Paragraph(
            "The arm's stiffness |F/X| at the bit tip along the drilling axis [N/m], the JPC "
            "holding θ_nom: from the small-signal model of the simulated arm and measured in the "
            "simulation (a sinusoidal force at the tip). The paper's analysis assumes that "
            "external forces do not move the arm; the board (1.66e4 N/m) is in series with it."
        ))  # fmt: skip
        head = ("f [Hz]", "paper", *(f"{r} {k}" for r in robots for k in ("model", "simulated")))
        B.append(Table(head, tuple(rows)))
        band = [i for i, fi in enumerate(f) if 1.0 <= fi <= 20.0]
        for r in robots:
            ks = tab[r]["simulated_N_per_m"]
            lo = min(ks[i] for i in band) if band else float("nan")
            self.row(
                f"arm stiffness at the tip along the axis, {r}: static / lowest over 1–20 Hz",
                "∞ (the analysis: external forces do not move the arm)",
                f"{ks[0]:.3g} / {lo:.3g} N/m (simulated)" if f[0] == 0.0 else f"{lo:.3g} N/m",
                "informational", None,
            )  # fmt: skip

    def _physics_sensitivity(self, folder: Path, name: str) -> None:
        B, cfg = self.beyond, self.cfg
        sens = sensitivity_report(folder, name, cfg.sens_scales, cfg.sens_tool_extra_kg,
                                  cfg.sens_assumptions)  # fmt: skip
        header, rows = sensitivity_rows(sens)
        src = dict(sens.assumptions)
        phys, ideal = src["sourced values"], src["ideal joints (today's default)"]
        keys = header[1:]
        for m in MASSES_KG:
            ks = [k for k in keys if k.startswith(f"m={m:g},")]
            self.row(
                f"b_min at m = {m:g}, k_eq = 17000 (corners (0,0), (5,41)), the robot as "
                f"simulated: {name} vs {self.robot.name}",
                "-",
                " / ".join(f"{phys[k]:.0f}" for k in ks) + " vs "
                + " / ".join(f"{ideal[k]:.0f}" for k in ks) + " N·s/m",
                "informational", None,
            )  # fmt: skip

        def spread(items) -> str:
            out = []
            for k in keys:
                v = [r[k] for *_, r in items]
                out.append(f"{k}: {np.nanmin(v):.0f}–{np.nanmax(v):.0f}")
            return "; ".join(out)

        def moved(items) -> str:
            base = ideal if items is sens.tool_ideal else phys
            d = [abs(r[k] - base[k]) for *_, r in items for k in keys]
            return f"{np.nanmax(d):.0f}"

        B.append(Paragraph(
            f"Sensitivity of b_min [N·s/m] (k_eq = 17000 N/m, the analysis of the robot as the "
            f"contact episodes run it) to the joints' physics of {name}. Over joint stiffness "
            f"x{min(cfg.sens_scales):g}–x{max(cfg.sens_scales):g} of the sourced values: "
            f"{spread(sens.stiffness)}. Over the tool's mass beyond the F_int sensor "
            f"({sens.tool[0][1]:.2f}–{sens.tool[-1][1]:.2f} kg): {spread(sens.tool)} (ideal "
            f"joints: {spread(sens.tool_ideal)}). The largest shift of b_min from the sourced "
            f"values is {moved(sens.stiffness)} N·s/m over the joint stiffness and "
            f"{moved(sens.tool)} over the tool's mass; with ideal joints the tool's mass moves "
            f"it by at most {moved(sens.tool_ideal)}."
        ))  # fmt: skip
        B.append(Table(header, rows))
        self._fig(folder / "sensitivity.png", "arm_physics_sensitivity.png",
                  f"{name}: b_min at m = 20 and 50 kg, corners (0, 0) and (5, 41), against the "
                  "joint stiffness (left) and the tool's mass beyond the sensor (right; dashed: "
                  "ideal joints).", into=B)  # fmt: skip

    def _physics_workspace(self, folder: Path, name: str) -> None:
        B, cfg = self.beyond, self.cfg
        folder.mkdir()
        robot = load_named_robot(name)
        dyn = load_joint_dynamics(robot.joint_dynamics, robot.n_joints)
        poses, dropped = task_poses(robot)
        if cfg.workspace_poses is not None:
            poses = select_poses(poses, cfg.workspace_poses)
        terms = [pose_terms(robot, dyn, p.q) for p in poses]
        loops: dict = {}

        def loop_at(p, k):
            if (p.label, k) not in loops:
                loops[p.label, k] = episode_loop_at(robot, p.q, k)
            return loops[p.label, k]

        wmap = workspace_map(poses, terms, loop_at,
                             m_grid=np.linspace(2.0, 60.0, cfg.workspace_n_m),
                             b_grid=np.geomspace(20.0, 5000.0, cfg.workspace_n_b))  # fmt: skip
        write_json(folder / "workspace_map.json", {
            "robot": name, **wmap.to_dict(),
            "dropped": [{"label": lab, "reason": why} for lab, why in dropped]})  # fmt: skip
        plot_workspace(wmap, folder / "workspace_map.png",
                       f"{name}: the task's workspace ({len(poses)} poses)")  # fmt: skip
        over = wmap.b_min_over_task()
        parts = []
        for j, m in enumerate(wmap.masses):
            col = wmap.b_min[:, j]
            worst = wmap.worst_pose(j)
            parts.append(f"At m = {m:g} kg the lowest robust b ranges over "
                         f"{np.nanmin(col):.0f}–{np.nanmax(col):.0f} N·s/m (least favourable "
                         f"pose: {worst.label}; robust at every pose: b ≥ "
                         f"{over[j]:.0f})")  # fmt: skip
            self.row(f"workspace ({name}, {len(poses)} poses): lowest b robust at every pose, "
                     f"m = {m:g}", "-",
                     f"{over[j]:.0f} N·s/m (per pose {np.nanmin(col):.0f}–"
                     f"{np.nanmax(col):.0f}; worst {worst.label})",
                     "informational", None)  # fmt: skip
        verdicts = []
        for sname, st in load_sets().items():
            ok = robust_at_poses(poses, loop_at, st.m, st.b)
            verdicts.append(f"set {sname} {'is' if all(ok) else 'is NOT'} ({sum(ok)}/{len(ok)} "
                            "poses)")  # fmt: skip
            self.row(f"workspace ({name}): set {sname} (m={st.m:g}, b={st.b:g}) robustly stable "
                     "at every task pose", "-",
                     f"{'yes' if all(ok) else 'no'} ({sum(ok)}/{len(ok)} poses)",
                     "informational", None)  # fmt: skip
        dropped_txt = f" ({len(dropped)} dropped as unreachable)" if dropped else ""
        B.append(Paragraph(
            f"The robust region over the task's workspace for {name}: {len(poses)} poses"
            f"{dropped_txt} (drive path, hole locations, start poses around θ_nom), each "
            "analysed as the robot is simulated there, robust = stable at every corner of the "
            "paper's human bounds and at k_eq = 401 and 17000 N/m. "
            + "; ".join(parts) + ". Over the whole task, " + ", ".join(verdicts)
            + " robustly stable."
        ))  # fmt: skip
        self._fig(folder / "workspace_map.png", "arm_physics_workspace_map.png",
                  f"{name}: k_i along the axis per pose, the per-pose lowest robust b at m = 20 "
                  "and 50 kg, and the (m, b) robustly stable at every pose of the task (green).",
                  into=B)  # fmt: skip

    # --- report --------------------------------------------------------------------------
    def write_report(self, wall: float) -> tuple[Path, Path]:
        versions = []
        for pkg in ("mujoco", "pin", "numpy", "scipy", "control", "rerun-sdk", "matplotlib"):
            try:
                versions.append(f"{pkg} {importlib.metadata.version(pkg)}")
            except importlib.metadata.PackageNotFoundError:
                versions.append(f"{pkg} (not installed)")
        n_pass = sum(r.passed is True for r in self.rows)
        n_fail = sum(r.passed is False for r in self.rows)
        blocks: list[Block] = [
            Heading(
                "Reproduction of Aydin, Sirintuna, Basdogan: collaborative drilling with a "
                "cobot using an admittance controller",
                1,
            ),
            Paragraph(
                f"Mode: {'quick (coarse grids, one trial per set)' if self.cfg.quick else 'full'}; "
                f"seed {self.cfg.seed}. {n_pass} checks pass, {n_fail} fail."
            ),
            Heading("The paper's numbers beside ours"),
            Table(
                ("quantity", "paper", "this project", "tolerance", "verdict"),
                tuple(r.cells() for r in self.rows),
            ),
            Heading("Figures"),
            *self.figures,
            Heading("Beyond the paper"),
            *self.beyond,
            Heading("Run metadata"),
            Table(
                ("stage", "wall time [s]"),
                tuple((k, f"{v:.1f}") for k, v in self.stage_times.items())
                + (("total", f"{wall:.1f}"),),
            ),
            Paragraph("Python " + platform.python_version() + "; " + ", ".join(versions) + "."),
        ]
        md = self.out / "report.md"
        md.write_text(to_markdown(blocks))
        page = self.out / "report.html"
        page.write_text(to_html(blocks, self.out, "cobot_drill reproduction report"))
        write_json(
            self.out / "report.json",
            {
                "rows": [dataclasses.asdict(r) for r in self.rows],
                "stage_times_s": self.stage_times,
                "wall_time_s": wall,
                "quick": self.cfg.quick,
                "seed": self.cfg.seed,
            },
        )
        return md, page

    def run(self) -> tuple[Path, Path]:
        t0 = time.perf_counter()
        self.out.mkdir(parents=True, exist_ok=True)  # a run folder claimed by the caller
        self._stage("identification of T2, T4, T6 and G", self.stage_identification)
        self._stage("stability, transparency and allowable maps", self.stage_analysis)
        self._stage("drilling trials of sets I-III", self.stage_trials)
        self._stage("beyond the paper: simulation vs analysis, faults", self.stage_validation)
        self._stage("beyond the paper: design of the admittance", self.stage_design)
        self._stage("beyond the paper: arm physics and workspace", self.stage_arm_physics)
        return self.write_report(time.perf_counter() - t0)
