"""The stage's slide before a trial's log starts, re-run from the model for the recording: M ÿ =
kp (y_to − y) − (b + kv) ẏ, y(0) = y_from, ẏ(0) = 0, solved exactly per sample [m, s]."""

from __future__ import annotations

import copy

import mujoco
import numpy as np
import scipy.linalg

from cobot_drill import constants as C


def stage_slide(
    model: mujoco.MjModel, y_from: float, y_to: float, duration_s: float, rate_hz: float
) -> np.ndarray:
    """Stage positions [m] at ``k / rate_hz`` for ``k = 0 .. round(duration_s·rate_hz) − 1``."""
    if not (duration_s > 0 and rate_hz > 0):
        raise ValueError(f"duration_s and rate_hz must be > 0, got {duration_s}, {rate_hz}")
    act = model.actuator(C.ACTUATOR_STAGE).id
    dof = int(model.jnt_dofadr[model.joint(C.JOINT_STAGE).id])
    kp = float(model.actuator_gainprm[act, 0])
    kv = -float(model.actuator_biasprm[act, 2])
    b = float(model.dof_damping[dof]) + kv
    m = copy.deepcopy(model)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)
    M = float(full[dof, dof])
    # state (y, ẏ, u): ẋ = A x with u constant
    A = np.array([[0.0, 1.0, 0.0], [-kp / M, -b / M, kp / M], [0.0, 0.0, 0.0]])
    Phi = scipy.linalg.expm(A / rate_hz)
    n = round(duration_s * rate_hz)
    out = np.empty(n)
    x = np.array([y_from, 0.0, y_to])
    for k in range(n):
        out[k] = x[0]
        x = Phi @ x
    return out
