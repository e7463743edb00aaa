"""Stage 6, beyond the paper: the physical arm (``cfg.physical_robot``) beside the ideal one: T_i
with and without payload, tip stiffness, b_min's sensitivity, the robust region over the task."""

from __future__ import annotations

import dataclasses

import numpy as np

from cobot_drill.analysis.workspace import (
    WorkspaceMap,
    plot_workspace,
    pose_terms,
    robust_at_poses,
    select_poses,
    task_poses,
    workspace_map,
)
from cobot_drill.control.joint_dynamics import paper_joint_tfs
from cobot_drill.control.jpc import load_joint_dynamics
from cobot_drill.control.parameter_sets import load_sets
from cobot_drill.experiments.session import run_sets
from cobot_drill.identification.payload import (
    DEFAULT_CASES,
    JointCase,
    case_check,
    payload_study,
    plot_payload_study,
    study_to_dict,
    tip_stiffness_table,
)
from cobot_drill.identification.plant import episode_loop_at
from cobot_drill.identification.sensitivity import (
    CORNERS,
    DAMPING_SCALES,
    MASSES_KG,
    Sensitivity,
    b_min_cell,
    run_sensitivity,
    sensitivity_rows,
    study_key,
    write_sensitivity,
)
from cobot_drill.model.robots import load_named_robot
from cobot_drill.report.compare import FindingCheck, check_findings
from cobot_drill.report.document import Heading, Paragraph, Table
from cobot_drill.report.findings import cached_robot
from cobot_drill.report.mechanism import MechanismResult, run_mechanism
from cobot_drill.report.stages.common import Context, Figures, Row, Section, info, paper_experiment
from cobot_drill.run.backends import make_backend
from cobot_drill.run.outputs import write_json

TITLE = "beyond the paper: arm physics and workspace"


@dataclasses.dataclass(frozen=True)
class Result:
    robot: str  # the physical robot's name
    study: dict[str, list[JointCase]]  # T_i per payload case (label → joints)
    stiffness: dict  # |F/X| at the tip [N/m] per robot: f_hz, model_N_per_m, simulated_N_per_m
    sensitivity: Sensitivity  # b_min against joint stiffness and tool mass (files written)
    n_poses: int  # the task's poses analysed
    dropped: tuple[tuple[str, str], ...]  # (label, reason) of poses out of reach
    workspace: WorkspaceMap
    sets_robust: dict[str, tuple[float, float, list[bool]]]  # set → (m, b, robust per pose)
    ideal_nominal: tuple[JointCase, ...]  # the default (ideal) arm's T_i at θ_nom
    findings: dict[str, tuple[FindingCheck, ...]]  # the paper's, per robot
    mechanism: MechanismResult  # A_V against ζ on the physical arm


def compute(ctx: Context) -> Result:
    cfg, name = ctx.cfg, ctx.cfg.physical_robot
    study = payload_study(name, config=cfg.physics_sweep())
    ideal = payload_study(cfg.ideal_robot, cases=DEFAULT_CASES[:1], config=cfg.physics_sweep())
    stiffness = tip_stiffness_table((cfg.ideal_robot, name), cfg.stiffness_freqs_hz)
    sens = run_sensitivity(
        name, cfg.sens_scales, cfg.sens_tool_extra_kg, cfg.sens_assumptions, DAMPING_SCALES
    )
    write_sensitivity(sens, ctx.out / "arm_physics" / "sensitivity")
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

    grids = (
        np.linspace(2.0, 60.0, cfg.workspace_n_m),
        np.geomspace(20.0, 5000.0, cfg.workspace_n_b),
    )
    parts = make_backend("process", 0).map(_pose_map, [(name, p, *grids) for p in poses])
    wmap = dataclasses.replace(
        parts[0], poses=tuple(poses), terms=tuple(terms),
        b_min=np.concatenate([w.b_min for w in parts]),
        robust=np.concatenate([w.robust for w in parts]),
    )  # fmt: skip
    sets = {
        n: (s.m, s.b, robust_at_poses(poses, loop_at, s.m, s.b)) for n, s in load_sets().items()
    }
    findings, mech = _experiment(ctx, name)
    return Result(name, study, stiffness, sens, len(poses), tuple(dropped), wmap, sets,
                  tuple(ideal["nominal"]), findings, mech)  # fmt: skip


def _pose_map(task: tuple, threads: int) -> WorkspaceMap:
    """A runner task: the workspace map of one pose, ``(robot name, pose, m_grid, b_grid)``."""
    name, pose, m_grid, b_grid = task
    robot = cached_robot(name)
    return workspace_map([pose], [None], lambda p, k: episode_loop_at(robot, p.q, k),
                         m_grid=m_grid, b_grid=b_grid)  # fmt: skip


def _findings(task: tuple, threads: int) -> tuple[FindingCheck, ...]:
    """A runner task: the paper's findings on one arm, ``(robot name, plans, material, trial
    configuration, reps)``."""
    robot, plans, material, trial_cfg, reps = task
    sets = run_sets(cached_robot(robot), plans, material, trial_cfg, reps)
    return tuple(check_findings(dict(zip([p.name for p in plans], sets, strict=True))))


def _experiment(ctx: Context, name: str) -> tuple[dict, MechanismResult]:
    """Sets I-III on both arms (one per process) and the A_V mechanism on the physical arm."""
    cfg = ctx.cfg
    human, trial_cfg, material, plans = paper_experiment(cfg.seed)
    backend, robots = make_backend("process", 0), (cfg.ideal_robot, name)
    checks = backend.map(_findings, [(r, plans, material, trial_cfg, cfg.reps) for r in robots])
    findings = dict(zip(robots, checks, strict=True))
    mech = run_mechanism(human, trial_cfg, material, seed=cfg.seed, reps=cfg.mechanism_reps,
                         backend=backend, robot=name)  # fmt: skip
    return findings, mech


def _experiment_blocks(res: Result, ctx: Context) -> list:
    """The findings side by side, and the physical arm's dominant poles against A_V."""
    robots = tuple(res.findings)
    rows = tuple(
        (gs[0].finding, *(f"{'holds' if g.holds else 'does not hold'}: {g.detail}" for g in gs))
        for gs in zip(*res.findings.values(), strict=True)
    )
    mech = res.mechanism
    pts = tuple(
        (p.label, f"{p.m:g}", f"{p.b:g}", f"{p.zeta:.3f}", f"{p.f_hz:.2f}",
         f"{1e3 * float(np.mean(p.A_V)):.3f}")
        for p in mech.points
    )  # fmt: skip
    n = ctx.cfg.reps
    return [
        Paragraph(
            f"The paper's experiment on both arms (sets I–III, {n} trial(s) each, seed "
            f"{ctx.cfg.seed}, the default operator): which of the paper's findings these trials "
            "show."
        ),
        Table(("finding", *robots), rows),
        Paragraph(
            f"The paper's mechanism for 'A_V larger for III' on {res.robot}: the damping ratio ζ "
            "of the least-damped pole of its loop (analysis of the robot as simulated, "
            f"k_eq = {mech.k_eq:g} N/m) and A_V in penetration (mean over "
            f"{ctx.cfg.mechanism_reps} trial(s)); Spearman ρ(ζ, A_V) = {mech.rho:+.2f} "
            f"(p = {mech.p_value:.3g})."
        ),
        Table(("pair", "m [kg]", "b [N·s/m]", "ζ", "f [Hz]", "A_V [mm/s]"), pts),
    ]


def plot(res: Result, ctx: Context) -> Figures:
    name, folder = res.robot, ctx.out / "arm_physics"
    ident = ctx.folder("arm_physics", "identification")
    tip = ctx.folder("arm_physics", "tip_stiffness")
    ws = ctx.folder("arm_physics", "workspace")
    write_json(ident / "payload_study.json", study_to_dict(res.study))
    plot_payload_study(res.study, ident / "payload_bode.png")
    write_json(tip / "tip_stiffness.json", res.stiffness)
    dropped = [{"label": lab, "reason": why} for lab, why in res.dropped]
    wmap = {"robot": name, **res.workspace.to_dict(), "dropped": dropped}
    write_json(ws / "workspace_map.json", wmap)
    title = f"{name}: the task's workspace ({res.n_poses} poses)"
    plot_workspace(res.workspace, ws / "workspace_map.png", title)
    return {
        "payload": ctx.figure(
            ident / "payload_bode.png",
            "arm_physics_payload_bode.png",
            f"{name}: T2, T4, T6 measured (markers) and fitted (dashed), the reported (link) "
            "position, without payload, with the hand and with the heavier tool, beside the "
            "paper's (grey). The check takes the larger of the fit's and the measured points' "
            "deviation.",
        ),
        "sensitivity": ctx.figure(
            folder / "sensitivity" / "sensitivity.png",
            "arm_physics_sensitivity.png",
            f"{name}: b_min at m = 20 and 50 kg, corners (0, 0) and (5, 41), against the joint "
            "stiffness (left), the joint damping (middle) and the tool's mass beyond the sensor "
            "(right; dashed: ideal joints).",
        ),
        "workspace": ctx.figure(
            ws / "workspace_map.png",
            "arm_physics_workspace_map.png",
            f"{name}: k_i along the axis per pose, the per-pose lowest robust b at m = 20 and "
            "50 kg, and the (m, b) robustly stable at every pose of the task (green).",
        ),
    }


def _intro(res: Result, ctx: Context) -> Paragraph:
    cfg, name, sw = ctx.cfg, res.robot, ctx.cfg.physics_sweep()
    quick = ""
    if cfg.quick:
        quick = (
            f" Quick mode: the sweeps have {sw.nfreq} frequencies from {sw.fmin:g} Hz (full: 25 "
            f"from 0.01 Hz), the tip stiffness {len(cfg.stiffness_freqs_hz)} frequencies, the "
            f"sensitivity {len(cfg.sens_scales)} joint stiffnesses and "
            f"{len(cfg.sens_tool_extra_kg)} tool masses"
            + ("" if cfg.sens_assumptions else " without the one-at-a-time assumptions")
            + f", the workspace {len(cfg.workspace_poses or ())} of the task's poses (full: all) "
            f"on a {cfg.workspace_n_m} x {cfg.workspace_n_b} (m, b) grid (full: 24 x 48)."
        )
    others = f"the default robot {ctx.robot.name}"
    if ctx.robot.name != cfg.ideal_robot:
        others += f", its 'Theory against simulation' {cfg.ideal_robot}"
    return Paragraph(
        f"Everything else in this report runs {others}: ideal joints under the paper's T_i "
        "imposed as a command prefilter (the paper's assumptions). Robot "
        f"{name} has the same kinematics, tool and scene with elastic joints of the LBR class: "
        "per joint a rotor (armature), a harmonic-drive spring and damper to the link, Coulomb "
        "and viscous friction, each value with its source or stated assumption "
        f"(scenarios/robots/{name}.toml; none is an iiwa 7 measurement). Its joint controller "
        "has no prefilter: state feedback of the motor encoders and the joint torque sensors "
        "with integral action on the link's error and the command's velocity, acceleration and "
        "jerk fed forward (the flexible-joint structure of Albu-Schäffer, Ott and Hirzinger), its "
        "gains calibrated on the coupled arm's sampled small-signal model so that the reported "
        "position's response at θ_nom without payload is the paper's T_i, with each link held "
        "at least as stiffly as its T_i's mode implies (docs/jpc.md). FRI is assumed to report "
        "the link, estimated through the torque sensor. Away from θ_nom and with a payload the "
        "same gains act on other physics: those T_i are predictions." + quick
    )


def _identification(res: Result) -> tuple[list[Row], list]:
    name, paper, rows, table = res.robot, paper_joint_tfs(), [], []
    for label, cases in res.study.items():
        for jc in cases:
            t, f = paper[jc.joint], jc.fit
            db, deg, ok = case_check(jc)
            nominal = label == "nominal"  # with a payload: the change the sweep measures
            rows.append(
                Row(
                    f"{name}: T{jc.joint} at θ_nom, {label} (reported link), 0.01–20 Hz vs paper",
                    f"({t.b1:g} s + {t.b0:g})/(s² + {t.a1:g} s + {t.a0:g})",
                    f"({f.b1:.4g} s + {f.b0:.4g})/(s² + {f.a1:.4g} s + {f.a0:.4g}); "
                    f"{db:.2f} dB, {deg:.2f}°",
                    "≤ 0.5 dB, ≤ 3°" if nominal else "- (the payload's effect, measured)",
                    ok if nominal else None,
                )
            )
            coeffs = (f"{f.b1:.2f}", f"{f.b0:.1f}", f"{f.a1:.2f}", f"{f.a0:.1f}")
            table.append((label, f"T{jc.joint}", "reported", *coeffs, f"{db:.2f}", f"{deg:.2f}"))
    for j, t in paper.items():
        table.append(
            ("paper", f"T{j}", "-", f"{t.b1:g}", f"{t.b0:g}", f"{t.a1:g}", f"{t.a0:g}", "-", "-")
        )
    blocks = [
        Paragraph(
            "T_i identified at θ_nom by the sine sweep on the physical arm: without payload (the "
            "calibration's case: the check), with a 5 kg hand the controller's model does not "
            "know, and with a 2 kg heavier tool (its load data not updated): the payload cases "
            "are predictions (the paper: bandwidth falls with the load a joint carries). The "
            "response is the reported position, the link through the torque sensor; the "
            "deviation is the larger of the 2/1 fit's over 0.01–20 Hz and the measured points'."
        ),
        Table(
            ("case", "T_i", "side", "b1", "b0", "a1", "a0", "max dB vs paper", "max deg vs paper"),
            tuple(table),
        ),
    ]
    return rows, blocks


def _stiffness_cell(k: float) -> str:
    """A tip stiffness [N/m] for the table; beyond 1e12 the model's integral action (∞)."""
    return "∞ (integral action)" if k > 1e12 else f"{k:.3g}"


def _stiffness(res: Result, ctx: Context) -> tuple[list[Row], list]:
    tab, robots = res.stiffness, (ctx.cfg.ideal_robot, res.robot)
    f = tab[res.robot]["f_hz"]
    table = []
    for i, fi in enumerate(f):
        cells = ["static" if fi == 0.0 else f"{fi:g}", "∞ (rigid arm assumed)"]
        for r in robots:
            cells += [_stiffness_cell(tab[r]["model_N_per_m"][i]),
                      _stiffness_cell(tab[r]["simulated_N_per_m"][i])]  # fmt: skip
        table.append(tuple(cells))
    band = [i for i, fi in enumerate(f) if 1.0 <= fi <= 20.0]
    rows = []
    for r in robots:
        ks = tab[r]["simulated_N_per_m"]
        lo = min(ks[i] for i in band) if band else float("nan")
        q = f"arm stiffness at the tip along the axis, {r}: static / lowest over 1–20 Hz"
        ours = f"{ks[0]:.3g} / {lo:.3g} N/m (simulated)" if f[0] == 0.0 else f"{lo:.3g} N/m"
        rows.append(info(q, "∞ (the analysis: external forces do not move the arm)", ours))
    head = ("f [Hz]", "paper", *(f"{r} {k}" for r in robots for k in ("model", "simulated")))
    blocks = [
        Paragraph(
            "The arm's stiffness |F/X| at the bit tip along the drilling axis [N/m], the JPC "
            "holding θ_nom: from the small-signal model of the simulated arm and measured in the "
            "simulation (a sinusoidal force at the tip). The paper's analysis assumes that "
            "external forces do not move the arm; the board (1.66e4 N/m) is in series with it."
        ),
        Table(head, tuple(table)),
    ]
    return rows, blocks


def _sensitivity(res: Result, ctx: Context) -> tuple[list[Row], list]:
    sens, cfg, name = res.sensitivity, ctx.cfg, res.robot
    header, table = sensitivity_rows(sens)
    src = dict(sens.assumptions)
    phys, ideal = src["sourced values"], src["ideal joints (today's default)"]
    keys = header[1:]
    rows = []
    for m in MASSES_KG:
        ks = [k for k in keys if k.startswith(f"m={m:g},")]
        q = (
            f"b_min at m = {m:g}, k_eq = 17000 (corners (0,0), (5,41)), the robot as "
            f"simulated: {name} vs {cfg.ideal_robot}"
        )
        ours = " vs ".join(" / ".join(f"{row[k]:.0f}" for k in ks) for row in (phys, ideal))
        rows.append(info(q, "-", f"{ours} N·s/m"))

    def spread(items) -> str:
        return "; ".join(
            f"{k}: {np.nanmin([r[k] for *_, r in items]):.0f}–"
            f"{np.nanmax([r[k] for *_, r in items]):.0f}"
            for k in keys
        )

    def moved(items) -> str:
        base = ideal if items is sens.tool_ideal else phys
        return f"{np.nanmax([abs(r[k] - base[k]) for *_, r in items for k in keys]):.0f}"

    text = (
        f"Sensitivity of b_min [N·s/m] (k_eq = 17000 N/m, the analysis of the robot as the "
        f"contact episodes run it) to the joints' physics of {name}. Over joint stiffness "
        f"x{min(cfg.sens_scales):g}–x{max(cfg.sens_scales):g} of the sourced values: "
        f"{spread(sens.stiffness)}. Over joint damping x{min(DAMPING_SCALES):g}–"
        f"x{max(DAMPING_SCALES):g} of the assumed values (the stiffness kept): "
        f"{spread(sens.damping)}. Over the tool's mass beyond the F_int sensor "
        f"({sens.tool[0][1]:.2f}–{sens.tool[-1][1]:.2f} kg): {spread(sens.tool)} (ideal "
        f"joints: {spread(sens.tool_ideal)}). The largest shift of b_min from the sourced "
        f"values is {moved(sens.stiffness)} N·s/m over the joint stiffness, "
        f"{moved(sens.damping)} over the joint damping and "
        f"{moved(sens.tool)} over the tool's mass; with ideal joints the tool's mass moves "
        f"it by at most {moved(sens.tool_ideal)}."
    )
    return rows, [Paragraph(text), Table(header, table)]


def _tip_cell(tab: dict) -> str:
    """Static / lowest simulated tip stiffness over 1–20 Hz of one robot's table [N/m]."""
    f, ks = tab["f_hz"], tab["simulated_N_per_m"]
    band = [k for fi, k in zip(f, ks, strict=True) if 1.0 <= fi <= 20.0]
    return f"{_stiffness_cell(ks[0])} / {min(band):.3g}" if f[0] == 0.0 and band else "-"


def _side_by_side(res: Result, ctx: Context) -> list:
    """The two arms in one table: T_i at θ_nom, b_min, tip stiffness and b_min's ranges."""
    sens, ideal_name, name = res.sensitivity, ctx.cfg.ideal_robot, res.robot
    src = dict(sens.assumptions)
    phys, ideal = src["sourced values"], src["ideal joints (today's default)"]
    table = []
    for jc_i, jc_p in zip(res.ideal_nominal, res.study["nominal"], strict=True):
        cells = []
        for jc in (jc_i, jc_p):
            db, deg, ok = case_check(jc)
            cells.append(f"{db:.2f} dB / {deg:.2f}° ({'within' if ok else 'NOT within'})")
        table.append((f"T{jc_p.joint} at θ_nom vs the paper's (goal 0.5 dB / 3°)", *cells))
    for m in MASSES_KG:
        for c in CORNERS:
            k = study_key(m, c)
            table.append((f"b_min [N·s/m], m = {m:g}, corner ({c.m_eq:g}, {c.b_eq:g})",
                          b_min_cell(ideal[k]), b_min_cell(phys[k])))  # fmt: skip
    tips = (_tip_cell(res.stiffness[r]) for r in (ideal_name, name))
    table.append(("tip stiffness along the axis [N/m], static / lowest over 1–20 Hz", *tips))

    def rng(items) -> str:
        vals = [r[k] for *_, r in items for k in r]
        return f"{np.nanmin(vals):.0f}–{np.nanmax(vals):.0f}"

    scales = [s for s, *_ in sens.stiffness]
    table.append((f"b_min over joint stiffness x{min(scales):g}–x{max(scales):g} [N·s/m]",
                  "- (rigid joints)", rng(sens.stiffness)))  # fmt: skip
    table.append((f"b_min over joint damping x{min(DAMPING_SCALES):g}–x{max(DAMPING_SCALES):g} "
                  "[N·s/m]", "- (no joint damping)", rng(sens.damping)))  # fmt: skip
    head = ("quantity", f"{ideal_name} (the paper's assumptions)", f"{name} (calibrated)")
    text = Paragraph(
        f"The two arms side by side. {ideal_name}: ideal joints under the paper's T_i imposed "
        f"as a command prefilter. {name}: elastic joints under the calibrated torque-feedback "
        "controller, no prefilter (its T_i come out of the physics; docs/jpc.md gives the "
        "calibration's limit). T_i: the sweep at θ_nom without payload, the larger of the 2/1 "
        "fit's and the measured points' deviation; b_min: the analysis of each robot as the "
        "contact episodes run it (k_eq = 17000 N/m; the ideal arm's row is the same "
        "definition with ideal joints); the b_min ranges over every (m, corner) of the study. "
        "Set II's trials on the physical arm are run by scripts/run_drill.py --robot "
        f"{name}, not by this report."
    )
    return [text, Table(head, tuple(table))]


def _workspace(res: Result) -> tuple[list[Row], Paragraph]:
    wmap, name, n = res.workspace, res.robot, res.n_poses
    over = wmap.b_min_over_task()
    parts, rows = [], []
    for j, m in enumerate(wmap.masses):
        col, worst = wmap.b_min[:, j], wmap.worst_pose(j)
        lo, hi = np.nanmin(col), np.nanmax(col)
        parts.append(
            f"At m = {m:g} kg the lowest robust b ranges over {lo:.0f}–{hi:.0f} N·s/m "
            f"(least favourable pose: {worst.label}; robust at every pose: b ≥ "
            f"{over[j]:.0f})"
        )
        q = f"workspace ({name}, {n} poses): lowest b robust at every pose, m = {m:g}"
        ours = f"{over[j]:.0f} N·s/m (per pose {lo:.0f}–{hi:.0f}; worst {worst.label})"
        rows.append(info(q, "-", ours))
    verdicts = []
    for sname, (m, b, ok) in res.sets_robust.items():
        count = f"({sum(ok)}/{len(ok)} poses)"
        verdicts.append(f"set {sname} {'is' if all(ok) else 'is NOT'} {count}")
        q = f"workspace ({name}): set {sname} (m={m:g}, b={b:g}) robustly stable at every task pose"
        rows.append(info(q, "-", f"{'yes' if all(ok) else 'no'} {count}"))
    dropped = f" ({len(res.dropped)} dropped as unreachable)" if res.dropped else ""
    text = (
        f"The robust region over the task's workspace for {name}: {n} poses{dropped} (drive "
        "path, hole locations, start poses around θ_nom), each analysed as the robot is "
        "simulated there, robust = stable at every corner of the paper's human bounds and at "
        "k_eq = 401 and 17000 N/m. "
        + "; ".join(parts)
        + ". Over the whole task, "
        + ", ".join(verdicts)
        + " robustly stable."
    )
    return rows, Paragraph(text)


def section(res: Result, ctx: Context, figs: Figures) -> Section:
    r_id, b_id = _identification(res)
    r_st, b_st = _stiffness(res, ctx)
    r_se, b_se = _sensitivity(res, ctx)
    r_ws, p_ws = _workspace(res)
    b_sb = _side_by_side(res, ctx)
    beyond = (
        Heading(f"The arm's physics and the task's workspace (robot {res.robot})", 3),
        _intro(res, ctx),
        *b_sb,
        *b_id,
        figs["payload"],
        *b_st,
        *b_se,
        figs["sensitivity"],
        p_ws,
        figs["workspace"],
        *_experiment_blocks(res, ctx),
    )
    return Section(rows=tuple(r_id + r_st + r_se + r_ws), beyond=beyond)
