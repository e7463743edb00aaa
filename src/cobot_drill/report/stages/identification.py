"""Stage 1: T2, T4, T6 and G identified by sine sweeps on the simulated arm, beside the paper's."""

from __future__ import annotations

import dataclasses

import numpy as np

from cobot_drill import constants as C
from cobot_drill.analysis.plant import paper_phase_margin_deg, paper_weights
from cobot_drill.control.joint_dynamics import paper_joint_tfs
from cobot_drill.control.jpc import load_joint_dynamics
from cobot_drill.identification import identify, write_outputs
from cobot_drill.identification.fit import max_deviation, tf21_response
from cobot_drill.model.kinematics import Kinematics
from cobot_drill.report.stages.common import Context, Figures, Row, Section

TITLE = "identification of T2, T4, T6 and G"
F_CHECK_HZ = np.logspace(np.log10(0.01), np.log10(20.0), 200)  # where T_i(jω) are compared [Hz]
CAPTIONS = {
    "bode_joints.png": "Magnitude and phase of joints 2, 4, 6, measured points and 2/1 fits (the "
    "paper's Figure 'Magnitude and phase angle ... for joints 2, 4, 6'). Ours measure the "
    "simulated arm, whose JPC has the paper's T_i as reference dynamics, so the fits land on the "
    "paper's; the data scatter of a real robot is absent.",
    "G_rootlocus_bode.png": "Root locus and Bode plot of the identified G with the phase margin "
    "marked (the paper's Figure on G, 136°).",
}


@dataclasses.dataclass(frozen=True)
class FitCheck:
    """One joint's fit (b1, b0, a1, a0) beside the paper's, and |T_fit/T_paper| over F_CHECK_HZ."""

    joint: int
    fit: tuple[float, float, float, float]
    paper: tuple[float, float, float, float]
    max_db: float  # largest magnitude deviation [dB]
    max_deg: float  # largest phase deviation [deg]


@dataclasses.dataclass(frozen=True)
class Result:
    k: dict[int, float]  # k_i of G = Σ k_i T_i at θ_nom, paper's reference point, by joint
    fits: tuple[FitCheck, ...]
    phase_margin_deg: float  # of the identified G
    ident: object  # identification.Identification, written by plot


def compute(ctx: Context) -> Result:
    robot = ctx.robot
    k = Kinematics(robot).jacobian_coefficients(robot.q_nom, C.SITE_PAPER_REF)
    dynamics = load_joint_dynamics(robot.joint_dynamics, robot.n_joints)
    ident = identify(robot, dynamics, ctx.cfg.sweep(), robot.q_nom)
    fits = []
    for j, fit in ident.fits.items():
        tp = paper_joint_tfs()[j]
        ours, paper = (fit.b1, fit.b0, fit.a1, fit.a0), (tp.b1, tp.b0, tp.a1, tp.a0)
        H_fit = tf21_response(np.array(ours), F_CHECK_HZ)
        H_pap = tf21_response(np.array(paper), F_CHECK_HZ)
        fits.append(FitCheck(j, ours, paper, *max_deviation(H_fit / H_pap)))
    weights = {j: float(k[j - 1]) for j in paper_weights()}
    return Result(weights, tuple(fits), ident.G.phase_margin_deg(), ident)


def plot(res: Result, ctx: Context) -> Figures:
    folder = ctx.out / "identification"
    write_outputs(res.ident, folder)
    return {
        png.name: ctx.figure(
            png,
            f"identification_{png.name}",
            CAPTIONS.get(png.name, f"{png.stem} (identification output)"),
        )
        for png in sorted(folder.glob("*.png"))
    }


def section(res: Result, ctx: Context, figs: Figures) -> Section:
    rows = []
    for j, kp in paper_weights().items():
        ours = res.k[j]
        ok = abs(ours - kp) <= 5e-4
        rows.append(Row(f"k{j} (eq. G = Σ k_i T_i)", f"{kp:+.4f}", f"{ours:+.4f}", "±0.0005", ok))
    for fc in res.fits:
        for name, ours, paper in zip(("b1", "b0", "a1", "a0"), fc.fit, fc.paper, strict=True):
            ok = abs(ours / paper - 1) <= 0.05
            rows.append(Row(f"T{fc.joint} {name}", f"{paper:g}", f"{ours:.4g}", "±5 %", ok))
        ours = f"{fc.max_db:.3f} dB, {fc.max_deg:.2f}°"
        ok = fc.max_db <= 0.5 and fc.max_deg <= 3.0
        q = f"T{fc.joint}(jω) 0.01–20 Hz, fit vs paper"
        rows.append(Row(q, "-", ours, "≤ 0.5 dB, ≤ 3°", ok))
    pm, pm_paper = res.phase_margin_deg, paper_phase_margin_deg()
    ok = abs(pm - pm_paper) <= 2.0
    rows.append(Row("phase margin of identified G", f"{pm_paper:g}°", f"{pm:.1f}°", "±2°", ok))
    return Section(rows=tuple(rows), figures=tuple(figs.values()))
