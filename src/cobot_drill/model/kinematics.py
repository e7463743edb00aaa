"""Forward kinematics, Jacobians ``J_site_world`` (6x7, linear rows first, base-aligned axes at
the site), inverse kinematics and the paper's k_i, on Pinocchio's model of the MJCF [m, rad]."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin

from cobot_drill import constants as C
from cobot_drill.errors import KinematicsError, ModelError
from cobot_drill.model.robot import RobotModel
from cobot_drill.run.kernels import kernel


@dataclasses.dataclass(frozen=True)
class IKOptions:
    """Settings of the damped least-squares IK."""

    tol_pos: float = 1e-9  # [m]
    tol_rot: float = 1e-9  # [rad]
    max_iter: int = 100  # Newton iterations before the target is declared unreachable
    damping: float = 1e-6  # Levenberg-Marquardt λ [m] (regularises near singularities)


class Kinematics:
    """FK/Jacobian/IK workspace on a :class:`RobotModel` (owns a ``pin.Data``: not thread-safe)."""

    def __init__(self, robot: RobotModel):
        self.robot = robot
        self.model = robot.pin_model
        self.data = self.model.createData()
        self._frames: dict[str, int] = {}
        self._placements: dict[int, tuple] = {}

    def frame_id(self, site: str) -> int:
        """Pinocchio frame id of a site, or ModelError listing the valid sites."""
        fid = self._frames.get(site)
        if fid is None:
            if not self.model.existFrame(site):
                valid = [f.name for f in self.model.frames if f.type == pin.FrameType.OP_FRAME]
                raise ModelError(f"unknown site {site!r}; valid sites: {', '.join(valid)}")
            fid = self.model.getFrameId(site, pin.FrameType.OP_FRAME)
            self._frames[site] = fid
        return fid

    def fk(self, q: np.ndarray, site: str = C.SITE_TCP) -> tuple[np.ndarray, np.ndarray]:
        """``(p_world_site [m], R_world_site)`` at ``q`` (KinematicsError outside the limits)."""
        q = self.robot.check_configuration(q)
        fid = self.frame_id(site)
        pin.framesForwardKinematics(self.model, self.data, q)
        oMf = self.data.oMf[fid]
        return oMf.translation.copy(), oMf.rotation.copy()

    def jacobian(self, q: np.ndarray, site: str = C.SITE_TCP) -> np.ndarray:
        """Geometric Jacobian ``J_site_world`` (6x7, linear rows first, base-aligned axes)."""
        q = self.robot.check_configuration(q)
        fid = self.frame_id(site)
        return pin.computeFrameJacobian(
            self.model, self.data, q, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        ).copy()

    def jacobian_coefficients(
        self, q: np.ndarray | None = None, site: str | None = None, axis: int | None = None
    ) -> np.ndarray:
        """The paper's k_i = J[axis, i] J^+[i, axis] of G = Σ k_i T_i (Σ = 1: J J^+ = I); None:
        the robot's nominal q, reference site and drilling axis."""
        q = self.robot.q_nom if q is None else q
        site = self.robot.ref_site if site is None else site
        axis = self.robot.drilling_axis if axis is None else axis
        J = self.jacobian(q, site)
        Jp = np.linalg.pinv(J)
        return J[axis, :] * Jp[:, axis]

    def moving_joints(
        self, q: np.ndarray, site: str, axis: int = 0, tol: float = 1e-3
    ) -> tuple[int, ...]:
        """Joints (1-based) with |k_i| > ``tol``: those moving along ``axis`` (iiwa: 2, 4, 6)."""
        k = self.jacobian_coefficients(q, site, axis)
        return tuple(int(i) + 1 for i in np.flatnonzero(np.abs(k) > tol))

    def ik(
        self,
        p_target: np.ndarray,
        R_target: np.ndarray,
        q_init: np.ndarray,
        site: str = C.SITE_TCP,
        options: IKOptions = IKOptions(),
    ) -> np.ndarray:
        """Joint angles placing ``site`` at ``(p_target, R_target)`` by clipped damped least-squares
        steps from ``q_init``; KinematicsError with the remaining error if not reached."""
        q = self.robot.check_configuration(q_init).copy()
        p_target = np.asarray(p_target, dtype=float)
        R_target = np.asarray(R_target, dtype=float)
        _check_target_shape(p_target, R_target)
        if not (np.all(np.isfinite(p_target)) and np.all(np.isfinite(R_target))):
            raise KinematicsError(f"IK target is not finite: {p_target}")
        fid = self.frame_id(site)
        tol_p2, tol_r2 = options.tol_pos**2, options.tol_rot**2
        err = np.empty(6)
        for _ in range(options.max_iter):
            q_next, _ = self._step(q, p_target, R_target, fid, options.damping, err)
            if err[:3] @ err[:3] <= tol_p2 and err[3:] @ err[3:] <= tol_r2:
                return q
            q = q_next
        raise KinematicsError(
            f"IK target {np.array2string(p_target, precision=4)} m for site {site!r} is "
            f"unreachable within the joint limits: position error {np.linalg.norm(err[:3]):.3e} m, "
            f"orientation error {np.linalg.norm(err[3:]):.3e} rad "
            f"after {options.max_iter} iterations"
        )

    def ik_step(
        self,
        p_target: np.ndarray,
        R_target: np.ndarray,
        q: np.ndarray,
        site: str = C.SITE_TCP,
        damping: float = 1e-6,
    ) -> tuple[np.ndarray, float]:
        """``(q_new, e)``: one clipped damped least-squares step from ``q``; |pose error| at q."""
        _check_target_shape(p_target, R_target)
        return self._step(q, p_target, R_target, self.frame_id(site), damping, np.empty(6))

    def _step(
        self,
        q: np.ndarray,
        p_target: np.ndarray,
        R_target: np.ndarray,
        fid: int,
        damping: float,
        err: np.ndarray,
    ) -> tuple[np.ndarray, float]:
        """:func:`_dls_step` from ``q``: the next q and |error| (the 6-D error at q in ``err``)."""
        J = pin.computeFrameJacobian(
            self.model, self.data, q, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        placement = self._placements.get(fid)
        if placement is None:  # views into data.oMf[fid], which every Jacobian call updates
            M = self.data.oMf[fid]
            placement = self._placements[fid] = (M, M.translation, M.rotation)
        _, p, R = placement
        q_new, lo, hi = np.empty(q.shape[0]), self.robot.q_lower, self.robot.q_upper
        e = _dls_step(J, p_target, R_target, p, R, q, lo, hi, damping * damping, q_new, err)
        if e < 0.0:
            raise KinematicsError("IK: J J^T + damping is not positive definite")
        return q_new, e


def _check_target_shape(p_target: np.ndarray, R_target: np.ndarray) -> None:
    """KinematicsError unless a 3-vector and a 3x3 matrix (the kernel checks no bounds)."""
    if p_target.shape != (3,) or R_target.shape != (3, 3):
        raise KinematicsError("IK target needs a 3-vector position and a 3x3 rotation")


@kernel
def _dls_step(J, p_target, R_target, p, R, q, q_lower, q_upper, lam2, q_new, err) -> float:
    """One damped least-squares IK step: ``err`` = (p_t − p, log3(R_t Rᵀ)) [m, rad] at q, then
    ``q_new`` = q + Jᵀ (J Jᵀ + λ² I)⁻¹ err clipped to the limits [rad]; returns |err|, or -1 if
    J Jᵀ + λ² I is not positive definite (a Cholesky factorisation)."""
    for i in range(3):
        err[i] = p_target[i] - p[i]
    E = np.empty((3, 3))  # R_t Rᵀ
    for i in range(3):
        for j in range(3):
            E[i, j] = R_target[i, 0] * R[j, 0] + R_target[i, 1] * R[j, 1] + R_target[i, 2] * R[j, 2]
    w0, w1, w2 = (E[2, 1] - E[1, 2]) / 2.0, (E[0, 2] - E[2, 0]) / 2.0, (E[1, 0] - E[0, 1]) / 2.0
    c = (E[0, 0] + E[1, 1] + E[2, 2] - 1.0) / 2.0  # cos θ
    sin_t = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    theta = math.atan2(sin_t, c)
    if c > -0.99:  # θ below 172 deg: θ/sin θ times the antisymmetric part
        f = theta / sin_t if sin_t > 1e-12 else 1.0 + sin_t * sin_t / 6.0
        err[3], err[4], err[5] = f * w0, f * w1, f * w2
    else:  # near π, the axis from E_ii = c + (1 - c) a_i² and E_ij + E_ji = 2 (1 - c) a_i a_j
        i = 0
        for k in (1, 2):
            if E[k, k] > E[i, i]:
                i = k
        a = np.empty(3)
        a[i] = math.sqrt(max(E[i, i] - c, 0.0) / (1.0 - c))
        if (w0, w1, w2)[i] < 0.0:
            a[i] = -a[i]
        for k in range(3):
            if k != i:
                a[k] = (E[i, k] + E[k, i]) / (2.0 * (1.0 - c) * a[i])
        err[3], err[4], err[5] = theta * a[0], theta * a[1], theta * a[2]
    n = J.shape[1]
    L = np.zeros((6, 6))  # Cholesky factor of J Jᵀ + λ² I
    for i in range(6):
        for j in range(i + 1):
            s = lam2 if i == j else 0.0
            for k in range(n):
                s += J[i, k] * J[j, k]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            if i == j:
                if s <= 0.0:
                    return -1.0
                L[i, i] = math.sqrt(s)
            else:
                L[i, j] = s / L[j, j]
    y = np.empty(6)
    for i in range(6):  # L z = err, then Lᵀ y = z
        s = err[i]
        for k in range(i):
            s -= L[i, k] * y[k]
        y[i] = s / L[i, i]
    for i in range(5, -1, -1):
        s = y[i]
        for k in range(i + 1, 6):
            s -= L[k, i] * y[k]
        y[i] = s / L[i, i]
    for k in range(n):
        s = q[k]
        for i in range(6):
            s += J[i, k] * y[i]
        q_new[k] = min(max(s, q_lower[k]), q_upper[k])
    e2 = 0.0
    for i in range(6):
        e2 += err[i] * err[i]
    return math.sqrt(e2)
