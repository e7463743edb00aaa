"""Calibration of the elastic joints' controller: its gains (9, n) fitted on the coupled arm's
sampled small-signal model to each joint's target T_i(s) over 0.01-20 Hz, robustly stable under
:data:`ROBUST_CASES` (docs/jpc.md, "Calibration")."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import scipy.optimize

from cobot_drill.analysis.arm_model import _tick_maps
from cobot_drill.analysis.loop import Corner
from cobot_drill.control.jpc import elastic_small_signal
from cobot_drill.identification.fit import max_deviation
from cobot_drill.identification.plant import arm_model
from cobot_drill.model.robot import JOINT_CONTROL_GAINS

#: Frequencies of the calibration [Hz] (the paper's band).
F_BAND_HZ = (0.01, 20.0)
#: The coupled closed loop's largest |eigenvalue| per 1 ms tick (0.99995: sigma <= -0.05 1/s).
RHO_MAX = 0.99995
#: The same in contact with a board (its integral action slows down against the board).
RHO_MAX_LOADED = 0.99999
#: The least damping ratio of the closed loop's oscillatory modes (above 0.5 Hz), every load.
ZETA_MIN = 0.05


def least_damping(lam: np.ndarray, dt_s: float = 1e-3, f_min_hz: float = 0.5) -> float:
    """The least damping ratio ζ = −σ/|s| of the modes s = ln(λ)/dt above ``f_min_hz``."""
    s = np.log(lam[np.abs(lam) > 1e-12].astype(complex)) / dt_s
    osc = np.abs(s.imag) > 2 * np.pi * f_min_hz
    return float(np.min(-s.real[osc] / np.abs(s[osc]))) if osc.any() else 1.0


def joint_control_table(gains: np.ndarray, residuals: list[tuple[float, float]],
                        how: str = "") -> str:  # fmt: skip
    """The ``[joint_control]`` TOML table of gains (9, n); ``how``: the search's options."""
    worst = ", ".join(f"j{i + 1} {db:.3f} dB / {deg:.2f} deg" for i, (db, deg) in
                      enumerate(residuals))  # fmt: skip
    rows = ["[joint_control]"]
    rows.append(
        f'calibration = "scripts/calibrate_arm.py{how} (cobot_drill.identification.calibrate.'
        "calibrate_global, calibrate_robust): the gains refined on the coupled arm's sampled "
        "small-signal model at q_nom so that each joint's reported response matches T_i over "
        "0.01-20 Hz (the paper's joints weighted 1, the assumed 0.2), stable with a 5 kg hand "
        "and a 50000 N/m board with every oscillatory mode damped zeta >= 0.05, each link held "
        "at least as stiffly as M_ii w_i^2 (its T_i's mode; both constraints met within 1 %); "
        f"{_FEED_FORWARD[int(np.any(gains[7] != 0))]}. Worst deviation from T_i on that model: "
        f'{worst}"'
    )
    for k, g in zip(JOINT_CONTROL_GAINS, gains, strict=True):
        rows.append(f"{k} = [{', '.join(f'{v:.10g}' for v in g)}]")
    return "\n".join(rows)


_FEED_FORWARD = (
    "velocity and acceleration feed-forward (f3 = f4 = 0)",
    "velocity, acceleration and jerk feed-forward (f4 = 0: the snap's kick stopped set II)",
)


def coupled_responses(arm, gains: np.ndarray, K: np.ndarray, G0: np.ndarray, f_hz: np.ndarray,
                      joints) -> tuple[dict[int, np.ndarray], float]:  # fmt: skip
    """Each joint's reported response to its own command on the whole arm's small-signal sampled
    model (:mod:`cobot_drill.analysis.arm_model`), and the closed loop's spectral radius."""
    arm = dataclasses.replace(arm, ctrl=elastic_small_signal(gains, K, G0))
    S, U, _, _ = _tick_maps(arm, Corner(0.0, 0.0), 0.0, 0.0, arm.substeps)
    lam = np.linalg.eigvals(S)
    n = arm.n
    Ns = S.shape[0]
    nc = arm.ctrl.L.shape[0] - n
    cols = [j - 1 for j in joints]
    X = np.array([np.linalg.solve(zk * np.eye(Ns) - S, U[:, cols])
                  for zk in np.exp(2j * np.pi * np.asarray(f_hz) * 1e-3)])  # fmt: skip
    # the link j (reported), read before the tick's command
    out = {j: X[:, nc + n + j - 1, k] for k, j in enumerate(joints)}
    return out, float(np.max(np.abs(lam)))


def _coupled_setup(robot):
    G0 = np.asarray(pin.computeGeneralizedGravityDerivatives(
        robot.pin_model, robot.pin_model.createData(), robot.q_nom))  # fmt: skip
    return arm_model(robot), np.array(robot.joint_physics.stiffness), 0.5 * (G0 + G0.T)


def coupled_deviation(robot, gains: np.ndarray, targets: dict,
                      nfreq: int = 40) -> list[tuple[float, float]]:  # fmt: skip
    """Per joint (sorted) the worst |ΔdB|, |Δdeg| of the coupled model's response from its
    target over F_BAND_HZ."""
    arm, K, G0 = _coupled_setup(robot)
    f = np.geomspace(*F_BAND_HZ, nfreq)
    H, _ = coupled_responses(arm, gains, K, G0, f, sorted(targets))
    return [max_deviation(H[j] / targets[j].freqresp(f)) for j in sorted(targets)]


#: Loads the calibrated arm must stay stable with (hand mass at the tool [kg], stiffness at the
#: tip [N/m]): the operator's hand and the board the paper drilled.
ROBUST_CASES = ((0.0, 0.0), (5.0, 0.0), (0.0, 50000.0), (5.0, 50000.0), (2.0, 17000.0))


def as_gains(p: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Feedback gains (5, n) of the torque-feedback form (K_P, K_D, K_T, K_S, K_I) (docs/jpc.md):
    k_q = −K K_T, k_qd = −K K_S, k_th = K_P − k_q, k_thd = K_D − k_qd, k_i = −K_I."""
    KP, KD, KT, KS, KI = p
    kq, kqd = -K * KT, -K * KS
    return np.array([kq, kqd, KP - kq, KD - kqd, -KI])


def torque_feedback_form(fb: np.ndarray, K: np.ndarray) -> np.ndarray:
    """(K_P, K_D, K_T, K_S, K_I) of feedback gains (5, n) (inverse of :func:`as_gains`)."""
    kq, kqd, kth, kthd, ki = fb
    return np.array([kq + kth, kqd + kthd, -kq / K, -kqd / K, -ki])


def link_stiffness(gains: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Each link's stiffness against a torque at it, the integral action aside [N·m/rad] (n,):
    K K_P / (K (1 + K_T) + K_P) (docs/jpc.md)."""
    KP, _, KT, _, _ = torque_feedback_form(gains[:5], K)
    return K * KP / (K * (1.0 + KT) + KP)


def held_link_stiffness(robot, targets: dict) -> np.ndarray:
    """M_ii ω_i² [N·m/rad] (n,): link i held at its T_i's natural frequency ω_i."""
    arm = arm_model(robot)
    return np.diag(arm.M) * np.array([targets[j].a0 for j in sorted(targets)])


#: The calibration's floor on :func:`link_stiffness`, as a share of :func:`held_link_stiffness`.
STIFFNESS_FLOOR = 1.0


@dataclasses.dataclass(frozen=True)
class Constraints:
    """What a calibration must keep: each link held at least ``stiffness_floor`` times
    :func:`held_link_stiffness`, every oscillatory mode of :data:`ROBUST_CASES` damped at least
    ``zeta_min``, the command's first ``n_ff`` derivatives fed forward (2: velocity and
    acceleration; 3 adds the jerk)."""

    stiffness_floor: float = STIFFNESS_FLOOR
    zeta_min: float = ZETA_MIN
    n_ff: int = 2


#: Scale of the torque-feedback form's parameters (K_P, K_D, K_T, K_S, K_I) in the search.
_SCALE = np.array([1.0, 1.0, 1.0, 1e-2, 1.0])[:, None]
#: The parameters searched on a log scale (K_P, K_D, K_I > 0).
_POS = [0, 1, 4]


def _encode(gains: np.ndarray, K: np.ndarray) -> np.ndarray:
    """The search vector (5 n,) of gains (9, n): log K_P, log K_D, K_T, K_S / 0.01, log K_I."""
    tf0 = torque_feedback_form(gains[:5], K)
    x0 = tf0 / _SCALE
    x0[_POS] = np.log(np.maximum(tf0[_POS], 1e-4))
    return x0.ravel()


def _problem(robot, targets: dict, weights: dict, nfreq: int, cons: Constraints):
    """The calibration's ``full`` (vector → gains, the feed-forward by LS) and ``residuals``."""
    arm, K, G0 = _coupled_setup(robot)
    n = robot.n_joints
    k_floor = cons.stiffness_floor * held_link_stiffness(robot, targets)
    f = np.geomspace(*F_BAND_HZ, nfreq)
    joints = sorted(targets)
    R = {j: targets[j].freqresp(f) for j in joints}
    n_ff = cons.n_ff
    lim = np.array([RHO_MAX if k == 0.0 else RHO_MAX_LOADED for _, k in ROBUST_CASES])

    def full(p):
        g = np.zeros((9, n))
        q = p.reshape(5, n) * _SCALE
        q[_POS] = np.exp(p.reshape(5, n)[_POS])
        g[:5] = as_gains(q, K)
        base, _ = coupled_responses(arm, g, K, G0, f, joints)
        cols = []
        for m in range(n_ff):
            gm = g.copy()
            gm[5 + m] = 1.0
            cols.append(coupled_responses(arm, gm, K, G0, f, joints)[0])
        sc = np.array([1.0, 1e-2, 1e-4, 1e-6])[:n_ff]
        for j in joints:
            w = 1.0 / np.abs(R[j])
            A = np.array([cols[m][j] - base[j] for m in range(n_ff)]).T * w[:, None]
            y = (R[j] - base[j]) * w
            lhs, rhs = np.vstack([A.real, A.imag]) * sc, np.concatenate([y.real, y.imag])
            g[5 : 5 + n_ff, j - 1] = np.linalg.lstsq(lhs, rhs, rcond=None)[0] * sc
        return g

    def residuals(p):
        g = full(p)
        H, _ = coupled_responses(arm, g, K, G0, f, joints)
        fit = [np.concatenate([20 * np.log10(np.abs(H[j] / R[j])) / 0.5,
                               np.angle(H[j] / R[j], deg=True) / 3.0]) * weights[j]
               for j in joints]  # fmt: skip
        a2 = dataclasses.replace(arm, ctrl=elastic_small_signal(g, K, G0))
        lams = [np.linalg.eigvals(_tick_maps(a2, Corner(m_h, 0.0), k, 0.0, a2.substeps)[0])
                for m_h, k in ROBUST_CASES]  # fmt: skip
        rhos = np.array([float(np.max(np.abs(lam))) for lam in lams])
        zetas = np.array([least_damping(lam) for lam in lams])
        stab = np.concatenate([1e2 * np.maximum(0.0, rhos - lim) / (1.0 - lim),
                               1e2 * np.maximum(0.0, 1.0 - zetas / cons.zeta_min)])  # fmt: skip
        stiff = 1e2 * np.maximum(0.0, 1.0 - link_stiffness(g, K) / k_floor)
        return g, fit, stab, stiff, rhos

    return full, residuals


def calibrate_robust(robot, gains: np.ndarray, targets: dict, weights: dict,
                     nfreq: int = 30, max_nfev: int = 30, log=None, n_ff: int = 2,
                     stiffness_floor: float = STIFFNESS_FLOOR,
                     zeta_min: float = ZETA_MIN) -> np.ndarray:  # fmt: skip
    """The gains (9, n) refined by local least squares to the targets within
    ``Constraints(stiffness_floor, zeta_min, n_ff)`` (docs/jpc.md, "Calibration")."""
    K = np.array(robot.joint_physics.stiffness)
    full, residuals = _problem(robot, targets, weights, nfreq,
                               Constraints(stiffness_floor, zeta_min, n_ff))  # fmt: skip

    def err(p):
        g, fit, stab, stiff, rhos = residuals(p)
        if log is not None:
            worst = max(np.max(np.abs(r)) for r in fit)
            ok = bool(np.all(stab == 0) and np.all(stiff == 0))
            log(f"worst {worst:.3f} rho {np.round(rhos, 6)}", g, worst, ok)
        return np.concatenate([*fit, stab, stiff])

    r = scipy.optimize.least_squares(err, _encode(gains, K), max_nfev=max_nfev, diff_step=1e-2)
    return full(r.x)


@dataclasses.dataclass(frozen=True)
class GlobalResult:
    """A global search's best gains (9, n), its worst scaled deviation over the weighted joints
    (1: 0.5 dB / 3 deg), its worst constraint violation [%] and the evaluations it took."""

    gains: np.ndarray
    worst: float
    violation_pct: float
    evaluations: int


def calibrate_global(robot, gains: np.ndarray, targets: dict, weights: dict,
                     cons: Constraints = Constraints(), joints=(2, 4, 6), nfreq: int = 30,
                     max_evaluations: int = 20000, seed: int = 0,
                     log_span: float = np.log(4.0), kt_span: float = 1.5,
                     ks_span: float = 3.0) -> GlobalResult:  # fmt: skip
    """Differential evolution of ``joints``' log K_P, log K_D, log K_I (± ``log_span``), K_T
    (± ``kt_span``), K_S (± ``ks_span`` × 10 ms) around ``gains``; objective: worst |ΔdB|/0.5,
    |Δdeg|/3 plus the worst constraint violation [%] (docs/jpc.md, "Calibration")."""
    K = np.array(robot.joint_physics.stiffness)
    n = robot.n_joints
    _, residuals = _problem(robot, targets, weights, nfreq, cons)
    p0 = _encode(gains, K).reshape(5, n)
    cols = [j - 1 for j in joints]
    span = np.array([log_span, log_span, kt_span, ks_span, log_span])[:, None]
    lo = (p0[:, cols] - span).ravel()
    hi = (p0[:, cols] + span).ravel()
    count = [0]

    def expand(x):
        p = p0.copy()
        p[:, cols] = x.reshape(5, len(cols))
        return p.ravel()

    def score(x):
        count[0] += 1
        _, fit, stab, stiff, _ = residuals(expand(x))
        worst = max(float(np.max(np.abs(r))) for r in fit)
        return worst + float(max(np.max(stab), np.max(stiff)))

    popsize = 10
    r = scipy.optimize.differential_evolution(
        score, list(zip(lo, hi, strict=True)), popsize=popsize, seed=seed, polish=False, workers=1,
        maxiter=max(1, max_evaluations // (popsize * len(lo)) - 1), tol=1e-6,
        x0=p0[:, cols].ravel(), init="sobol",
    )  # fmt: skip
    g, fit, stab, stiff, _ = residuals(expand(r.x))
    worst = max(float(np.max(np.abs(q))) for q in fit)
    return GlobalResult(g, worst, float(max(np.max(stab), np.max(stiff))), count[0])


def passive_start(robot, targets: dict) -> np.ndarray:
    """A stable start (9, n) in the torque-feedback form, no feed-forward (docs/jpc.md)."""
    arm, K, _ = _coupled_setup(robot)
    M = np.diag(arm.M)
    B = np.array(robot.joint_physics.rotor_inertia)
    w2 = np.array([targets[j].a0 for j in sorted(targets)])
    z = np.array([targets[j].zeta for j in sorted(targets)])
    m_w2 = M * w2
    KP = m_w2 * K / (K - m_w2)
    KT = np.ones_like(K)
    KD = 2.0 * z * np.sqrt(w2) * (M + B / (1.0 + KT))
    g = np.zeros((9, len(K)))
    g[:5] = as_gains(np.array([KP, KD, KT, np.full_like(K, 0.002), KP]), K)
    return g
