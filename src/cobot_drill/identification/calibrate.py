"""Calibration of the elastic joints' controller (docs/jpc.md): per joint, the gains of the
joint-torque-feedback position controller that make the sampled joint's commanded → reported
position response equal its target T_i(s) (the paper's T2, T4, T6) at the nominal pose.

Per joint i the design model is one elastic joint (link M_ii and gravity stiffness G0_ii at q_nom,
rotor B, spring K, damper D, rotor damping c), the torque held over the 1 ms tick, the reported
(motor-side) position read one tick before the command of that tick. The feedback's five gains
place the closed loop's poles: T_i's pair and three real poles in [p_lo, p_hi] rad/s; the
reference's three backward differences (velocity, acceleration, jerk feed-forward) are the least
squares fit of the response to T_i; the real poles are searched to minimise the worst of
|ΔdB|/0.5 and |Δdeg|/3 over 0.01-20 Hz.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.signal

from cobot_drill.control.joint_dynamics import JointTF

#: Frequencies of the calibration [Hz] (the paper's band).
F_BAND_HZ = (0.01, 20.0)
#: Feed-forward of the reference's derivatives 1..N_FF (velocity, acceleration, jerk, snap).
N_FF = 4
#: The real closed-loop poles' range [rad/s].
POLE_RANGE = (30.0, 800.0)
#: The coupled closed loop's largest |eigenvalue| per 1 ms tick (0.99995: sigma <= -0.05 1/s).
RHO_MAX = 0.99995
#: The same in contact with a board (its integral action slows down against the board).
RHO_MAX_LOADED = 0.99999


@dataclasses.dataclass(frozen=True)
class JointPlant:
    """One elastic joint: link inertia M [kg·m²], gravity stiffness G0 [N·m/rad], rotor
    inertia B [kg·m²], spring K [N·m/rad], damper D [N·m·s/rad], rotor damping c
    [N·m·s/rad]."""

    M: float
    G0: float
    B: float
    K: float
    D: float
    c: float

    def continuous(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, b) of x = [q, q̇, θ, θ̇] (link and rotor, deviations) under the motor torque."""
        M, G0, B, K, D, c = self.M, self.G0, self.B, self.K, self.D, self.c
        A = np.array([
            [0.0, 1.0, 0.0, 0.0],
            [-(K + G0) / M, -D / M, K / M, D / M],
            [0.0, 0.0, 0.0, 1.0],
            [K / B, D / B, -K / B, -(D + c) / B],
        ])  # fmt: skip
        return A, np.array([0.0, 0.0, 0.0, 1.0 / B])


@dataclasses.dataclass(frozen=True)
class JointGains:
    """The controller of one joint (docs/jpc.md): ``τ = g(u) − k_q (q̂ − u) − k_qd q̂' −
    k_th (θ − u − g(u)/K) − k_thd θ' − k_i ξ + Σ_m f_m ∇^m u/dt^m``, ξ' = u − q̂ (q̂ = θ − τ_J/K,
    the link position through the torque sensor)."""

    k_q: float
    k_qd: float
    k_th: float
    k_thd: float
    k_i: float
    f1: float
    f2: float
    f3: float
    f4: float

    def as_vector(self) -> np.ndarray:
        return np.array([getattr(self, f.name) for f in dataclasses.fields(self)])


def _discrete(A: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    n = A.shape[0]
    big = np.zeros((n + 1, n + 1))
    big[:n, :n], big[:n, n] = A * dt, b * dt
    E = scipy.linalg.expm(big)
    return E[:n, :n], E[:n, n]


def _augmented(plant: JointPlant, dt: float) -> tuple[np.ndarray, np.ndarray]:
    Phi, Gam = _discrete(*plant.continuous(), dt)
    Pa = np.zeros((5, 5))
    Pa[:4, :4], Pa[4, 4], Pa[4, 0] = Phi, 1.0, -dt
    Ga = np.zeros(5)
    Ga[:4] = Gam
    return Pa, Ga


def feedback_gains(plant: JointPlant, target: JointTF, real_poles, dt: float) -> np.ndarray:
    """State feedback [k_q, k_qd, k_th, k_thd, k_i] placing T_i's poles and ``real_poles``
    [rad/s] (sampled at ``dt``)."""
    Pa, Ga = _augmented(plant, dt)
    p = np.concatenate([np.roots([1.0, target.a1, target.a0]), -np.asarray(real_poles)])
    return scipy.signal.place_poles(Pa, Ga[:, None], np.exp(p * dt)).gain_matrix[0]


def response(plant: JointPlant, kf: np.ndarray, ff: np.ndarray, f_hz: np.ndarray,
             dt: float) -> np.ndarray:  # fmt: skip
    """Reported position (the link through the torque sensor, q̂ = θ − τ_J/K) per commanded
    position at ``f_hz``, read one tick before that tick's command (as the sweep reads it)."""
    Pa, Ga = _augmented(plant, dt)
    Acl = Pa - np.outer(Ga, kf)
    s0 = 1.0 + plant.G0 / plant.K  # θ at rest per u: the deflection under the gravity change
    out = np.empty(len(f_hz), dtype=complex)
    for k, f in enumerate(np.asarray(f_hz, dtype=float)):
        zi = np.exp(-2j * np.pi * f * dt)
        nab = 1.0 - zi
        tau_u = (
            plant.G0 + kf[0] + kf[2] * s0 + sum(c * (nab / dt) ** (m + 1) for m, c in enumerate(ff))
        )
        bu = Ga * tau_u
        bu[4] += dt
        x = np.linalg.solve(np.eye(5) / zi - Acl, bu)
        out[k] = x[0] * zi
    return out


def _fit_ff(plant, kf, f, R, dt):
    base = response(plant, kf, np.zeros(N_FF), f, dt)
    cols = [response(plant, kf, e, f, dt) - base for e in np.eye(N_FF)]
    w = 1.0 / np.abs(R)
    A = np.array(cols).T * w[:, None]
    y = (R - base) * w
    sol = np.linalg.lstsq(np.vstack([A.real, A.imag]), np.concatenate([y.real, y.imag]),
                          rcond=None)[0]  # fmt: skip
    return sol


def calibrate_joint(plant: JointPlant, target: JointTF, dt: float = 1e-3,
                    nfreq: int = 60) -> tuple[JointGains, float, float]:  # fmt: skip
    """Fit one joint's gains to ``target``; returns (gains, max |ΔdB|, max |Δdeg|) of the
    design model over the band."""
    f = np.geomspace(*F_BAND_HZ, nfreq)
    R = target.freqresp(f)
    lo, hi = POLE_RANGE

    def poles(p):
        return lo + (hi - lo) / (1.0 + np.exp(-np.asarray(p)))

    def err(p):
        try:
            kf = feedback_gains(plant, target, poles(p), dt)
        except ValueError:
            return np.full(2 * len(f), 1e3)
        if kf[4] > 0.0:  # integral action of the wrong sign (its mode unstable on the arm)
            return np.full(2 * len(f), 1e3)
        H = response(plant, kf, _fit_ff(plant, kf, f, R, dt), f, dt)
        return np.concatenate([20 * np.log10(np.abs(H / R)) / 0.5,
                               np.angle(H / R, deg=True) / 3.0])  # fmt: skip

    best = None
    for p0 in ([0.0, 1.0, 2.0], [-1.0, 0.0, 1.0], [1.0, 2.0, 3.0], [-2.0, -1.0, 0.0]):
        r = scipy.optimize.least_squares(err, np.array(p0), max_nfev=200)
        m = float(np.max(np.abs(r.fun)))
        if best is None or m < best[0]:
            best = (m, r.x)
    assert best is not None
    kf = feedback_gains(plant, target, poles(best[1]), dt)
    ff = _fit_ff(plant, kf, f, R, dt)
    H = response(plant, kf, ff, f, dt)
    db = float(np.max(np.abs(20 * np.log10(np.abs(H / R)))))
    deg = float(np.max(np.abs(np.angle(H / R, deg=True))))
    return JointGains(*kf, *ff), db, deg


def joint_plants(robot) -> list[JointPlant]:
    """Each joint's design model at the robot's nominal pose (its own link inertia M_ii and
    gravity stiffness, the others held)."""
    import pinocchio as pin

    p = robot.joint_physics
    data = robot.pin_model.createData()
    M = pin.crba(robot.pin_model, data, robot.q_nom)
    M = np.triu(M) + np.triu(M, 1).T
    G0 = np.asarray(pin.computeGeneralizedGravityDerivatives(robot.pin_model, data,
                                                             robot.q_nom))  # fmt: skip
    c = p.viscous + p.coulomb_slope
    return [JointPlant(float(M[i, i]), float(G0[i, i]), float(p.rotor_inertia[i]),
                       float(p.stiffness[i]), float(p.damping[i]), float(c[i]))
            for i in range(robot.n_joints)]  # fmt: skip


def joint_control_table(gains: np.ndarray, residuals: list[tuple[float, float]]) -> str:
    """The ``[joint_control]`` TOML table of calibrated gains (9, n)."""
    names = [f.name for f in dataclasses.fields(JointGains)]
    rows = ["[joint_control]"]
    worst = ", ".join(f"j{i + 1} {db:.3f} dB / {deg:.2f} deg" for i, (db, deg) in
                      enumerate(residuals))  # fmt: skip
    rows.append(
        'calibration = "scripts/calibrate_arm.py (cobot_drill.identification.calibrate.'
        "calibrate_robust): the gains refined on the coupled arm's sampled small-signal model "
        "at q_nom so that each joint's reported response matches T_i over 0.01-20 Hz (the "
        "paper's joints weighted 1, the assumed 0.2), stable with a 5 kg hand and a 50000 N/m "
        "board; velocity and acceleration feed-forward (f3 = f4 = 0). Worst deviation from T_i "
        f'on that model: {worst}"'
    )
    for i, k in enumerate(names):
        vals = ", ".join(f"{v:.10g}" for v in gains[i])
        rows.append(f"{k} = [{vals}]")
    return "\n".join(rows)


def coupled_responses(arm, gains: np.ndarray, K: np.ndarray, G0: np.ndarray, f_hz: np.ndarray,
                      joints) -> tuple[dict[int, np.ndarray], float]:  # fmt: skip
    """Each joint's reported response to its own command on the whole arm's small-signal
    sampled model (:mod:`cobot_drill.analysis.arm_model`, the multibody links coupled), and the
    closed loop's spectral radius."""
    from cobot_drill.analysis.arm_model import _tick_maps
    from cobot_drill.analysis.loop import Corner
    from cobot_drill.control.jpc import elastic_small_signal

    arm = dataclasses.replace(arm, ctrl=elastic_small_signal(gains, K, G0))
    S, U, _, _ = _tick_maps(arm, Corner(0.0, 0.0), 0.0, 0.0, arm.substeps)
    lam = np.linalg.eigvals(S)
    n = arm.n
    nc = arm.ctrl.L.shape[0] - n
    Ns = S.shape[0]
    cols = [j - 1 for j in joints]
    X = np.array([np.linalg.solve(zk * np.eye(Ns) - S, U[:, cols])
                  for zk in np.exp(2j * np.pi * np.asarray(f_hz) * 1e-3)])  # fmt: skip
    # the link j (reported), read before the tick's command
    out = {j: X[:, nc + n + j - 1, k] for k, j in enumerate(joints)}
    return out, float(np.max(np.abs(lam)))


def calibrate_coupled(robot, gains: np.ndarray, targets: dict, weights: dict,
                      nfreq: int = 40, max_nfev: int = 60, log=None) -> np.ndarray:  # fmt: skip
    """Refine the per-joint gains (9, n) on the coupled arm: the feedback gains scaled by
    factors searched so that every joint's reported response matches its target (weighted
    worst of |ΔdB|/0.5, |Δdeg|/3) with the closed loop stable; each joint's feed-forward the
    least-squares fit on the coupled model."""
    import pinocchio as pin

    from cobot_drill.identification.plant import arm_model

    arm = arm_model(robot)
    K = np.array(robot.joint_physics.stiffness)
    G0 = np.asarray(pin.computeGeneralizedGravityDerivatives(
        robot.pin_model, robot.pin_model.createData(), robot.q_nom))  # fmt: skip
    G0 = 0.5 * (G0 + G0.T)
    n = robot.n_joints
    f = np.geomspace(*F_BAND_HZ, nfreq)
    joints = sorted(targets)
    R = {j: targets[j].freqresp(f) for j in joints}
    fb0 = gains[:5].copy()

    def with_ff(p):
        g = np.zeros((9, n))
        g[:5] = fb0 * np.exp(p.reshape(5, n))
        base, rho = coupled_responses(arm, g, K, G0, f, joints)
        cols = []
        for m in range(4):
            gm = g.copy()
            gm[5 + m] = 1.0
            cols.append(coupled_responses(arm, gm, K, G0, f, joints)[0])
        for j in joints:
            w = 1.0 / np.abs(R[j])
            A = np.array([cols[m][j] - base[j] for m in range(4)]).T * w[:, None]
            y = (R[j] - base[j]) * w
            sc = np.array([1.0, 1e-2, 1e-4, 1e-6])
            sol = np.linalg.lstsq(np.vstack([A.real, A.imag]) * sc,
                                  np.concatenate([y.real, y.imag]), rcond=None)[0] * sc  # fmt: skip
            g[5:, j - 1] = sol
        return g, rho

    def err(p):
        g, rho = with_ff(p)
        H, _ = coupled_responses(arm, g, K, G0, f, joints)
        res = [np.concatenate([20 * np.log10(np.abs(H[j] / R[j])) / 0.5,
                               np.angle(H[j] / R[j], deg=True) / 3.0]) * weights[j]
               for j in joints]  # fmt: skip
        res.append(np.array([1e4 * max(0.0, rho - RHO_MAX)]))
        if log is not None:
            log(f"worst {max(np.max(np.abs(r)) for r in res[:-1]):.3f} rho {rho:.5f}")
        return np.concatenate(res)

    r = scipy.optimize.least_squares(err, np.zeros(5 * n), max_nfev=max_nfev, diff_step=1e-3)
    return with_ff(r.x)[0]


def _coupled_setup(robot):
    import pinocchio as pin

    from cobot_drill.identification.plant import arm_model

    G0 = np.asarray(pin.computeGeneralizedGravityDerivatives(
        robot.pin_model, robot.pin_model.createData(), robot.q_nom))  # fmt: skip
    return arm_model(robot), np.array(robot.joint_physics.stiffness), 0.5 * (G0 + G0.T)


def coupled_deviation(robot, gains: np.ndarray, targets: dict,
                      nfreq: int = 40) -> list[tuple[float, float]]:  # fmt: skip
    """Per joint (in ``targets``' order) the worst |ΔdB|, |Δdeg| of the coupled sampled model's
    reported response from its target over the band."""
    arm, K, G0 = _coupled_setup(robot)
    f = np.geomspace(*F_BAND_HZ, nfreq)
    H, _ = coupled_responses(arm, gains, K, G0, f, sorted(targets))
    out = []
    for j in sorted(targets):
        x = H[j] / targets[j].freqresp(f)
        out.append((float(np.max(np.abs(20 * np.log10(np.abs(x))))),
                    float(np.max(np.abs(np.angle(x, deg=True))))))  # fmt: skip
    return out


#: Loads the calibrated arm must stay stable with (hand mass at the tool [kg], stiffness at the
#: tip [N/m]): the operator's hand and the board the paper drilled.
ROBUST_CASES = ((0.0, 0.0), (5.0, 0.0), (0.0, 50000.0), (5.0, 50000.0), (2.0, 17000.0))


def as_gains(p: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Feedback gains (5, n) from the torque-feedback form's (K_P, K_D, K_T, K_S, K_I) > 0
    (docs/jpc.md): k_q = −K K_T, k_qd = −K K_S, k_th = K_P − k_q, k_thd = K_D − k_qd,
    k_i = −K_I."""
    KP, KD, KT, KS, KI = p
    kq, kqd = -K * KT, -K * KS
    return np.array([kq, kqd, KP - kq, KD - kqd, -KI])


def torque_feedback_form(fb: np.ndarray, K: np.ndarray) -> np.ndarray:
    """(K_P, K_D, K_T, K_S, K_I) of feedback gains (5, n) (inverse of :func:`as_gains`)."""
    kq, kqd, kth, kthd, ki = fb
    return np.array([kq + kth, kqd + kthd, -kq / K, -kqd / K, -ki])


def calibrate_robust(robot, gains: np.ndarray, targets: dict, weights: dict,
                     nfreq: int = 30, max_nfev: int = 30, log=None,
                     n_ff: int = 2) -> np.ndarray:  # fmt: skip
    """Refine the gains (9, n) in the torque-feedback form (motor PD and integral action
    positive, torque feedback and its derivative of either sign) so that each joint's reported
    response on the coupled arm matches its target and the closed loop is stable for every
    load of :data:`ROBUST_CASES`; the feed-forward of the command's first ``n_ff`` derivatives
    by least squares (2: velocity and acceleration; the jerk and snap of a 1 kHz command that
    changes its slope at every admittance sample kick the wrist to its torque limit)."""
    from cobot_drill.analysis.arm_model import _tick_maps
    from cobot_drill.analysis.loop import Corner
    from cobot_drill.control.jpc import elastic_small_signal

    arm, K, G0 = _coupled_setup(robot)
    n = robot.n_joints
    f = np.geomspace(*F_BAND_HZ, nfreq)
    joints = sorted(targets)
    R = {j: targets[j].freqresp(f) for j in joints}
    tf0 = torque_feedback_form(gains[:5], K)
    pos = [0, 1, 4]  # K_P, K_D, K_I > 0 (log); K_T, K_S of either sign (scaled)
    scale = np.array([1.0, 1.0, 1.0, 1e-2, 1.0])[:, None]
    x0 = tf0 / scale
    x0[pos] = np.log(np.maximum(tf0[pos], 1e-4))
    x0 = x0.ravel()

    def full(p):
        g = np.zeros((9, n))
        q = p.reshape(5, n) * scale
        q[pos] = np.exp(p.reshape(5, n)[pos])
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
            g[5 : 5 + n_ff, j - 1] = (
                np.linalg.lstsq(
                    np.vstack([A.real, A.imag]) * sc, np.concatenate([y.real, y.imag]), rcond=None
                )[0]
                * sc
            )
        return g  # fmt: skip

    def err(p):
        g = full(p)
        H, _ = coupled_responses(arm, g, K, G0, f, joints)
        res = [np.concatenate([20 * np.log10(np.abs(H[j] / R[j])) / 0.5,
                               np.angle(H[j] / R[j], deg=True) / 3.0]) * weights[j]
               for j in joints]  # fmt: skip
        a2 = dataclasses.replace(arm, ctrl=elastic_small_signal(g, K, G0))
        rhos = [float(np.max(np.abs(np.linalg.eigvals(
            _tick_maps(a2, Corner(m_h, 0.0), k, 0.0, a2.substeps)[0]))))
            for m_h, k in ROBUST_CASES]  # fmt: skip
        lim = np.array([RHO_MAX if k == 0.0 else RHO_MAX_LOADED for _, k in ROBUST_CASES])
        res.append(1e2 * np.maximum(0.0, np.array(rhos) - lim) / (1.0 - lim))
        if log is not None:
            worst = max(np.max(np.abs(r)) for r in res[:-1])
            log(f"worst {worst:.3f} rho {np.round(rhos, 6)}", g, worst, bool(np.all(res[-1] == 0)))
        return np.concatenate(res)

    r = scipy.optimize.least_squares(err, x0, max_nfev=max_nfev, diff_step=1e-2)
    return full(r.x)


def passive_start(robot, targets: dict) -> np.ndarray:
    """A stable start (9, n) in the torque-feedback form: the motor's inertia halved by the
    torque feedback (K_T = 1), a small torque-derivative gain (K_S = 2 ms), the motor stiffness
    K_P in series with the spring giving the link T_i's natural frequency on M_ii, K_D for T_i's
    damping on M_ii + B/2, K_I = K_P · 1/s; no feed-forward."""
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
