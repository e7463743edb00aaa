"""T_i with the operator's hand and a heavier tool the controller does not know, and the arm's
stiffness at the tip. Methods: docs/identification.md."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure

from cobot_drill.analysis.arm_model import tip_compliance
from cobot_drill.control.joint_dynamics import paper_joint_tfs
from cobot_drill.control.jpc import DT, JointPositionController, load_joint_dynamics
from cobot_drill.identification.fit import Fit21, fit_tf21, max_deviation
from cobot_drill.identification.plant import arm_model
from cobot_drill.identification.report import bode, bode_labels, identify
from cobot_drill.identification.sweep import SweepConfig, SweepRig
from cobot_drill.model.robot import RobotModel
from cobot_drill.model.robots import build_robot, load_named_robot
from cobot_drill.world.sim import ArmSimulator

#: The cases of the study: (label, payload).
DEFAULT_CASES: tuple[tuple[str, SweepRig], ...] = (
    ("nominal", SweepRig()),
    ("hand 5 kg", SweepRig(hand_kg=5.0)),
    ("tool +2 kg", SweepRig(tool_extra_kg=2.0)),
)

#: Frequencies of the tip stiffness [Hz] (0: static).
STIFFNESS_FREQS_HZ = (0.0, 1.0, 2.0, 3.0, 5.0, 8.0, 10.0, 15.0, 20.0)
#: The band of the issue's check of T_i against the paper's (0.01-20 Hz) [Hz].
CHECK_BAND_HZ = np.geomspace(0.01, 20.0, 200)
#: The issue's tolerance on T_i against the paper's: magnitude [dB], phase [deg].
CHECK_TOL_DB, CHECK_TOL_DEG = 0.5, 3.0


@dataclasses.dataclass(frozen=True, eq=False)
class JointCase:
    """One joint in one case: the 2/1 fit of the reported response and its points' largest
    deviation from the paper's T_i [dB, deg] (NaN: no paper T_i); ``*_link``: elastic joints'
    link (None / NaN otherwise); ``freqs_hz``, ``H``: the unflagged points (None: not kept)."""

    joint: int
    fit: Fit21
    max_db: float
    max_deg: float
    fit_link: Fit21 | None = None
    max_db_link: float = float("nan")
    max_deg_link: float = float("nan")
    freqs_hz: np.ndarray | None = None
    H: np.ndarray | None = None


def _deviation(f: np.ndarray, H: np.ndarray, paper) -> tuple[float, float]:
    if paper is None:
        return float("nan"), float("nan")
    return max_deviation(H / paper.freqresp(f))


def payload_study(
    robot: str = "iiwa7_physical",
    cases: Sequence[tuple[str, SweepRig]] = DEFAULT_CASES,
    config: SweepConfig | None = None,
    spec=None,
) -> dict[str, list[JointCase]]:
    """label -> a :class:`JointCase` per joint: T_i at θ_nom for every (label, payload) case;
    ``spec``: a definition changed in code (overrides ``robot``)."""
    r = load_named_robot(robot) if spec is None else build_robot(spec)
    dyn = load_joint_dynamics(r.joint_dynamics, r.n_joints)
    config = config or SweepConfig()
    paper = paper_joint_tfs()
    out: dict[str, list[JointCase]] = {}
    for label, rig in cases:
        rig = dataclasses.replace(rig, spec=spec)
        ident = identify(r, dyn, config, r.q_nom, rig=rig)
        rows = []
        for j, frf in ident.sweep.frf.items():
            ok = ~frf.flagged
            f = frf.freqs_hz[ok]
            db, deg = _deviation(f, frf.H[ok], paper.get(j))
            row = JointCase(joint=j, fit=ident.fits[j], max_db=db, max_deg=deg, freqs_hz=f,
                            H=frf.H[ok])  # fmt: skip
            if frf.H_link is not None:
                fl = fit_tf21(f, frf.H_link[ok])
                dbl, degl = _deviation(f, frf.H_link[ok], paper.get(j))
                row = dataclasses.replace(row, fit_link=fl, max_db_link=dbl, max_deg_link=degl)
            rows.append(row)
        out[label] = rows
    return out


def fit_deviation(fit: Fit21, joint: int, f_hz: np.ndarray = CHECK_BAND_HZ) -> tuple[float, float]:
    """The fit's largest deviation from the paper's T_``joint`` over ``f_hz`` [dB, deg] (NaN:
    the paper has no T_i for this joint)."""
    return _deviation(np.asarray(f_hz, dtype=float), fit.freqresp(f_hz),
                      paper_joint_tfs().get(joint))  # fmt: skip


def case_check(row: JointCase) -> tuple[float, float, bool]:
    """The check of a case's joint (reported position): the larger of the fit's deviation from
    the paper's T_i over 0.01-20 Hz and the points' [dB, deg], and whether within 0.5 dB, 3 deg."""
    fdb, fdeg = fit_deviation(row.fit, row.joint)
    db, deg = max(fdb, row.max_db), max(fdeg, row.max_deg)
    return db, deg, bool(db <= CHECK_TOL_DB and deg <= CHECK_TOL_DEG)


def plot_payload_study(study: dict[str, list[JointCase]], path) -> None:
    """Bode plot of each case's points and fit beside the paper's T_i, a column per joint."""
    paper = paper_joint_tfs()
    joints = [r.joint for r in next(iter(study.values()))]
    f = CHECK_BAND_HZ
    fig = Figure(figsize=(4.2 * len(joints), 6.0))
    axes = fig.subplots(2, len(joints), squeeze=False)
    for col, j in enumerate(joints):
        am, ap = axes[0, col], axes[1, col]
        if j in paper:
            bode(am, ap, f, paper[j].freqresp(f), "k-", "paper", unwrap=False, lw=2.5, alpha=0.4)
        for i, (label, rows) in enumerate(study.items()):
            row = next(r for r in rows if r.joint == j)
            bode(am, ap, f, row.fit.freqresp(f), f"C{i}--", label, unwrap=False, lw=1.2)
            if row.H is not None:
                bode(am, ap, row.freqs_hz, row.H, f"C{i}o", unwrap=False, ms=3)
        am.set_title(f"T{j} (reported)", fontsize=9)
        bode_labels(am, ap)
        am.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def payload_table(study: dict[str, list[JointCase]]) -> str:
    """The study as a text table, the paper's T_i beside each case's fit."""
    paper = paper_joint_tfs()
    lines = [f"{'case':12} {'joint':>5} {'':8} {'b1':>8} {'b0':>8} {'a1':>8} {'a0':>8} "
             f"{'max dB':>7} {'max deg':>7}"]  # fmt: skip
    for label, rows in study.items():
        for row in rows:
            for side, fit, db, deg in (("reported", row.fit, row.max_db, row.max_deg),
                                       ("link", row.fit_link, row.max_db_link,
                                        row.max_deg_link)):  # fmt: skip
                if fit is None:
                    continue
                lines.append(f"{label:12} {row.joint:>5} {side:8} {fit.b1:8.2f} {fit.b0:8.1f} "
                             f"{fit.a1:8.2f} {fit.a0:8.1f} {db:7.2f} {deg:7.2f}")  # fmt: skip
    for j, t in paper.items():
        lines.append(f"{'paper':12} {j:>5} {'':8} {t.b1:8.2f} {t.b0:8.1f} {t.a1:8.2f} {t.a0:8.1f}")
    return "\n".join(lines)


def study_to_dict(study: dict[str, list[JointCase]]) -> dict:
    """JSON-ready form of :func:`payload_study`."""

    def fit(f: Fit21 | None):
        return None if f is None else {"num": f.num, "den": f.den, "fit_percent": f.fit_percent}

    return {
        label: [{"joint": r.joint, "fit": fit(r.fit), "max_db_vs_paper": r.max_db,
                 "max_deg_vs_paper": r.max_deg, "fit_link": fit(r.fit_link),
                 "max_db_link_vs_paper": r.max_db_link,
                 "max_deg_link_vs_paper": r.max_deg_link,
                 "points": None if r.H is None else {
                     "f_hz": r.freqs_hz.tolist(), "H_re": r.H.real.tolist(),
                     "H_im": r.H.imag.tolist()}} for r in rows]
        for label, rows in study.items()
    }  # fmt: skip


def model_tip_stiffness(
    robot: RobotModel, f_hz: Sequence[float] = STIFFNESS_FREQS_HZ, q: np.ndarray | None = None
) -> np.ndarray:
    """The JPC-held arm's tip stiffness F/X along the axis [N/m] (complex) of the model."""
    return 1.0 / tip_compliance(arm_model(robot, q=q), np.asarray(f_hz, dtype=float))


def simulated_tip_stiffness(
    robot: RobotModel, f_hz: float, force_N: float = 5.0, periods: int = 4, settle_s: float = 1.5
) -> complex:
    """The tip's stiffness F/X along the axis at ``f_hz`` [N/m] (complex; 0 Hz: static) measured
    in simulation: the JPC holds θ_nom, ``force_N``·sin(2πft) along the axis at the tip, the
    displacement's DFT over ``periods`` whole periods after ``settle_s`` (0 Hz: the force ramped
    in and held, the settled deflection)."""
    dyn = load_joint_dynamics(robot.joint_dynamics, robot.n_joints)
    sim = ArmSimulator(robot, JointPositionController(robot, dyn))
    q = np.asarray(robot.q_nom, dtype=float)
    sim.reset(q)
    a = robot.drilling_axis
    site = robot.tcp_site
    for _ in range(100):
        sim.tick(q)
    p0 = sim.site_pos(site)[a]
    if f_hz == 0.0:  # raised-cosine ramp over 1 s (no vibration), then held
        n_ramp, n = round(1.0 / DT), round((1.0 + max(settle_s, 1.0)) / DT)
        force = [force_N * 0.5 * (1.0 - np.cos(np.pi * min(k / n_ramp, 1.0))) for k in range(n)]
    else:
        per = round(1.0 / (f_hz * DT))
        f = 1.0 / (per * DT)
        n_settle = per * int(np.ceil(settle_s * f))
        n = n_settle + periods * per
        force = [force_N * np.sin(2 * np.pi * f * k * DT) for k in range(n)]
    x = np.empty(n)
    F = np.zeros(3)
    for k in range(n):
        F[a] = force[k]
        sim.apply_force_at_site(site, F)
        sim.tick(q)
        x[k] = sim.site_pos(site)[a] - p0
    if f_hz == 0.0:
        return complex(force_N / x[-1])
    t = np.arange(n_settle, n) * DT
    e = np.exp(-2j * np.pi * f * t)
    # The force of tick k is held over [t_k, t_k + dt] (its centre t_k + dt/2); the
    # displacement is read at the tick's end, t_k + dt.
    Fw = np.sum(force_N * np.sin(2 * np.pi * f * t) * e) * np.exp(-1j * np.pi * f * DT)
    Xw = np.sum(x[n_settle:] * e) * np.exp(-2j * np.pi * f * DT)
    return complex(Fw / Xw)


def tip_stiffness_table(
    robots: Sequence[str] = ("iiwa7", "iiwa7_physical"), f_hz: Sequence[float] = STIFFNESS_FREQS_HZ
) -> dict:
    """|F/X| at the tip along the axis [N/m] per robot and frequency: model and simulation."""
    out = {}
    for name in robots:
        r = load_named_robot(name)
        km = model_tip_stiffness(r, f_hz)
        ks = [simulated_tip_stiffness(r, f) for f in f_hz]
        out[name] = {"f_hz": list(f_hz)}
        for side, k in (("model", km), ("simulated", ks)):
            out[name][f"{side}_N_per_m"] = [float(abs(v)) for v in k]
            out[name][f"{side}_phase_deg"] = [float(np.degrees(np.angle(v))) for v in k]
    return out
