"""Forward kinematics, Jacobians ``J_site_world`` (6x7, linear rows first, base-aligned axes at
the site), inverse kinematics and the paper's k_i, on Pinocchio's model of the MJCF [m, rad]."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from cobot_drill import constants as C
from cobot_drill.errors import KinematicsError, ModelError
from cobot_drill.model.robot import RobotModel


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
        self._reg: dict[float, np.ndarray] = {}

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

    def _update(self, q: np.ndarray) -> None:
        pin.framesForwardKinematics(self.model, self.data, q)

    def fk(self, q: np.ndarray, site: str = C.SITE_TCP) -> tuple[np.ndarray, np.ndarray]:
        """``(p_world_site [m], R_world_site)`` at ``q`` (KinematicsError outside the limits)."""
        q = self.robot.check_configuration(q)
        fid = self.frame_id(site)
        self._update(q)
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
        """The paper's k_i = J[axis, i] J^+[i, axis] of G = Σ k_i T_i, one per joint (they sum to 1:
        J J^+ = I); defaults: the robot's nominal q, reference site and drilling axis."""
        q = self.robot.q_nom if q is None else q
        site = self.robot.ref_site if site is None else site
        axis = self.robot.drilling_axis if axis is None else axis
        J = self.jacobian(q, site)
        Jp = np.linalg.pinv(J)
        return J[axis, :] * Jp[:, axis]

    def moving_joints(
        self, q: np.ndarray, site: str, axis: int = 0, tol: float = 1e-3
    ) -> tuple[int, ...]:
        """Joint numbers (1-based) whose k_i exceeds ``tol`` in magnitude: the joints that move
        for motion along ``axis`` and so need identifying (paper: 2, 4, 6 for the iiwa)."""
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
        """Joint angles placing ``site`` at ``(p_target, R_target)``: damped least-squares Newton
        steps from ``q_init``, each clipped to the joint limits (minimum-norm: the redundant arm
        stays near ``q_init``). KinematicsError with the remaining error if not reached."""
        q = self.robot.check_configuration(q_init).copy()
        p_target = np.asarray(p_target, dtype=float)
        R_target = np.asarray(R_target, dtype=float)
        if p_target.shape != (3,) or R_target.shape != (3, 3):
            raise KinematicsError("IK target needs a 3-vector position and a 3x3 rotation")
        if not (np.all(np.isfinite(p_target)) and np.all(np.isfinite(R_target))):
            raise KinematicsError(f"IK target is not finite: {p_target}")
        fid = self.frame_id(site)
        tol_p2, tol_r2 = options.tol_pos**2, options.tol_rot**2
        for _ in range(options.max_iter):
            J, err = self._pose_error(q, p_target, R_target, fid)
            if err[:3] @ err[:3] <= tol_p2 and err[3:] @ err[3:] <= tol_r2:
                return q
            q = self._dls_update(q, J, err, options.damping)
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
        """``(q_new, e)``: one clipped damped least-squares step from ``q`` (a real-time loop's next
        cycle removes the residual) and the 6-D pose error's norm ``e`` at ``q``, before it."""
        J, err = self._pose_error(q, p_target, R_target, self.frame_id(site))
        return self._dls_update(q, J, err, damping), math.sqrt(err @ err)

    def _pose_error(
        self, q: np.ndarray, p_target: np.ndarray, R_target: np.ndarray, fid: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """The frame's Jacobian at ``q`` and its 6-D pose error to the target (one Pinocchio call
        does the forward kinematics, the placement and the Jacobian)."""
        J = pin.computeFrameJacobian(
            self.model, self.data, q, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        M = self.data.oMf[fid]
        err = np.empty(6)
        err[:3] = p_target - M.translation
        err[3:] = pin.log3(R_target @ M.rotation.T)
        return J, err

    def _dls_update(self, q: np.ndarray, J: np.ndarray, err: np.ndarray, damping: float):
        """q + J^T (J J^T + λ² I)^-1 err, clipped to the joint limits."""
        reg = self._reg.get(damping)
        if reg is None:
            reg = self._reg[damping] = damping**2 * np.eye(6)
        # J J^T + λ² I is symmetric positive definite: LAPACK's Cholesky solve (dposv) directly,
        # 6x cheaper than numpy.linalg.solve's wrapper in this 500 Hz path.
        _, y, info = lapack.dposv(J @ J.T + reg, err)
        if info != 0:
            raise KinematicsError(f"IK: J J^T + damping is not positive definite (info {info})")
        # minimum(maximum(.)) is np.clip's result, without its wrapper's overhead (500 Hz path)
        return np.minimum(np.maximum(q + J.T @ y, self.robot.q_lower), self.robot.q_upper)
