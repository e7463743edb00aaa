"""Identification end to end: sweep → fits → G, then ``identification.json`` and figures."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import control
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from cobot_drill import constants as C
from cobot_drill.analysis.mimo import PAPER_STAND_INS
from cobot_drill.analysis.plant import Plant
from cobot_drill.control.joint_dynamics import paper_joint_tfs
from cobot_drill.control.jpc import ControlMode, JointDynamics
from cobot_drill.identification.fit import Fit21, fit_tf21, max_deviation, tf21_response
from cobot_drill.identification.plant import jacobian_k, plant_from_fits, unmodelled_k
from cobot_drill.identification.sweep import (
    IdentificationError,
    JointFRF,
    SweepConfig,
    SweepResult,
    SweepRig,
    run_sweep,
)
from cobot_drill.model.kinematics import Kinematics
from cobot_drill.model.robot import RobotModel
from cobot_drill.run.outputs import to_jsonable
from cobot_drill.run.provenance import with_provenance


@dataclasses.dataclass(frozen=True, eq=False)
class Identification:
    """Result of :func:`identify`: measured responses, fitted T_i, G and its analysis."""

    sweep: SweepResult
    fits: dict[int, Fit21]
    G: Plant | None  # Σ k_i T_i at G.site (None: no identified joint moves the site along the axis)
    target: JointDynamics | None = None  # the JPC's configured reference dynamics
    k_unmodelled: float = 0.0  # Σ |k_i| of the joints not identified
    origins: dict[int, str] = dataclasses.field(default_factory=dict)  # per joint, joint_origin


#: The band over which a T_i is compared with the paper's or its stand-in [Hz].
COMPARE_BAND_HZ = np.geomspace(0.01, 20.0, 200)


def joint_origin(robot: RobotModel, dynamics: JointDynamics, joint: int) -> str:
    """Where the measured T_``joint`` comes from: the elastic arm's physics, or the prefilter."""
    tf = dynamics.tf(joint)
    if robot.elastic:
        target = "the paper's" if tf.source == "paper" else f"the {tf.source}"
        return (f"measured: the joint's physics (rotor, spring, damper, friction) under the joint "
                f"controller, calibrated towards {target} T_{joint}")  # fmt: skip
    if tf.source == "paper":
        return f"imposed: the paper's T_{joint} as the JPC's prefilter (ideal joints)"
    return (f"stand-in assumption: the {tf.source} T_{joint} of {robot.joint_dynamics}.toml as the "
            "JPC's prefilter (ideal joints; the paper did not identify this joint)")  # fmt: skip


def joint_summary(ident: Identification, joint: int) -> dict[str, Any]:
    """Per joint: origin, the fit's bandwidth [Hz], and its largest deviation over 0.01–20 Hz from
    the paper's T_j or (joints the paper did not identify) its MIMO stand-in [dB, deg]."""
    fit = ident.fits[joint]
    out: dict[str, Any] = {"origin": ident.origins.get(joint, ""),
                           "bandwidth_hz": fit.bandwidth_hz()}  # fmt: skip
    paper = paper_joint_tfs()  # the paper's T_joint, else the MIMO analysis' stand-in for it
    i = joint if joint in paper else PAPER_STAND_INS.get(joint)
    if i in paper:
        r = fit.freqresp(COMPARE_BAND_HZ) / paper[i].freqresp(COMPARE_BAND_HZ)
        out["against"] = "paper" if i == joint else f"stand-in: the paper's T_{i}"
        out["max_db"], out["max_deg"] = max_deviation(r)
    return out


def origin_table(ident: Identification) -> str:
    """Per joint: the bandwidth, against the paper's T_j or its stand-in, and the origin."""
    rows = [f"{'joint':>5} {'f_3dB Hz':>8}  {'against':<24} {'max dB':>7} {'max deg':>7}  origin"]
    for j in ident.fits:
        s = joint_summary(ident, j)
        rows.append(f"{j:>5} {s['bandwidth_hz']:8.2f}  {s.get('against', '-'):<24} "
                    f"{s.get('max_db', float('nan')):7.2f} {s.get('max_deg', float('nan')):7.2f}  "
                    f"{s['origin']}")  # fmt: skip
    return "\n".join(rows)


def identify(
    robot: RobotModel,
    dynamics: JointDynamics,
    config: SweepConfig,
    q0: np.ndarray = C.THETA_NOM,
    *,
    mode: ControlMode | str = ControlMode.COMPUTED_TORQUE,
    progress: Callable[[str], None] | None = None,
    site: str | None = None,
    keep_series: bool = False,
    rig: SweepRig | None = None,
) -> Identification:
    """Measure ``robot`` itself (workers get a copy), fit each joint's T_i (unflagged points),
    build G at ``site`` (default the robot's reference site); IdentificationError for bad
    settings or too few points."""
    q0 = robot.check_configuration(q0)
    sweep = run_sweep(
        config,
        dynamics,
        q0,
        mode=mode,
        q_lower=robot.q_lower,
        q_upper=robot.q_upper,
        progress=progress,
        robot_name=robot.name,
        keep_series=keep_series,
        rig=rig,
        robot=robot,
    )
    fits = {}
    for j, frf in sweep.frf.items():
        ok = ~frf.flagged
        if ok.sum() < 4:
            raise IdentificationError(
                f"joint {j}: only {int(ok.sum())} of {ok.size} points are free of saturation and "
                "distortion; lower --amplitude-deg"
            )
        fits[j] = fit_tf21(frf.freqs_hz[ok], frf.H[ok], frf.H_std[ok])
    site = robot.ref_site if site is None else site
    k_all = jacobian_k(robot, q0, site)
    tfs = {j: (tuple(f.num), tuple(f.den)) for j, f in fits.items()}
    moving = Kinematics(robot).moving_joints(q0, site, robot.drilling_axis)
    G = (plant_from_fits(tfs, k_all, f"{robot.name}: identified T_i at {site}", site)
         if set(fits) & set(moving) else None)  # fmt: skip
    origins = {j: joint_origin(robot, dynamics, j) for j in fits}
    return Identification(sweep=sweep, fits=fits, G=G, target=dynamics,
                          k_unmodelled=unmodelled_k(k_all, fits), origins=origins)  # fmt: skip


def to_json(ident: Identification) -> dict:
    """The ``identification.json`` document (per joint: fit, points and their flags; G)."""
    cfg = ident.sweep.config
    doc: dict = {}
    for j, frf in ident.sweep.frf.items():
        fit = ident.fits[j]
        doc[str(j)] = {
            "num": fit.num,
            "den": fit.den,
            "freqs_hz": frf.freqs_hz.tolist(),
            "mag_db": frf.mag_db.tolist(),
            "phase_deg": frf.phase_deg.tolist(),
            "fit_percent": fit.fit_percent,
            "flagged": frf.flag_reasons(cfg.distortion_limit),
            **joint_summary(ident, j),
        }
    G = ident.G
    if G is None:
        doc["G"] = None  # no identified joint moves the site along the axis
        return doc
    doc["G"] = {
        "site": G.site,
        "k": {str(j): v for j, v in G.k.items()},
        "num": list(G.num),
        "den": list(G.den),
        "phase_margin_deg": G.margins().phase_margin_deg,
        "k_unmodelled": ident.k_unmodelled,
    }
    return doc


def _reference(ident: Identification, j: int) -> tuple[tuple[float, ...], str] | None:
    """The configured T_j to compare joint ``j`` with, labelled "paper" if it is the paper's."""
    if ident.target is None:
        return None
    tf = ident.target.tf(j)
    ref = (tf.b1, tf.b0, tf.a1, tf.a0)
    return ref, ("paper" if tf.source == "paper" else "configured")


def comparison_table(ident: Identification, target: JointDynamics | None = None) -> str:
    """Fitted T_i beside the configured reference dynamics (``target``, default the run's)."""
    if target is not None:
        ident = dataclasses.replace(ident, target=target)
    rows = [
        f"{'joint':>5}  {'':8} {'b1':>9} {'b0':>9} {'a1':>9} {'a0':>9}  {'Fit%':>7} "
        f"{'max dB':>7} {'max deg':>7}"
    ]
    for j, fit in ident.fits.items():
        rows.append(
            f"{j:>5}  {'fit':8} {fit.b1:9.3f} {fit.b0:9.1f} {fit.a1:9.3f} {fit.a0:9.1f}  "
            f"{fit.fit_percent:7.3f} {fit.max_db_dev:7.3f} {fit.max_deg_dev:7.3f}"
        )
        r = _reference(ident, j)
        if r is None:
            continue
        (b1, b0, a1, a0), label = r
        rows.append(f"{'':>5}  {label:8} {b1:9.3f} {b0:9.1f} {a1:9.3f} {a0:9.1f}")
    G = ident.G
    if G is None:
        rows.append("G: none of these joints moves the reference site along the drilling axis")
        return "\n".join(rows)
    mg = G.margins()
    rows.append(
        f"G = Σ k_i T_i at {G.site}, k = {', '.join(f'k{j}={v:+.4f}' for j, v in G.k.items())}: "
        f"phase margin {mg.phase_margin_deg:.2f}° at {2 * np.pi * mg.gain_crossover_hz:.2f} "
        "rad/s (paper, iiwa, at paper_ref: 136°)"
    )
    return "\n".join(rows)


def bode(ax_m, ax_p, f, H, fmt: str = "-", label=None, unwrap: bool = True, **kw) -> None:
    """20 log10 |H| [dB] on ``ax_m`` and ∠H [deg] on ``ax_p`` against ``f``, log-scaled."""
    ax_m.semilogx(f, 20 * np.log10(np.abs(H)), fmt, label=label, **kw)
    ax_p.semilogx(f, np.degrees(np.unwrap(np.angle(H)) if unwrap else np.angle(H)), fmt, **kw)


def bode_labels(ax_m, ax_p, unit: str = "Hz") -> None:
    """Axis labels and grids of a Bode pair."""
    ax_m.set_ylabel("magnitude [dB]")
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel(f"frequency [{unit}]")
    for ax in (ax_m, ax_p):
        ax.grid(True, which="both", alpha=0.3)


def _bode_joint(ax_m, ax_p, frf: JointFRF, fit: Fit21, j: int, ref) -> None:
    f = np.geomspace(frf.freqs_hz.min(), frf.freqs_hz.max(), 400)
    ok = ~frf.flagged
    ax_m.semilogx(frf.freqs_hz[ok], frf.mag_db[ok], "o", ms=4, label="measured (simulation)")
    ax_p.semilogx(frf.freqs_hz[ok], frf.phase_deg[ok], "o", ms=4)
    if (~ok).any():
        ax_m.semilogx(frf.freqs_hz[~ok], frf.mag_db[~ok], "rx", label="flagged (not fitted)")
        ax_p.semilogx(frf.freqs_hz[~ok], frf.phase_deg[~ok], "rx")
    bode(ax_m, ax_p, f, fit.freqresp(f), label="fit")
    if ref is not None:
        bode(ax_m, ax_p, f, tf21_response(np.array(ref[0]), f), "k--", ref[1], lw=1)
    ax_m.set_title(f"joint {j}: T{j}(s) = θ{j}/θ{j}_ref")
    bode_labels(ax_m, ax_p)
    ax_m.legend(fontsize=7)


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def write_figures(ident: Identification, out_dir: Path) -> list[Path]:
    """Bode plots of data vs fit per joint, and root locus + Bode of G with the phase margin."""
    joints = list(ident.fits)
    fig, axes = plt.subplots(2, len(joints), figsize=(4.5 * len(joints), 6), squeeze=False)
    for c, j in enumerate(joints):
        frf, fit = ident.sweep.frf[j], ident.fits[j]
        _bode_joint(axes[0, c], axes[1, c], frf, fit, j, _reference(ident, j))
    paths = [_save(fig, out_dir / "bode_joints.png")]
    G = ident.G
    if G is None:
        return paths
    fig, (ax_rl, ax_m, ax_p) = plt.subplots(1, 3, figsize=(15, 4.5))
    gains = np.concatenate([[0.0], np.geomspace(1e-3, 1e3, 600)])
    loci = control.root_locus_map(G.tf(), gains).loci  # closed-loop poles of K G, (gains, n)
    ax_rl.plot(loci.real, loci.imag, ".", color="tab:blue", ms=1)
    ax_rl.plot(G.poles().real, G.poles().imag, "x", color="k", ms=8, label="poles of G")
    if G.zeros().size:
        ax_rl.plot(G.zeros().real, G.zeros().imag, "o", mfc="none", color="k", ms=8, label="zeros")
    cl = control.feedback(G.tf(), 1).poles()
    ax_rl.plot(cl.real, cl.imag, "s", color="tab:red", ms=5, label="closed loop, K = 1")
    R = 1.3 * max(np.abs(np.concatenate([G.poles(), G.zeros()])).max(), 1.0)
    ax_rl.axvline(0, color="grey", lw=0.8)
    ax_rl.set(xlim=(-R, 0.25 * R), ylim=(-R, R), title="root locus of G(s)")
    ax_rl.set(xlabel="real axis [rad/s]", ylabel="imaginary axis [rad/s]")
    ax_rl.legend(fontsize=7)
    w = np.geomspace(2 * np.pi * 0.01, 2 * np.pi * 100, 600)
    bode(ax_m, ax_p, w, G.response(w))
    ax_m.axhline(0, color="grey", lw=0.8)
    ax_p.axhline(-180, color="grey", lw=0.8)
    mg = G.margins()
    if np.isfinite(mg.gain_crossover_hz):
        wc = 2 * np.pi * mg.gain_crossover_hz
        phc = np.degrees(np.angle(G.response(wc)))
        ax_m.plot([wc], [0.0], "o", color="tab:blue")
        ax_p.plot([wc], [phc], "o", color="tab:blue")
        text = f"phase margin {mg.phase_margin_deg:.1f}°"  # below-left: the curve runs above
        ax_p.annotate(text, (wc, phc), textcoords="offset points", xytext=(-8, -30), ha="right")
        ax_p.vlines(wc, -180, phc, colors="tab:blue", linestyles=":")
    bode_labels(ax_m, ax_p, "rad/s")
    ax_m.set(title="Bode magnitude of G(s)", xlabel="frequency [rad/s]")
    ax_p.set_title("Bode phase of G(s)")
    return [*paths, _save(fig, out_dir / "G_rootlocus_bode.png")]


def write_outputs(
    ident: Identification, out_dir: Path, configuration: Mapping[str, Any] | None = None
) -> list[Path]:
    """Create ``out_dir`` and write ``identification.json`` (with ``configuration`` and the
    provenance) and the figures into it."""
    out_dir.mkdir(parents=True, exist_ok=True)
    p = out_dir / "identification.json"
    doc = to_jsonable(with_provenance(to_json(ident), configuration))
    p.write_text(json.dumps(doc, indent=2))
    return [p, *write_figures(ident, out_dir)]
