"""B independent scenes stepped together, one 1 ms tick a :meth:`mujoco.rollout.Rollout.rollout`
call (the ports of :class:`cobot_drill.world.sim.ArmPhysics`); the warm start reset every tick, an
element's trajectory does not depend on its batch."""

from __future__ import annotations

import operator

import mujoco
import numpy as np
from mujoco import rollout

from cobot_drill.control.jpc import DT
from cobot_drill.errors import InputError
from cobot_drill.model.robot import RobotModel


class BatchPhysicsError(InputError):
    """Models of a batch that do not share a layout, or a bad initial state."""


class BatchPhysics:
    """B scenes of one layout (nq, nv, nu, nbody, sensors) in 1 ms ticks: ``models`` one per
    element (variants of ``robot``'s scene), ``data0`` their initial states (or one for all),
    ``nthread`` the rollout ``pool``'s threads (0 or 1: the calling thread)."""

    def __init__(
        self,
        robot: RobotModel,
        models: list[mujoco.MjModel],
        data0: list[mujoco.MjData],
        pool: rollout.Rollout,
        nthread: int = 0,
    ):
        if not models:
            raise BatchPhysicsError("a batch needs at least one model")
        m0, layout = models[0], operator.attrgetter("nq", "nv", "nu", "nbody", "nsensordata")
        if any(layout(m) != layout(m0) for m in models):
            raise BatchPhysicsError("the models of a batch must share their layout")
        self.robot = robot
        self.models = list(models)
        self.model = m0  # the layout
        self.batch = B = len(models)
        self.substeps = round(DT / m0.opt.timestep)
        self._pool = pool
        nd = max(1, nthread)
        self._datas = [mujoco.MjData(m0) for _ in range(nd)]
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        ns = mujoco.mj_stateSize(m0, spec)
        self.state = np.zeros((B, ns))
        self._ctrl_spec = mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_XFRC_APPLIED
        self._ctrl = np.zeros((B, 1, mujoco.mj_stateSize(m0, self._ctrl_spec)))
        self.sensordata = np.zeros((B, m0.nsensordata))
        d0s = data0 if len(data0) == B else [data0[0]] * B
        for i, (m, d) in enumerate(zip(self.models, d0s, strict=True)):
            mujoco.mj_getState(m, d, self.state[i], spec)
            self._ctrl[i, 0, : m0.nu] = d.ctrl
            mujoco.mj_forward(m, d)  # the sensors of the initial state (its state unchanged)
            self.sensordata[i] = d.sensordata
        self._out_state = np.zeros((B, self.substeps, ns))
        self._out_sens = np.zeros((B, self.substeps, m0.nsensordata))
        self._warm = np.zeros((B, m0.nv))
        qa, da, aa = int(robot.qpos_adr[0]), int(robot.dof_adr[0]), int(robot.actuator_ids[0])
        n = robot.n_joints
        q_off, v_off = 1 + qa, 1 + m0.nq + da  # time is the first state element
        self.q_meas = self.state[:, q_off : q_off + n]
        self.qd_meas = self.state[:, v_off : v_off + n]
        if robot.elastic:  # the motor encoders of elastic joints (B, n)
            ra, rda = int(robot.rotor_qpos_adr[0]), int(robot.rotor_dof_adr[0])
            self.qm_meas = self.state[:, 1 + ra : 1 + ra + n]
            self.qmd_meas = self.state[:, 1 + m0.nq + rda : 1 + m0.nq + rda + n]
        self.qpos = self.state[:, 1 : 1 + m0.nq]
        self.qvel = self.state[:, 1 + m0.nq : 1 + m0.nq + m0.nv]
        self._tau = self._ctrl[:, 0, aa : aa + n]
        self.xfrc = self._ctrl[:, 0, m0.nu :].reshape(B, m0.nbody, 6)
        if not np.shares_memory(self.xfrc, self._ctrl):
            raise BatchPhysicsError("xfrc view of the control array could not be formed")
        self.time = 0.0
        #: The state's clock at the start (the simulations' own time) [s] (B,).
        self.state_time0 = self.state[:, 0].copy()
        #: Elements MuJoCo has reset since the start (a warning: the simulation went bad) (B,).
        self.reset = np.zeros(B, dtype=bool)

    def apply_torques(self, tau: np.ndarray) -> None:
        """Hold joint torques ``tau`` (B, n) [N·m] and the current :attr:`xfrc` over one 1 ms
        tick; afterwards :attr:`q_meas`, :attr:`qd_meas`, :attr:`sensordata` are those of the
        tick's end (sensors: of the last substep's start, as in MuJoCo's ``mj_step``)."""
        self._tau[:] = tau
        self._pool.rollout(
            self.models, self._datas, self.state, np.repeat(self._ctrl, self.substeps, axis=1),
            control_spec=self._ctrl_spec, skip_checks=True, nstep=self.substeps,
            initial_warmstart=self._warm, state=self._out_state, sensordata=self._out_sens,
        )  # fmt: skip
        self.state[:] = self._out_state[:, -1]
        self.sensordata[:] = self._out_sens[:, -1]
        self.time += DT
        # MuJoCo resets a simulation whose state went bad (its warnings: bad qpos, qvel, qacc),
        # time included: an element whose clock is not the batch's was reset and is garbage.
        self.reset |= np.abs(self.state[:, 0] - self.state_time0 - self.time) > 0.5 * DT
