"""The simulated FRI Joint Position Controller (JPC) at 1 kHz: rigid joints, T_i as a prefilter and
a computed-torque servo (the paper's assumptions); elastic joints, state feedback with integral
action calibrated to the T_i (Albu-Schäffer/Ott/Hirzinger). Methods: docs/jpc.md."""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin
import scipy.linalg

from cobot_drill.control.joint_dynamics import JointDynamics, ServoGains
from cobot_drill.control.joint_dynamics import JointTF as JointTF
from cobot_drill.control.joint_dynamics import load_joint_dynamics as load_joint_dynamics
from cobot_drill.control.spec import JPC_RATE_HZ
from cobot_drill.errors import ConfigError, InputError
from cobot_drill.model.robot import JointPhysics, RobotModel
from cobot_drill.run.kernels import kernel

#: Control rate of FRI's joint position controller [Hz].
RATE_HZ = JPC_RATE_HZ
DT = 1.0 / RATE_HZ

#: Bandwidth of the decentralised PD comparison mode [rad/s]: diag(M)·ω² ignores the inertial
#: coupling, unstable above ≈ 60 rad/s at 1 kHz.
PD_OMEGA = 40.0


class JPCError(InputError):
    """Bad input to the joint position controller (shape, NaN, not reset)."""


class ControlMode(enum.StrEnum):
    """Inner servo of the JPC."""

    COMPUTED_TORQUE = "computed_torque"
    PD = "pd"


def servo_spectral_radius(gains: ServoGains, dt: float = DT, substeps: int = 2) -> float:
    """Largest |eigenvalue| of the servo's sampled error dynamics [-]: a double integrator (exact
    computed torque), the torque held over ``dt``, ``substeps`` semi-implicit Euler steps."""
    h = dt / substeps
    S = np.array([[1.0, h], [0.0, 1.0]])
    b = np.array([h * h, h])
    P, Bt = np.eye(2), np.zeros(2)
    for _ in range(substeps):
        P, Bt = S @ P, S @ Bt + b
    Phi = P + np.outer(Bt, [-gains.kp, -gains.kd])
    return float(np.max(np.abs(np.linalg.eigvals(Phi))))


def feedforward_taps(gains: np.ndarray, dt: float = DT) -> np.ndarray:
    """The elastic law's feed-forward as taps (5, n) on u_k .. u_{k−4}: Σ_m f_m ∇^m u / dt^m
    (``gains`` (9, n), rows f1..f4 last)."""
    c = np.zeros((5, gains.shape[1]))
    for m in range(1, 5):
        for j in range(m + 1):
            c[j] += gains[4 + m] * (-1.0) ** j * math.comb(m, j) / dt**m
    return c


def elastic_small_signal(gains: np.ndarray, K: np.ndarray, G0: np.ndarray,
                         dt: float = DT) -> JPCSmallSignal:  # fmt: skip
    """The elastic joints' law (docs/jpc.md, "Small-signal law") for gains (9, n), springs ``K``
    [N·m/rad] and the gravity stiffness ``G0`` (g(u) ≈ g(q0) + G0 (u − q0)); z = [ξ, u_{k−2},
    u_{k−3}, u_{k−4}], reading x = [q, θ], v = [q̇, θ̇]."""
    n = gains.shape[1]
    Id, Z = np.eye(n), np.zeros((n, n))
    kq, kqd, kth, kthd, ki = (np.diag(v) for v in gains[:5])
    c = [np.diag(v) for v in feedforward_taps(gains, dt)]
    tau_u = G0 + kq + kth @ (Id + G0 / K[:, None])
    # rows [ξ', u_{k−2}', u_{k−3}', u_{k−4}', τ] over [z (4n), u_k, u_{k−1}, x (2n), v (2n)]
    L = np.block(
        [
            [Id, Z, Z, Z, dt * Id, Z, -dt * Id, Z, Z, Z],
            [Z, Z, Z, Z, Z, Id, Z, Z, Z, Z],
            [Z, Id, Z, Z, Z, Z, Z, Z, Z, Z],
            [Z, Z, Id, Z, Z, Z, Z, Z, Z, Z],
            [-ki, c[2], c[3], c[4], tau_u + c[0], c[1], -kq, -kth, -kqd, -kthd],
        ]
    )
    return JPCSmallSignal(
        L=L, A=np.zeros((n, n)), Bu=Id, Bs=np.zeros((n, n)), Cz=-ki, Du=tau_u,
        Ds=np.diag(gains[5]), Dq=np.hstack([-kq, -kth]), Dqd=np.hstack([-kqd, -kthd]),
        drives="rotors", measures="all", Cq=np.hstack([-Id, Z]),
    )  # fmt: skip


@dataclasses.dataclass(frozen=True, eq=False)
class JPCOutput:
    """One JPC update of one arm: ``tau`` [N·m] (n) within ``robot.tau_max``, ``saturated``
    where the commanded torque exceeded it (n bools), ``q_des`` the prefilter's θ_des [rad]."""

    tau: np.ndarray
    saturated: np.ndarray
    q_des: np.ndarray

    @property
    def any_saturated(self) -> bool:
        return bool(self.saturated.any())


@dataclasses.dataclass(frozen=True, eq=False)
class JPCSmallSignal:
    """The JPC's exact linear law around its operating point, in deviations (docs/jpc.md,
    "Small-signal law"): discrete ``[z', τ] = L [z, u_k, u_{k−1}, q, qd]`` (L (3n, 6n) rigid,
    (5n, 10n) elastic), u the joint references, τ the torque's deviation from rest; continuous
    ``ż = A z + Bu u + Bs u̇ (+ Cq x)``, ``τ = Cz z + Du u + Ds u̇ + Dq q + Dqd q̇``. ``drives``
    "links" (τ on the arm's joints) or "rotors" (the motors); ``measures`` "driven" (q, qd the
    driven coordinates) or "all" (every coordinate x = [q, θ]; ``Cq`` ż's dependence on x)."""

    L: np.ndarray
    A: np.ndarray
    Bu: np.ndarray
    Bs: np.ndarray
    Cz: np.ndarray
    Du: np.ndarray
    Ds: np.ndarray
    Dq: np.ndarray
    Dqd: np.ndarray
    drives: str
    measures: str = "driven"
    Cq: np.ndarray | None = None

    @property
    def n_c(self) -> int:
        return self.A.shape[0]


# The work array W (B, ·), one array (numba's cost per argument): [q0, M0, θ_des, τ, τ_cmd] (n
# each), the maxima [|τ_cmd|, |q̇|] (2n), then rigid joints ξ = [y, w, u_k, u_{k−1}, q, q̇, 1]
# (6n + 1) and the map's output before (lin) and after (out) its offsets (offs) (m each; out =
# [y_{k+1}, w_{k+1}, a (, v̄)]), elastic joints u_k .. u_{k−4} (5n) and ξ = ∫ (u − q̂) dt (n);
# last the row's live flag (1.0: computed).
_CT, _CT_PHYSICS, _PD, _ELASTIC = 0, 1, 2, 3  # the laws of _jpc_post


@kernel
def _jpc_pre(W, M, q_ref, q, qd):
    """Before Pinocchio: rigid joints θ_des = y + q0, ξ's inputs, ξ' = L ξ on the live rows (the
    map's non-zeros per output, summed in column order: M = [count, columns, values] (m, 1 +
    2k)), out = lin + offs, the state (y, w) ← out; elastic joints (m = 0) the reference's
    history shifted, u_k = ``q_ref``."""
    B, n = q_ref.shape
    X, m = 7 * n, M.shape[0]
    if m == 0:
        for b in range(B):
            w = W[b]
            for k in range(4, 0, -1):
                for j in range(n):
                    w[X + k * n + j] = w[X + (k - 1) * n + j]
            for j in range(n):
                w[X + j] = q_ref[b, j]
        return
    K = (M.shape[1] - 1) // 2
    LIN = X + 6 * n + 1
    OUT, OFFS = LIN + m, LIN + 2 * m
    for b in range(B):
        w = W[b]
        for j in range(n):
            w[2 * n + j] = w[X + j] + w[j]
            w[X + 3 * n + j] = w[X + 2 * n + j]
            w[X + 2 * n + j] = q_ref[b, j]
            w[X + 4 * n + j] = q[b, j]
            w[X + 5 * n + j] = qd[b, j]
        if w[-1] != 0.0:
            for r in range(m):
                s = 0.0
                for t in range(int(M[r, 0])):
                    s += w[X + int(M[r, 1 + t])] * M[r, 1 + K + t]
                w[LIN + r] = s
        for r in range(m):
            w[OUT + r] = w[LIN + r] + w[OFFS + r]
        for r in range(2 * n):
            w[X + r] = w[OUT + r]


@kernel
def _jpc_post(W, P, q, qd, th, thd, law, j_sample, dt):
    """After Pinocchio (τ_cmd holds its torque): the law's terms (rigid joints' armature and
    friction compensation, M0·a in PD mode, the elastic joints' state feedback, feed-forward and
    integral), τ = τ_cmd clipped to ±τ_max (P[0]); ``j_sample`` ≥ 0 (the tick in its sample):
    the running maxima (:func:`track_peaks`, restarted at 0). A held row (live flag 0) keeps
    its torques. ``dt`` [s]: the tick (an argument: numba's cache keeps a global's old value)."""
    B, n = q.shape
    TC, X = 4 * n, 7 * n
    ACC = X + 6 * n + 1 + (W.shape[1] - 13 * n - 2) // 3 + 2 * n  # rigid: out's a, then v̄
    for b in range(B):
        w = W[b]
        if w[-1] == 0.0:
            continue
        for j in range(n):
            t = w[TC + j]
            if law == _CT_PHYSICS:  # P: τ_max, h·c, f_v, f_c, k_c
                t = t + P[1, j] * w[ACC + j]
                vb = w[ACC + n + j]
                c = P[4, j] * vb
                lo, hi = -P[3, j], P[3, j]
                c = lo if c < lo else c
                c = hi if c > hi else c
                t = t + (P[2, j] * vb + c)
            elif law == _PD:
                t = t + w[n + j] * w[ACC + j]
            elif law == _ELASTIC:  # P: τ_max, K, offset, k_q, k_qd, k_th, k_thd, k_i, taps c_0..c_4
                u = w[X + j]
                e_th = th[b, j] + P[2, j] - u - t / P[1, j]  # θ − u − g(u)/K
                t = t - (P[3, j] * (q[b, j] - u) + P[4, j] * qd[b, j] + P[5, j] * e_th
                         + P[6, j] * thd[b, j])  # fmt: skip
                t = t - P[7, j] * w[X + 5 * n + j]
                ff = 0.0
                for k in range(5):
                    ff = ff + P[8 + k, j] * w[X + k * n + j]
                t = t + ff
                w[X + 5 * n + j] = w[X + 5 * n + j] + dt * (u - q[b, j])
                w[2 * n + j] = u
            w[TC + j] = t
            hi = P[0, j]
            t = hi if t > hi else t
            w[3 * n + j] = -hi if t < -hi else t
    if j_sample >= 0:
        track_peaks(W[:, 5 * n : 7 * n], W[:, TC : TC + n], qd, j_sample == 0)


@kernel
def track_peaks(peaks, tau_cmd, qd, first):
    """The safety layer's running maxima ``peaks`` (B, 2n) = [max |τ_cmd| [N·m], max |q̇| [rad/s]]
    since the sample's first tick (``first``: they restart here)."""
    B, n = tau_cmd.shape
    for b in range(B):
        for j in range(2 * n):
            v = abs(tau_cmd[b, j]) if j < n else abs(qd[b, j - n])
            if first or v > peaks[b, j] or v != v:
                peaks[b, j] = v


class JointPositionController:
    """The simulated FRI JPC for a batch of B arms (docs/jpc.md), every 1 ms: inputs (B, n)
    ``q_ref`` [rad], measured ``q`` [rad], ``qd`` [rad/s] (elastic joints: the links, the motors
    by :meth:`bind_motors`); outputs the buffers (B, n) ``tau`` [N·m] (clipped to ``tau_max``),
    ``tau_cmd`` [N·m] (unclipped: the safety layer's), ``saturated``, ``q_des`` (θ_des [rad]).

    ``robot``: its ``pin_model`` (arm + tool) the internal model, its ``joint_physics`` the
    joints'; ``dynamics`` the T_i and servo gains; ``mode`` "computed_torque" (default) or "pd"
    (comparison only); ``velocity_lag_s`` [s] default half the physics substep (MuJoCo's
    qpos-vs-qvel stagger); ``batch`` B. ConfigError: unknown mode, another joint count than the
    robot's, servo gains unstable at 1 kHz.
    """

    rate_hz: int = RATE_HZ
    dt: float = DT

    def __init__(
        self,
        robot: RobotModel,
        dynamics: JointDynamics,
        mode: ControlMode | str = ControlMode.COMPUTED_TORQUE,
        velocity_lag_s: float | None = None,
        batch: int = 1,
    ):
        try:
            self.mode = ControlMode(mode)
        except ValueError:
            valid = ", ".join(m.value for m in ControlMode)
            raise ConfigError(f"unknown JPC mode {mode!r}; valid modes: {valid}") from None
        if dynamics.n_joints != robot.n_joints:
            raise ConfigError(
                f"joint dynamics for {dynamics.n_joints} joints, robot {robot.name!r} has "
                f"{robot.n_joints}"
            )
        self.robot = robot
        self.dynamics = dynamics
        h = float(robot.mj_model.opt.timestep)
        rho = servo_spectral_radius(dynamics.servo, DT, max(1, round(DT / h)))
        if not rho < 0.95:
            raise ConfigError(
                f"servo omega = {dynamics.servo.omega} rad/s, zeta = {dynamics.servo.zeta} is "
                f"not robustly stable at {RATE_HZ} Hz (spectral radius {rho:.3f} ≥ 0.95); "
                "lower omega or raise zeta"
            )
        self._h = h
        self.velocity_lag_s = h / 2.0 if velocity_lag_s is None else float(velocity_lag_s)
        self.tau_max = np.asarray(robot.tau_max, dtype=float)
        n, B = robot.n_joints, int(batch)
        self.n, self.batch = n, B
        self._pin = robot.pin_model
        self._pdata = self._pin.createData()
        phys = robot.joint_physics
        self.physics: JointPhysics | None = None if phys is None or phys.ideal else phys
        self.elastic = robot.elastic
        self._ct = self.mode is ControlMode.COMPUTED_TORQUE
        self._tau_max_b = np.tile(self.tau_max, (B, 1))  # same-shape operands: numpy's cheapest
        self._sat = np.zeros((B, n), dtype=bool)
        if self.elastic:
            self._init_elastic()
        else:
            self._init_rigid()
        self._live: list[int] = list(range(B))
        self._W[:, -1] = 1.0  # the rows' live flags (cleared in compute() for held rows)
        self._q_src = self._qd_src = None  # the inputs whose row views are _q_rows, _qd_rows
        self._views()
        self._ready = False

    @classmethod
    def stack(cls, jpcs: Sequence[JointPositionController]) -> JointPositionController:
        """One controller (B = len(jpcs)) of one-arm rigid computed-torque controllers of one law,
        their states its rows (each one's reset and step act on its row; the kernels work row by
        row, so each arm's numbers are those it has alone); else JPCError."""
        j0 = jpcs[0]
        law = [(j._LT, j.tau_max, j.velocity_lag_s) for j in jpcs if not j.elastic and j._ct]
        if (
            len(law) != len(jpcs)
            or any(j.batch != 1 or j._pin is not j0._pin or j.physics is not j0.physics
                   for j in jpcs)
            or any(not all(np.array_equal(a, b) for a, b in zip(x, law[0], strict=True))
                   for x in law)
        ):  # fmt: skip
            raise JPCError("a stack needs one-arm rigid computed-torque controllers of one law")
        out = cls(j0.robot, j0.dynamics, j0.mode, j0.velocity_lag_s, batch=len(jpcs))
        for i, j in enumerate(jpcs):
            row = out._W[i : i + 1]
            row[...] = j._W
            j._W = row
            j._views()
        return out

    def follow(self, live: list[int]) -> None:
        """Compute only the arms in ``live`` (the loop's ``Elements.live``, kept; rigid joints:
        the others are held, their torques not recomputed); elastic joints compute every arm."""
        self._live = live

    def _servo(self) -> tuple[float, float]:
        """(Kp [1/s²], Kd [1/s]) of the servo (PD mode: at :data:`PD_OMEGA`)."""
        s = self.dynamics.servo
        return (s.kp, s.kd) if self._ct else (PD_OMEGA**2, 2.0 * s.zeta * PD_OMEGA)

    def _init_rigid(self) -> None:
        n, B = self.n, self.batch
        # ξ (B, 6n+1) @ LT -> (B, 3n [+ n]); the last column holds the constant terms of working
        # with absolute angles; _map: the non-zeros per output in column order (_jpc_pre)
        self._LT = self._build_map().T.copy()
        m = self._LT.shape[1]
        nz = [np.flatnonzero(self._LT[:, r]) for r in range(m)]
        k = max(len(c) for c in nz)
        self._map = np.zeros((m, 1 + 2 * k))
        for r, c in enumerate(nz):
            self._map[r, 0], self._map[r, 1 : 1 + len(c)] = len(c), c
            self._map[r, 1 + k : 1 + k + len(c)] = self._LT[c, r]
        self._W = np.zeros((B, 13 * n + 2 + 3 * m))
        self._W[:, n : 2 * n] = 1.0  # M0 before a reset
        # τ_max, h·c (MuJoCo's implicit damping as an extra inertia), f_v, f_c, k_c
        self._P = np.zeros((5, n))
        self._P[0] = self.tau_max
        if (p := self.physics) is not None:
            c = p.viscous + p.coulomb_slope
            self._P[1:] = self._h * c, p.viscous, p.coulomb, p.coulomb_slope
        self._law = _PD if not self._ct else _CT if p is None else _CT_PHYSICS

    def _views(self) -> None:
        """Views of the work rows W, made once (and again when :meth:`stack` moves W)."""
        n, W, B = self.n, self._W, self.batch
        self._q0, self._M0, self.q_des_buffer = W[:, :n], W[:, n : 2 * n], W[:, 2 * n : 3 * n]
        # the applied (clipped) and the commanded (unclipped) torques [N·m] (B, n)
        self.tau_buffer, self.tau_cmd_buffer = W[:, 3 * n : 4 * n], W[:, 4 * n : 5 * n]
        self._tau_rows = list(self.tau_cmd_buffer)
        # the running maxima of compute() with j_sample (B, 2n): max |τ_cmd| [N·m], max |q̇| [rad/s]
        # over the sample's ticks so far
        self.peaks_buffer, self._live_flag = W[:, 5 * n : 7 * n], W[:, -1]
        if self.elastic:
            self._uh = W[:, 7 * n : 12 * n].reshape(B, 5, n).transpose(1, 0, 2)
            self._xi_int = W[:, 12 * n : 13 * n]
            self._u_rows = list(self._uh[0])
            return
        m, X = self._LT.shape[1], 7 * n
        xi, out = W[:, X : X + 6 * n + 1], W[:, X + 6 * n + 1 + m : X + 6 * n + 1 + 2 * m]
        self._xi, self._out, self._offs = xi, out, W[:, X + 6 * n + 1 + 2 * m : -1]
        self._xi_yw, self._xi_u = xi[:, : 2 * n], xi[:, 2 * n : 3 * n]
        self._acc_rows = list(out[:, 2 * n : 3 * n])

    def _build_map(self) -> np.ndarray:
        """The linear map ξ → [y_{k+1}, w_{k+1}, a_lin (, v̄ with joint friction)] (docs/jpc.md)."""
        n = self.n
        fric = self.physics is not None
        L = np.zeros(((4 if fric else 3) * n, 6 * n + 1))
        kp, kd = self._servo()
        c = self.velocity_lag_s
        # z = [y, w, u_k, s] = to_z @ [y, w, u_k, u_{k−1}], s = (u_k − u_{k−1})/dt the slope
        to_z = np.array(
            [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1 / DT, -1 / DT]], dtype=float
        )
        for i, tf in enumerate(self.dynamics.tfs):
            b1, b0, a1, a0 = tf.b1, tf.b0, tf.a1, tf.a0
            # ẏ = w + b1 u, ẇ = −a0 y − a1 w + (b0 − a1 b1) u, u̇ = s, ṡ = 0: exact over dt
            Aug = np.array([[0, 1, b1, 0], [-a0, -a1, b0 - a1 * b1, 0], [0, 0, 0, 1], [0, 0, 0, 0]])
            E = scipy.linalg.expm(Aug * DT)
            x_next = E[:2, :] @ to_z  # rows y_{k+1}, w_{k+1}

            def v_tgt(z: np.ndarray, b1=b1, b0=b0, a1=a1, a0=a0) -> np.ndarray:
                # θ̇ = w + b1 u, θ̈ = −a0 y − a1 θ̇ + b0 u + b1 s, v_tgt = θ̇ − c θ̈ (rows of z).
                thd = z[1] + b1 * z[2]
                thdd = -a0 * z[0] - a1 * thd + b0 * z[2] + b1 * z[3]
                return thd - c * thdd

            v0, v1 = v_tgt(to_z), v_tgt(E @ to_z)  # at the tick's start and end
            cols = [i, n + i, 2 * n + i, 3 * n + i]
            L[i, cols] = x_next[0]
            L[n + i, cols] = x_next[1]
            a_lin = (v1 - v0) / DT + kd * v0 if self._ct else kd * v0
            a_lin[0] += kp  # Kp·y
            L[2 * n + i, cols] = a_lin
            L[2 * n + i, 4 * n + i] = -kp  # −Kp·q
            L[2 * n + i, 5 * n + i] = -kd  # −Kd·qd
            if fric:  # v̄ = (y_{k+1} − y_k)/dt
                L[3 * n + i, cols] = (x_next[0] - [1.0, 0.0, 0.0, 0.0]) / DT
        return L

    def _init_elastic(self) -> None:
        p, gains = self.physics, self.robot.joint_control
        assert p is not None
        if gains is None:
            raise ConfigError(
                f"robot {self.robot.name!r} has elastic joints but no [joint_control] gains"
            )
        if not self._ct:
            raise ConfigError("elastic joints have one joint controller (mode computed_torque)")
        self._K = np.array(p.stiffness)
        G = gains.matrix  # (9, n): k_q, k_qd, k_th, k_thd, k_i, f1..f4
        # τ_max, K, the motors' offset, k_q, k_qd, k_th, k_thd, k_i, τ_ff = Σ_j c_j u_{k−j}
        self._P = np.vstack([self.tau_max, self._K, self.robot.motor_offset, G[:5],
                             feedforward_taps(G)])  # fmt: skip
        self._map = np.zeros((0, 3))  # no linear map: _jpc_pre's elastic branch
        self._W = np.zeros((self.batch, 13 * self.n + 1))
        self._th = self._thd = None
        self._law = _ELASTIC

    def bind_motors(self, theta: np.ndarray, theta_d: np.ndarray) -> None:
        """Elastic joints: the views (B, n) of the motor encoders' angle [rad] (link-referred,
        with the robot's ``motor_offset``) and rate [rad/s], read beside the links q, q̇."""
        self._th, self._thd = theta, theta_d

    def reset(self, q0: np.ndarray) -> None:
        """Start at rest at ``q0`` [rad] ((n,) or (B, n)), each arm's operating point;
        KinematicsError: a wrong shape, non-finite or outside the joint limits."""
        n, B = self.n, self.batch
        q0 = np.broadcast_to(np.asarray(q0, dtype=float), (B, n))
        for row in q0:
            self.robot.check_configuration(row)
        self._q0[:] = q0
        self.q_des_buffer[:] = q0
        self._ready = True
        if self.elastic:  # at rest at q0: no integral, the reference's history at q0
            self._uh[:] = q0
            self._xi_int[:] = 0.0
            return
        # At rest with u = q0: y = w = 0. The map works on absolute u, q: each arm's constant
        # terms −L·offsets (its own row's product: the numbers it has alone).
        self._xi[:] = 0.0
        self._xi[:, 2 * n : 3 * n] = q0
        offs = np.zeros((1, 6 * n + 1))
        for i in range(B):
            offs[0, 2 * n : 5 * n] = np.tile(q0[i], 3)
            self._offs[i : i + 1] = -(offs @ self._LT)
            self._M0[i] = np.diag(pin.crba(self._pin, self._pdata, q0[i]))

    def linear_map(self) -> np.ndarray:
        """Rigid joints: the exact map over one tick in deviations, [y, w, u_k, u_{k−1}, q, qd] →
        [y_{k+1}, w_{k+1}, a_lin] (3n, 6n), τ = M(q)·a_lin + h(q, q̇) (computed-torque mode, ideal
        joints; every robot: :meth:`small_signal`)."""
        if self.elastic:
            raise JPCError("with elastic joints the JPC's linear law is small_signal()")
        return self._build_map()[: 3 * self.n, : 6 * self.n].copy()

    def small_signal(self, q0: np.ndarray | None = None) -> JPCSmallSignal:
        """The exact linear law at ``q0`` (default ``q_nom``), torque as torque: rigid joints
        M(q0) a_lin, the gravity at the measured q (G0 q) and the friction feed-forward; elastic
        joints their servo's motor torque, linearised."""
        n = self.n
        q0 = np.asarray(self.robot.q_nom if q0 is None else q0, dtype=float)
        Id, Zn = np.eye(n), np.zeros((n, n))
        G0 = np.asarray(pin.computeGeneralizedGravityDerivatives(self._pin, self._pdata, q0))
        G0 = 0.5 * (G0 + G0.T)
        if self.elastic:
            return elastic_small_signal(self.robot.joint_control.matrix, self._K, G0)
        L = self._build_map()
        M = pin.crba(self._pin, self._pdata, q0)
        M0 = np.triu(M) + np.triu(M, 1).T
        ct = self._ct
        comp = ct and self.physics is not None  # the joints' armature and friction compensated
        Ma = M0 if ct else np.diag(np.diag(M0))
        tau = Ma @ L[2 * n : 3 * n, : 6 * n]
        _, hc, fv, _, kc = self._P
        if comp:
            tau = tau + hc[:, None] * L[2 * n : 3 * n, : 6 * n]
            tau = tau + (fv + kc)[:, None] * L[3 * n :, : 6 * n]
        tau[:, 4 * n : 5 * n] += G0
        Lk = np.vstack([L[: 2 * n, : 6 * n], tau])
        # Continuous: prefilter states (y, w); a = θ̈_des + Kd (θ̇_des − q̇) + Kp (y − q).
        b1, b0, a1, a0 = np.array([(t.b1, t.b0, t.a1, t.a0) for t in self.dynamics.tfs]).T
        kp, kd = self._servo()
        A = np.block([[Zn, Id], [-np.diag(a0), -np.diag(a1)]])
        Bu = np.vstack([np.diag(b1), np.diag(b0 - a1 * b1)])
        thd_z, thd_u = np.hstack([Zn, Id]), np.diag(b1)
        thdd_z = np.hstack([-np.diag(a0), Zn]) - a1[:, None] * thd_z
        thdd_u, thdd_s = np.diag(b0) - a1[:, None] * thd_u, np.diag(b1)
        a_z = kd * thd_z + kp * np.hstack([Id, Zn]) + (thdd_z if ct else 0.0)
        a_u = kd * thd_u + (thdd_u if ct else 0.0)
        a_s = thdd_s if ct else np.zeros((n, n))
        Cz, Du, Ds = Ma @ a_z, Ma @ a_u, Ma @ a_s
        if comp:
            Cz, Du = Cz + (fv + kc)[:, None] * thd_z, Du + (fv + kc)[:, None] * thd_u
        return JPCSmallSignal(
            L=Lk, A=A, Bu=Bu, Bs=np.zeros((2 * n, n)), Cz=Cz, Du=Du, Ds=Ds, Dq=-kp * Ma + G0,
            Dqd=-kd * Ma, drives="links",
        )  # fmt: skip

    @property
    def q0(self) -> np.ndarray:
        """Operating point of each arm's prefilter [rad] (B, n) (set by :meth:`reset`)."""
        return self._q0.copy()

    def compute(self, q_ref: np.ndarray, q: np.ndarray, qd: np.ndarray, j_sample: int = -1) -> None:
        """One 1 ms update of every arm, unchecked, inputs (B, n), results in the buffers (the
        next call overwrites them); ``j_sample`` ≥ 0, the tick in its sample: also the running
        maxima :attr:`peaks_buffer` (restarted at 0)."""
        if q is not self._q_src or qd is not self._qd_src:  # row views once per input array
            self._q_src, self._qd_src, self._q_rows, self._qd_rows = q, qd, list(q), list(qd)
        W, pm, pd, tau = self._W, self._pin, self._pdata, self._tau_rows
        if self.elastic:
            if self._th is None:
                raise JPCError("elastic joints: bind_motors() the motor encoders' views first")
            _jpc_pre(W, self._map, q_ref, q, qd)
            for i, u in enumerate(self._u_rows):
                tau[i][...] = pin.computeGeneralizedGravity(pm, pd, u)
            _jpc_post(W, self._P, q, qd, self._th, self._thd, _ELASTIC, j_sample, DT)
            return
        live = self._live
        held = len(live) != self.batch
        if held:  # the flags cleared for this call only (a stacked arm's own compute sees 1)
            self._live_flag[:] = 0.0
            self._live_flag[live] = 1.0
        _jpc_pre(W, self._map, q_ref, q, qd)
        q_rows = self._q_rows
        if self._ct:
            rnea, qd_rows, acc = pin.rnea, self._qd_rows, self._acc_rows
            for i in live:
                tau[i][...] = rnea(pm, pd, q_rows[i], qd_rows[i], acc[i])
        else:
            for i in live:
                tau[i][...] = pin.computeGeneralizedGravity(pm, pd, q_rows[i])
        _jpc_post(W, self._P, q, qd, q, qd, self._law, j_sample, DT)
        if held:
            self._live_flag[:] = 1.0

    @property
    def saturated_buffer(self) -> np.ndarray:
        """Where the last update's commanded torque exceeded its limit (B, n), derived when read."""
        np.greater(np.abs(self.tau_cmd_buffer), self._tau_max_b, self._sat)
        return self._sat

    def step(self, q_ref: np.ndarray, q: np.ndarray, qd: np.ndarray) -> JPCOutput:
        """One checked update of a single arm (B = 1), inputs (n,), fresh arrays out; JPCError:
        not reset, a batch, an input of the wrong shape or non-finite."""
        if not self._ready:
            raise JPCError("call reset(q0) before step()")
        if self.batch != 1:
            raise JPCError(f"step() drives one arm; this controller has a batch of {self.batch}")
        for name, v in (("q_ref", q_ref), ("q", q), ("qd", qd)):
            a = np.asarray(v, dtype=float)
            if a.shape != (self.n,) or not np.all(np.isfinite(a)):
                raise JPCError(f"{name} must be {self.n} finite numbers, got {v!r}")
        self.compute(q_ref[None], q[None], qd[None])
        return JPCOutput(
            self.tau_buffer[0].copy(), self.saturated_buffer[0].copy(), self.q_des_buffer[0].copy()
        )
