"""The small-signal multibody model of the JPC-held arm, its tool and the operator's hand, and the
admittance loop closed around it: poles from eigenvalues, continuous or sampled (the JPC's exact
tick map, MuJoCo's semi-implicit substeps). Methods: docs/robot.md.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import math

import numpy as np
import scipy.linalg
import scipy.signal

from cobot_drill.analysis.errors import AnalysisError
from cobot_drill.analysis.loop import Corner, check_pair
from cobot_drill.analysis.settings import FilterSettings, Sampling
from cobot_drill.control.filters import admittance_digital, admittance_parts, butterworth_digital
from cobot_drill.control.jpc import JPCSmallSignal


def _arr(x, shape: tuple[int, ...], name: str) -> np.ndarray:
    a = np.array(x, dtype=float)
    if a.shape != shape or not np.all(np.isfinite(a)):
        raise AnalysisError(f"{name} must be a finite array of shape {shape}, got {a.shape}")
    a.setflags(write=False)
    return a


@dataclasses.dataclass(frozen=True, eq=False)
class JointTerms:
    """The joints' physics in the small-signal model (docs/robot.md); rotor_inertia empty: rigid.
    Velocity-proportional forces c_* [N·m·s/rad] are viscous friction and the Coulomb slope."""

    G0: np.ndarray  # the gravity's stiffness ∂g/∂q of arm and tool [N·m/rad] (n, n)
    c_link: np.ndarray  # on each arm joint (n)
    rotor_inertia: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))  # [kg·m²]
    # the transmission's spring and damper, rotor to link (elastic) (n)
    stiffness: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    damping: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    c_rotor: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))  # on each rotor
    # −∂(Jᵀf)/∂q of the static loads (feed force at the hand, board at the bit) [N·m/rad] (n, n)
    K_load: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        n = np.asarray(self.G0).shape[0]
        object.__setattr__(self, "G0", _arr(self.G0, (n, n), "G0"))
        k_load = np.zeros((n, n)) if np.asarray(self.K_load).size == 0 else self.K_load
        object.__setattr__(self, "K_load", _arr(k_load, (n, n), "K_load"))
        object.__setattr__(self, "c_link", _arr(self.c_link, (n,), "c_link"))
        nr = np.asarray(self.rotor_inertia).size
        if nr not in (0, n):
            raise AnalysisError(f"rotor_inertia has {nr} values for {n} joints")
        for name in ("rotor_inertia", "stiffness", "damping", "c_rotor"):
            object.__setattr__(self, name, _arr(getattr(self, name), (nr,), name))

    @property
    def elastic(self) -> bool:
        return self.rotor_inertia.size > 0

    @property
    def n_x(self) -> int:
        """Generalised coordinates: the joints, and the rotors (elastic)."""
        n = self.c_link.size
        return 2 * n if self.elastic else n


@dataclasses.dataclass(frozen=True, eq=False)
class ArmModel:
    """The numbers of the small-signal model (docs/robot.md) at one operating point; ``joints``
    None: ideal rigid joints and the computed-torque servo's ``jpc_map``, else with ``ctrl``."""

    M: np.ndarray  # the controller's joint-space inertia of arm and tool (n, n)
    J_tip: np.ndarray  # the tip's 6×n Jacobian (linear rows first, base-aligned axes)
    J_hand: np.ndarray  # the hand's 6×n Jacobian at its centre of mass
    sensed: np.ndarray  # Σ m_b J_b,a over the tool's bodies beyond the sensor, hand excluded (n)
    u: np.ndarray  # J⁺ e_a: joint references per metre along the axis (n)
    tf: np.ndarray  # (b1, b0, a1, a0) of T_i per joint (n, 4)
    kp: float  # the servo's gains [1/s²]
    kd: float  # [1/s]
    axis: int = 0  # the drilling axis (0 = x)
    hand_gyration_m: float = math.sqrt(0.4) * 0.04  # rotational inertia m_h·ρ²·I
    contact_stiffness_n_per_m: float = math.inf  # the bit-board contact, in series with the board
    env_mass_kg: float = 0.0  # the board face's, moving with the tip in contact (k_eq > k_h)
    site: str = "tcp"  # the tip's name (for reports)
    # JointPositionController.linear_map: [y, w, u_k, u_{k−1}, q, qd] → [y', w', a_lin] (3n, 6n)
    jpc_map: np.ndarray | None = None
    substep_s: float = 0.0005  # the physics step
    substeps: int = 2  # physics steps per JPC tick
    joints: JointTerms | None = None
    ctrl: JPCSmallSignal | None = None  # JointPositionController.small_signal

    def __post_init__(self) -> None:
        if (self.joints is None) != (self.ctrl is None):
            raise AnalysisError("ArmModel: joints and ctrl go together (the physical model)")
        n = np.asarray(self.M).shape[0]
        object.__setattr__(self, "M", _arr(self.M, (n, n), "M"))
        for name, shape in (("J_tip", (6, n)), ("J_hand", (6, n)), ("sensed", (n,)),
                            ("u", (n,)), ("tf", (n, 4))):  # fmt: skip
            object.__setattr__(self, name, _arr(getattr(self, name), shape, name))
        if self.jpc_map is not None:
            object.__setattr__(self, "jpc_map", _arr(self.jpc_map, (3 * n, 6 * n), "jpc_map"))

    @property
    def n(self) -> int:
        return self.M.shape[0]

    @property
    def n_c(self) -> int:
        """The JPC's states in continuous time (rigid ideal joints: y, w per joint)."""
        return 2 * self.n if self.ctrl is None else self.ctrl.n_c

    @property
    def tick_law(self) -> tuple[np.ndarray, int]:
        """(L, n_z): the JPC's tick map [z, u_k, u_prev, q, qd] → [z', τ or a], n_z states."""
        if self.ctrl is None:
            assert self.jpc_map is not None
            return self.jpc_map, 2 * self.n
        return self.ctrl.L, self.ctrl.L.shape[0] - self.n

    def plant(
        self, corner: Corner, k_eq: float, k_h: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, float]:
        """(A, B, B1, C, D, E) of x_ref (and slope) → F_int, state [z, x, v] (docs/robot.md); the
        hand m_eq, b_eq of ``corner`` and k_h [N/m], the board's k_eq − k_h at the tip."""
        Mt, Kx, C, T, S, k_b, jt, jh, s_x = _physical_matrices(self, corner, k_eq, k_h)
        hand = (jh, k_h, corner.b_eq)
        A, B, B1, F, D, E = continuous_plant(self, (Mt, Kx, C, T, S), (jt, k_b), hand, s_x, self.u)
        return A, B, B1, F, float(D), float(E)


def _servo_law(arm: ArmModel) -> JPCSmallSignal:
    """The computed-torque servo of rigid ideal joints as a continuous law in a = τ/M (T = M):
    z = [y, w] the T_i prefilter's, a = θ̈_des + kd (θ̇_des − θ̇) + kp (y − θ)."""
    n, (b1, b0, a1, a0), kp, kd = arm.n, arm.tf.T, arm.kp, arm.kd
    Z, Id = np.zeros((n, n)), np.eye(n)
    A = np.block([[Z, Id], [-np.diag(a0), -np.diag(a1)]])
    Bu = np.vstack([np.diag(b1), np.diag(b0 - a1 * b1)])
    Cz = np.hstack([np.diag(kp - a0), np.diag(kd - a1)])
    Du = np.diag(b0 - a1 * b1 + kd * b1)
    return JPCSmallSignal(
        np.zeros(0), A, Bu, 0.0 * Bu, Cz, Du, np.diag(b1), -kp * Id, -kd * Id, "links"
    )


def _physical_matrices(arm: ArmModel, corner: Corner, k_eq: float, k_h: float):
    """(M_t, K_x, C, T, S, k_b, jt, jh, s_x) in x = [q (, θ)] (docs/robot.md): K_x, C the arm's
    alone, T (N_x, n) the JPC's output, S (n, N_x) what is measured (rigid ideal joints: K_x =
    C = 0, T = M, S = I)."""
    jt_, n, Jh = arm.joints, arm.n, arm.J_hand
    Mh = corner.m_eq * (Jh[:3].T @ Jh[:3] + arm.hand_gyration_m**2 * Jh[3:].T @ Jh[3:])
    jt, jh = arm.J_tip[arm.axis], Jh[arm.axis]
    k_b = k_eq - k_h
    m_env = arm.env_mass_kg if k_b > 0 else 0.0
    k_c = arm.contact_stiffness_n_per_m
    if k_b > 0 and math.isfinite(k_c):
        k_b = k_b * k_c / (k_b + k_c)
    s_x = arm.sensed + corner.m_eq * jh + m_env * jt
    M_arm = arm.M + Mh + m_env * np.outer(jt, jt)
    if jt_ is None:
        Z = np.zeros((n, n))
        return M_arm, Z, Z.copy(), arm.M, np.eye(n), k_b, jt, jh, s_x
    Nx = jt_.n_x
    Mt = np.pad(M_arm, (0, Nx - n))
    Kx = np.pad(jt_.G0 + jt_.K_load, (0, Nx - n))
    C = np.pad(np.diag(jt_.c_link), (0, Nx - n))
    T = np.eye(Nx, n, -n if jt_.elastic else 0)  # the JPC drives the rotors (elastic), else links
    if jt_.elastic:
        r = slice(n, 2 * n)
        Mt[r, r] = np.diag(jt_.rotor_inertia)
        K, D = np.diag(jt_.stiffness), np.diag(jt_.damping)
        Kx += np.block([[K, -K], [-K, K]])  # the transmission, link to rotor
        C += np.block([[D, -D], [-D, D + np.diag(jt_.c_rotor)]])
    S = np.eye(n, Nx)  # reported: the links (elastic: through the torque sensors)
    return Mt, Kx, C, T, S, k_b, jt, jh, s_x


def _quad(J: np.ndarray, K: np.ndarray | float) -> np.ndarray:
    """Jᵀ K J of rows ``J`` (p, n) and a (p, p) ``K``; K J Jᵀ of one row (n,) and a scalar."""
    return K * np.outer(J, J) if J.ndim == 1 else J.T @ K @ J


def continuous_plant(
    arm: ArmModel, mats: tuple, tip: tuple, hand: tuple, sensed: np.ndarray, u: np.ndarray
) -> tuple[np.ndarray, ...]:
    """(A, B, B1, C, D, E) of references u x_ref (and slope) → F_int, state [z, x, v]; mats
    (M_t, K_x, C, T, S) and the rest as :func:`tick_map`'s (rigid ideal joints: _servo_law)."""
    c = arm.ctrl or _servo_law(arm)
    Mt, Kx, C, T, S = mats
    (Jt, Kt), (Jh, Kh, Bh) = tip, hand
    n, Nx, nc = arm.n, Mt.shape[0], c.n_c
    Ke = Kx.copy()
    Ke[:n, :n] += _quad(Jt, Kt) + _quad(Jh, Kh)
    Ce = C.copy()
    Ce[:n, :n] += _quad(Jh, Bh)
    Minv = np.linalg.inv(Mt)
    N = nc + 2 * Nx
    iz, ix, iv = slice(0, nc), slice(nc, nc + Nx), slice(nc + Nx, N)
    Sm = np.eye(Nx) if c.measures == "all" else S  # what the JPC reads
    tau_X = np.hstack([c.Cz, c.Dq @ Sm, c.Dqd @ Sm])  # over [z, x, v]
    tau_r, tau_s = c.Du @ u, c.Ds @ u
    A = np.zeros((N, N))
    A[iz, iz] = c.A
    if c.Cq is not None:
        A[iz, ix] = c.Cq
    A[ix, iv] = np.eye(Nx)
    acc_X = Minv @ (T @ tau_X)
    acc_X[:, ix] -= Minv @ Ke
    acc_X[:, iv] -= Minv @ Ce
    A[iv] = acc_X
    acc_r, acc_s = Minv @ (T @ tau_r), Minv @ (T @ tau_s)
    B = np.concatenate([c.Bu @ u, np.zeros_like(acc_r), acc_r])  # over [z, x, v]
    B1 = np.concatenate([c.Bs @ u, np.zeros_like(acc_s), acc_s])
    Fq = np.zeros((*Jt.shape[:-1], N))
    Fq[..., nc : nc + n] = -(np.dot(Kt, Jt) + np.dot(Kh, Jh))
    Fq[..., nc + Nx : nc + Nx + n] = -np.dot(Bh, Jh)
    return A, B, B1, Fq - sensed @ acc_X[:n], -sensed @ acc_r[:n], -sensed @ acc_s[:n]


#: MuJoCo ≥ 4.2 integrates velocity forces of a tendon that spans two branches of the tree (the
#: rotor-link transmission's damper) explicitly; 4.0-4.1 put their diagonal in the implicit
#: matrix (MuJoCo 4.2.0 changelog, bug fixes: "cross-branch tendon and actuator velocity forces").
CROSS_BRANCH_DAMPING_EXPLICIT = tuple(
    int(v) for v in importlib.metadata.version("mujoco").split(".")[:2]
) >= (4, 2)


def implicit_damping(C: np.ndarray, joints: JointTerms | None, n: int) -> np.ndarray:
    """The part of ``C`` MuJoCo's implicitfast integrates implicitly (docs/robot.md)."""
    if joints is not None and joints.elastic and CROSS_BRANCH_DAMPING_EXPLICIT:
        return np.diag(np.concatenate([joints.c_link, joints.c_rotor]))
    C_imp = np.diag(np.diag(C))
    C_imp[:n, :n] = C[:n, :n]
    return C_imp


def _compliance_ss(arm: ArmModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, b_F, c_x): the arm alone held at its references, axial tip force → axial tip travel."""
    A = arm.plant(Corner(0.0, 0.0), 0.0, 0.0)[0]
    Mt = _physical_matrices(arm, Corner(0.0, 0.0), 0.0, 0.0)[0]
    n, nc, Nx = arm.n, arm.n_c, Mt.shape[0]
    bF, cx, g = np.zeros(A.shape[0]), np.zeros(A.shape[0]), np.zeros(Nx)
    g[:n] = cx[nc : nc + n] = arm.J_tip[arm.axis]
    bF[nc + Nx :] = np.linalg.solve(Mt, g)
    return A, bF, cx


def reduced_compliance(
    arm: ArmModel, n_pairs: int = 2
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(num, den) of C(s) = X/F [m/N] of :func:`tip_compliance` reduced to the ``n_pairs`` modes of
    largest |r/p|, the others' static share a constant (C(0) exact)."""
    A, bF, cx = _compliance_ss(arm)
    w, V = np.linalg.eig(A)
    res = (cx @ V) * np.linalg.solve(V, bF)  # the residues
    keep = np.abs(res) > 1e-14 * np.max(np.abs(res))
    p, r = w[keep], res[keep]
    chosen: list[int] = []
    pairs = 0
    for k in np.argsort(-np.abs(r / p)):
        if k in chosen:
            continue
        if pairs >= n_pairs:
            break
        chosen.append(int(k))
        if abs(p[k].imag) > 1e-9:  # and its conjugate
            chosen.append(int(np.argmin(np.abs(p - np.conj(p[k])))))
        pairs += 1
    rest = [k for k in range(p.size) if k not in chosen]
    d = float(np.real(np.sum(-r[rest] / p[rest]))) if rest else 0.0
    num, den = scipy.signal.invres(r[chosen], p[chosen], [d] if d else [])
    return tuple(np.real(num).tolist()), tuple(np.real(den).tolist())


def tip_compliance(arm: ArmModel, f_hz: np.ndarray | float) -> np.ndarray:
    """X/F [m/N] at the tip along the axis of the JPC-held arm alone (references held) at f_hz
    [Hz] (0: static): the compliance in series with the board (rigid ideal joints: c/(s² + Kd s
    + Kp))."""
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    A, bF, cx = _compliance_ss(arm)
    N = A.shape[0]
    return np.array([cx @ np.linalg.solve(2j * np.pi * fk * np.eye(N) - A, bF) for fk in f])


def continuous_matrix(
    arm: ArmModel, m: float, b: float, corner: Corner, k_eq: float, k_h: float,
    filt: FilterSettings,
) -> np.ndarray:  # fmt: skip
    """The closed loop's state matrix (continuous time): plant, H, Y = 1/(m s + b), ẋ_ref = v."""
    A, B, B1, C, D, E = arm.plant(corner, k_eq, k_h)
    nh, dh = scipy.signal.butter(filt.order, 2 * np.pi * filt.fc_hz, analog=True)
    Ah, Bh, Ch, _ = scipy.signal.tf2ss(nh, dh)
    Bh, Ch = Bh[:, 0], Ch[0]
    nx, nhs = A.shape[0], Ah.shape[0]
    N = nx + nhs + 2
    Acl = np.zeros((N, N))
    ix, ih, iv, ir = slice(0, nx), slice(nx, nx + nhs), nx + nhs, nx + nhs + 1
    Acl[ix, ix] = A  # the plant
    Acl[ix, ir] = B
    Acl[ix, iv] = B1
    Acl[ih, ih] = Ah  # H
    Acl[ih, ix] = np.outer(Bh, C)
    Acl[ih, ir] = Bh * D
    Acl[ih, iv] = Bh * E
    Acl[iv, ih] = Ch / m  # Y, the integrator
    Acl[iv, iv] = -b / m
    Acl[ir, iv] = 1.0
    return Acl


def _tick_maps(
    arm: ArmModel, corner: Corner, k_eq: float, k_h: float, substeps: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(S, U, Fs, Fu) of :func:`tick_map` with the environment along the axis."""
    Mt, Kx, C, T, S, k_b, jt, jh, s_x = _physical_matrices(arm, corner, k_eq, k_h)
    return tick_map(arm, Mt, Kx, C, T, S, (jt, k_b), (jh, k_h, corner.b_eq), s_x, substeps)


def _along(J: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Jᵀ f: generalised forces of ``f`` along rows ``J`` (p, n), or one row (n,) of f (N,)."""
    return np.outer(J, f) if J.ndim == 1 else J.T @ f


def tick_map(
    arm: ArmModel, Mt: np.ndarray, Kx: np.ndarray, C: np.ndarray, T: np.ndarray,
    S: np.ndarray, tip: tuple, hand: tuple, sensed: np.ndarray, substeps: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """(S, U, Fs, Fu): one JPC tick s' = S s + U u (u the joint references), the force read in its
    last substep F = Fs s + Fu u (docs/robot.md, "sampled loop"), s = [z, u_prev, x, v, q_m, q̇_m].

    Mt, Kx, C, T, S of :func:`_physical_matrices` (the environment's inertia in M_t); tip (J_t,
    K_t [N/m]), hand (J_h, K_h [N/m], B_h [N·s/m]) and sensed (the inertia the sensor reads): rows
    (p, n) and (p, p) matrices, or along one axis (n,) and scalars."""
    Jt, Kt = tip
    Jh, Kh, Bh = hand
    n, h = arm.n, arm.substep_s
    Wi = np.linalg.inv(Mt + h * implicit_damping(C, arm.joints, n))
    L, nc = arm.tick_law
    # what the JPC reads (rigid ideal joints: the joints; the computed-torque servo τ = M a)
    Sm = S if arm.ctrl is None or arm.ctrl.measures != "all" else np.eye(Mt.shape[0])
    Nx, nm = Mt.shape[0], Sm.shape[0]
    Ks = Kx.copy()
    Ks[:n, :n] += _quad(Jt, Kt)
    N = nc + n + 2 * Nx + 2 * n
    iz, iup = slice(0, nc), slice(nc, nc + n)
    ix, iv = slice(nc + n, nc + n + Nx), slice(nc + n + Nx, nc + n + 2 * Nx)
    im, imd = slice(nc + n + 2 * Nx, nc + 2 * n + 2 * Nx), slice(nc + 2 * n + 2 * Nx, N)
    X = np.zeros((nc + 2 * n + 2 * nm, N + n))  # columns: the state s, then the references u
    X[:nc, iz] = np.eye(nc)
    X[nc : nc + n, N:] = np.eye(n)
    X[nc + n : nc + 2 * n, iup] = np.eye(n)
    X[nc + 2 * n : nc + 2 * n + nm, ix] = Sm
    X[nc + 2 * n + nm :, iv] = Sm
    law = L @ X
    tau = T @ law[nc:]
    # The hand's spring and damper from last tick's sensors, held over this tick.
    fh = np.zeros(Jh.shape[:-1] + (N + n,))
    fh[..., im] = -np.dot(Kh, Jh)
    fh[..., imd] = -np.dot(Bh, Jh)
    Fh = np.zeros((Nx, N + n))
    Fh[:n] = _along(Jh, fh)
    cur, cols = np.eye(N, N + n), (slice(0, N), slice(N, N + n))
    F = meas = None
    # MuJoCo's semi-implicit Euler: v += h W⁻¹ f, x += h v, the board's spring every substep.
    for k in range(substeps):
        x, v = cur[ix], cur[iv]
        acc = Wi @ (tau + Fh - Ks @ x - C @ v)
        if k == substeps - 1:
            # per column block (a vector-matrix product's rounding depends on the width)
            F = [-np.dot(Kt, Jt @ x[:n, c]) + fh[..., c] - sensed @ acc[:n, c] for c in cols]
            meas = np.vstack([x[:n], v[:n]])
        cur[iv] = v + h * acc
        cur[ix] = x + h * cur[iv]
    cur[iz] = law[:nc]
    cur[iup] = np.eye(n, N + n, N)
    cur[nc + n + 2 * Nx :] = meas
    assert F is not None
    return cur[:, :N], cur[:, N:], *F


SampledPlant = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, float]


def sampled_plant(
    arm: ArmModel, corner: Corner, k_eq: float, k_h: float, sampling: Sampling
) -> SampledPlant:
    """(Az, Rp, Rn, Cm, Dp, Dn), m, b-free (:func:`sample_ticks`): s_k+1 = Az s_k + Rp x_ref,k−1 +
    Rn x_ref,k, the force sample F_k+1 = Cm s_k + Dp x_ref,k−1 + Dn x_ref,k."""
    if arm.jpc_map is None and arm.ctrl is None:
        raise AnalysisError("the sampled multibody loop needs the JPC's map (ArmModel.jpc_map)")
    S, U, Fs, Fu = _tick_maps(arm, corner, k_eq, k_h, arm.substeps)
    Az, Rp, Rn, Cm, Dp, Dn = sample_ticks(S, U, Fs, Fu, arm.u, sampling)
    return Az, Rp, Rn, Cm, float(Dp), float(Dn)


def sample_ticks(
    S: np.ndarray, U: np.ndarray, Fs: np.ndarray, Fu: np.ndarray, u: np.ndarray,
    sampling: Sampling,
) -> tuple[np.ndarray, ...]:  # fmt: skip
    """(Az, Rp, Rn, Cm, Dp, Dn): one sample's ticks s' = S s + U u_j, u_j = u ((1 − a_j) x_ref,k−1
    + a_j x_ref,k) (a_j = (j + 1)/n_t, held: 1), F = Fs s + Fu u_j read in the last; u (n[, p])."""
    n_t = sampling.ticks_per_sample
    interp = sampling.reference_mode == "interpolate"
    Az, Rp = np.eye(S.shape[0]), np.zeros(S.shape[:1] + u.shape[1:])
    Rn = Rp  # reassigned, never written
    meas = ()
    for j in range(n_t):
        a_j = (j + 1) / n_t if interp else 1.0
        up, un = (1.0 - a_j) * u, a_j * u
        if j == n_t - 1:
            meas = (Fs @ Az, Fs @ Rp + Fu @ up, Fs @ Rn + Fu @ un)
        Az, Rp, Rn = S @ Az, S @ Rp + U @ up, S @ Rn + U @ un
    return Az, Rp, Rn, *meas


def sampled_matrix(
    arm: ArmModel, m: float, b: float, corner: Corner, k_eq: float, k_h: float,
    filt: FilterSettings, sampling: Sampling, plant: SampledPlant | None = None,
) -> np.ndarray:  # fmt: skip
    """The closed loop's transition matrix over one sample (docs/robot.md), state [s, x_ref,k−1,
    H_d's, v_{k−1}, F_filt,k−1, the d + 1 latest forces]; ``plant``: :func:`sampled_plant`'s."""
    num_y, den_y = admittance_digital(m, b, sampling.fs_hz, sampling.admittance_method)
    y0, y1 = num_y / den_y[0]
    d1 = den_y[1] / den_y[0]
    plant = plant or sampled_plant(arm, corner, k_eq, k_h, sampling)
    return _sampled_matrix(plant, filt, sampling, y0, y1, d1)


def _sampled_matrix(
    plant: SampledPlant, filt: FilterSettings, sampling: Sampling, y0: float, y1: float,
    d1: float,
) -> np.ndarray:  # fmt: skip
    """:func:`sampled_matrix` of the admittance v_k = y0 F_k + y1 F_k−1 − d1 v_k−1."""
    Az, Rp, Rn, Cm, Dp, Dn = plant
    Ns = Az.shape[0]
    T = sampling.dt_s
    b_h, a_h = butterworth_digital(filt.fc_hz, sampling.fs_hz, filt.order)
    Ah, Bh, Ch, Dh = scipy.signal.tf2ss(b_h, a_h)
    Bh, Ch, Dh = Bh[:, 0], Ch[0], float(Dh[0, 0])
    nd = sampling.delay_samples
    ir, iv = Ns, Ns + 1 + Ah.shape[0]
    iX, ih, ig, iF = slice(0, Ns), slice(Ns + 1, iv), iv + 1, iv + 2
    N = iF + nd + 1
    P = np.zeros((N, N))
    row_Fc = np.eye(N)[iF + nd]  # the newest force
    row_filt = Dh * row_Fc
    row_filt[ih] = Ch
    row_v = np.zeros(N)
    row_v[iv] = -d1
    row_v += y0 * row_filt
    row_v[ig] += y1
    row_r = np.eye(N)[ir] + T * row_v
    P[iX, iX] = Az
    P[iX] += np.outer(Rp, np.eye(N)[ir]) + np.outer(Rn, row_r)
    P[ir] = row_r
    P[ih, ih] = Ah
    P[ih] += np.outer(Bh, row_Fc)
    P[iv] = row_v
    P[ig] = row_filt
    new_F = np.zeros(N)
    new_F[iX] = Cm
    new_F[ir] += Dp
    new_F += Dn * row_r
    P[iF] = new_F
    for i in range(nd):
        P[iF + 1 + i, iF + i] = 1.0
    return P


def poles(
    arm: ArmModel, m: float, b: float, corner: Corner, k_eq: float, k_h: float,
    filt: FilterSettings | None = None, sampling: Sampling | None = None,
    plant: SampledPlant | None = None,
) -> np.ndarray:  # fmt: skip
    """Closed-loop poles [rad/s] (sampled: s = ln(z)/T, the buffers' z = 0 dropped)."""
    ev = eigenvalues(arm, m, b, corner, k_eq, k_h, filt, sampling, plant)
    if sampling is None:
        return ev
    z = ev[np.abs(ev) > 1e-12]
    return np.log(z.astype(complex)) / sampling.dt_s


def eigenvalues(
    arm: ArmModel, m: float, b: float, corner: Corner, k_eq: float, k_h: float,
    filt: FilterSettings | None = None, sampling: Sampling | None = None,
    plant: SampledPlant | None = None,
) -> np.ndarray:  # fmt: skip
    """Eigenvalues of :func:`continuous_matrix` (``sampling`` None) or :func:`sampled_matrix`."""
    check_pair(m, b)
    filt = filt or FilterSettings.of()
    if sampling is None:
        return np.linalg.eigvals(continuous_matrix(arm, m, b, corner, k_eq, k_h, filt))
    return np.linalg.eigvals(sampled_matrix(arm, m, b, corner, k_eq, k_h, filt, sampling, plant))


def stable_grid(
    arm: ArmModel, m: np.ndarray, b: np.ndarray, corner: Corner, k_eq: float, k_h: float,
    filt: FilterSettings | None = None, sampling: Sampling | None = None,
    plant: SampledPlant | None = None,
) -> np.ndarray:  # fmt: skip
    """Stability over the grid m × b, bool (n_m, n_b), from one batched eigenvalue call."""
    # the closed-loop matrix is affine in the admittance's (1/m, b/m), sampled (y0, y1, d1)
    m = np.asarray(m, dtype=float)
    b = np.asarray(b, dtype=float)
    check_pair(m[:, None], b[None, :])
    filt = filt or FilterSettings.of()
    mm, bb = np.meshgrid(m, b, indexing="ij")
    if sampling is None:
        # A(1/m, b/m) = A0 + (1/m) A_inv + (b/m) A_b from three evaluations.
        A1 = continuous_matrix(arm, 1.0, 1.0, corner, k_eq, k_h, filt)
        A2 = continuous_matrix(arm, 1.0, 2.0, corner, k_eq, k_h, filt)
        A3 = continuous_matrix(arm, 2.0, 2.0, corner, k_eq, k_h, filt)
        A_b = A2 - A1  # per unit b/m
        A_inv = 2.0 * (A1 - A3)  # per unit 1/m (b/m = 1 in both)
        A0 = A1 - A_inv - A_b
        mats = A0 + (1.0 / mm)[..., None, None] * A_inv + (bb / mm)[..., None, None] * A_b
        return np.all(np.linalg.eigvals(mats).real < 0, axis=-1)
    plant = plant or sampled_plant(arm, corner, k_eq, k_h, sampling)
    num, pm, pb = admittance_parts(sampling.fs_hz, sampling.admittance_method)
    den0 = mm * pm[0] + bb * pb[0]
    y0, y1 = num[0] / den0, num[1] / den0
    d1 = (mm * pm[1] + bb * pb[1]) / den0
    P0 = _sampled_matrix(plant, filt, sampling, 0.0, 0.0, 0.0)
    basis = [_sampled_matrix(plant, filt, sampling, *e) - P0 for e in np.eye(3)]
    mats = P0 + sum(c[..., None, None] * B for c, B in zip((y0, y1, d1), basis, strict=True))
    return np.all(np.abs(np.linalg.eigvals(mats)) < 1.0, axis=-1)
