"""The simulated arm: MuJoCo physics of the scene in 1 ms ticks, the stage held by its actuator.
:class:`ArmPhysics`: the ports a loop's Physics block needs, implemented by :class:`ArmSimulator`
(B = 1) and :class:`~cobot_drill.world.batch.BatchPhysics` (docs/episodes.md)."""

from __future__ import annotations

import dataclasses
from typing import Protocol

import mujoco
import numpy as np

from cobot_drill import constants as C
from cobot_drill.control.jpc import DT, JointPositionController, JPCOutput
from cobot_drill.errors import InputError
from cobot_drill.model.robot import RobotModel, name_id

_mj_step, _mj_kinematics = mujoco.mj_step, mujoco.mj_kinematics  # the 1 kHz path's calls


class ArmPhysics(Protocol):
    """The physics of B arms of one layout, stepped in 1 ms ticks.

    Ports: the state ``q_meas``, ``qd_meas`` (B, n) [rad, rad/s], ``sensordata``
    (B, nsensordata), ``qpos`` (B, nq); the input ``xfrc`` (B, nbody, 6) [N, N*m] (applied body
    wrenches, world frame, at the centre of mass) and the torques of :meth:`apply_torques`.
    """

    robot: RobotModel
    model: mujoco.MjModel  # the layout (sensors, bodies)
    batch: int
    q_meas: np.ndarray
    qd_meas: np.ndarray
    sensordata: np.ndarray
    qpos: np.ndarray
    xfrc: np.ndarray

    def apply_torques(self, tau: np.ndarray) -> None:
        """Hold ``tau`` (B, n) [N*m] and ``xfrc`` over one tick."""
        ...


class SimError(InputError):
    """Bad input to the simulator (reference shape, substeps, not reset)."""


@dataclasses.dataclass(frozen=True, eq=False)
class SimLog:
    """Record of :meth:`ArmSimulator.run`, a row per tick: times ``t`` [s] from the reset,
    ``q_ref`` [rad], ``q`` measured at the tick's start [rad], ``saturated`` torques (bools)."""

    t: np.ndarray
    q_ref: np.ndarray
    q: np.ndarray
    saturated: np.ndarray


class ArmSimulator:
    """The robot's scene (``mj_model``) and its JPC in 1 ms ticks (owns its ``MjData``; not
    thread-safe). ``poses``: the bodies' and sites' poses of the state reached after each tick
    (``mj_kinematics``; False where only the state and sensors are read). SimError: a timestep
    that does not divide the 1 ms control period, non-contiguous arm addresses."""

    def __init__(self, robot: RobotModel, jpc: JointPositionController, poses: bool = True):
        self.robot = robot
        self.poses = bool(poses)
        self.jpc = jpc
        self.model = robot.mj_model
        self.data = mujoco.MjData(self.model)
        h = float(self.model.opt.timestep)
        self.substeps = round(DT / h)
        if self.substeps < 1 or abs(self.substeps * h - DT) > 1e-12:
            raise SimError(f"model timestep {h} s does not divide the control period {DT} s")
        qa, da, aa = robot.qpos_adr, robot.dof_adr, robot.actuator_ids
        n = robot.n_joints
        if not all(np.array_equal(a, np.arange(a[0], a[0] + n)) for a in (qa, da, np.asarray(aa))):
            raise SimError("the arm's qpos/dof/actuator addresses must be contiguous")
        self._ctrl_row = self.data.ctrl[None, aa[0] : aa[0] + n]  # takes (1, n) and (n,) torques
        self.batch = 1
        #: Port views (1, ...) of the MjData: measured joints, sensors, applied body wrenches.
        self.q_meas = self.data.qpos[None, qa[0] : qa[0] + n]
        self.qd_meas = self.data.qvel[None, da[0] : da[0] + n]
        self._q, self._qd = self.q_meas[0], self.qd_meas[0]  # the same, (n,)
        if robot.elastic:  # the motor encoders beside the links (through the torque sensors)
            ra, rda = int(robot.rotor_qpos_adr[0]), int(robot.rotor_dof_adr[0])
            jpc.bind_motors(self.data.qpos[None, ra : ra + n], self.data.qvel[None, rda : rda + n])
        self.sensordata = self.data.sensordata[None]
        self.xfrc = self.data.xfrc_applied[None]
        self.qpos = self.data.qpos[None]
        stage = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, C.JOINT_STAGE)
        self._stage = None  # the drilling scene's stage (qpos address, actuator); a bare arm: none
        if stage >= 0:
            act = name_id(self.model, mujoco.mjtObj.mjOBJ_ACTUATOR, C.ACTUATOR_STAGE, "actuator")
            self._stage = (self.model.jnt_qposadr[stage], act)
        self._sites: dict[str, int] = {}
        self.time = 0.0
        self._ready = False

    def reset(self, q0: np.ndarray) -> None:
        """Arm at rest at ``q0`` [rad] (the links; with elastic joints the motors where they hold
        the links against gravity, :meth:`~cobot_drill.model.robot.RobotModel.place`), stage at 0,
        no applied forces, JPC reset at ``q0``."""
        q0 = self.robot.check_configuration(q0)
        mujoco.mj_resetData(self.model, self.data)
        self.robot.place(self.data, q0)  # with elastic joints also the motors, springs preloaded
        if self._stage is not None:
            self.data.qpos[self._stage[0]] = self.data.ctrl[self._stage[1]] = 0.0
        mujoco.mj_forward(self.model, self.data)
        self.jpc.reset(q0)
        self.time = 0.0
        self._ready = True

    @property
    def q(self) -> np.ndarray:
        """Measured arm joint positions [rad] (copy)."""
        return self._q.copy()

    @property
    def qd(self) -> np.ndarray:
        """Measured arm joint velocities [rad/s] (copy)."""
        return self._qd.copy()

    def site_id(self, site: str) -> int:
        if site not in self._sites:
            self._sites[site] = name_id(self.model, mujoco.mjtObj.mjOBJ_SITE, site, "site")
        return self._sites[site]

    def site_pos(self, site: str) -> np.ndarray:
        """World position of a site after the last tick [m] (copy)."""
        return self.data.site_xpos[self.site_id(site)].copy()

    def apply_force_at_site(self, site: str, F_world: np.ndarray) -> None:
        """``xfrc_applied`` of the site's body: the force ``F_world`` [N] at the site, with its
        moment (p_site − p_com) × F about the body's centre of mass (the last tick's positions)."""
        sid = self.site_id(site)
        bid = self.model.site_bodyid[sid]
        F = np.asarray(F_world, dtype=float)
        r = self.data.site_xpos[sid] - self.data.xipos[bid]
        self.data.xfrc_applied[bid, :3] = F
        self.data.xfrc_applied[bid, 3:] = np.cross(r, F)

    def tick(self, q_ref: np.ndarray) -> JPCOutput:
        """One 1 ms cycle: the JPC (checked) on the joint references ``q_ref`` [rad] (n), then
        :meth:`apply_torques`; returns the JPC's output applied over the tick."""
        if not self._ready:
            raise SimError("call reset(q0) before tick()")
        out = self.jpc.step(np.asarray(q_ref, dtype=float), self._q, self._qd)
        self.apply_torques(out.tau)
        return out

    def apply_torques(self, tau: np.ndarray) -> None:
        """Hold the joint torques ``tau`` [N·m] ((1, n) or (n,)) over one 1 ms tick; then (with
        :attr:`poses`) the poses are the state's reached (``mj_step`` leaves them a substep behind),
        the sensors and contacts the last substep's."""
        self._ctrl_row[...] = tau
        m, d = self.model, self.data
        _mj_step(m, d, self.substeps)
        if self.poses:
            _mj_kinematics(m, d)
        self.time += DT

    def run(self, q_ref: np.ndarray) -> SimLog:
        """Run one tick per row of ``q_ref`` (N, 7) [rad] and record q at the start of each tick
        (checks the array once, then :meth:`tick` without its per-tick checks)."""
        if not self._ready:
            raise SimError("call reset(q0) before run()")
        ref = np.ascontiguousarray(q_ref, dtype=float)
        n = self.robot.n_joints
        if ref.ndim != 2 or ref.shape[1] != n or not np.all(np.isfinite(ref)):
            raise SimError(f"q_ref must be a finite (N, {n}) array, got shape {ref.shape}")
        n_tick = ref.shape[0]
        q_log = np.empty_like(ref)
        sat_log = np.empty(ref.shape, dtype=bool)
        jpc = self.jpc
        compute, tau = jpc.compute, jpc.tau_buffer
        q, qd, apply = self.q_meas, self.qd_meas, self.apply_torques
        t0 = self.time
        for k in range(n_tick):
            q_log[k] = q[0]
            compute(ref[k : k + 1], q, qd)
            sat_log[k] = jpc.saturated_buffer[0]
            apply(tau)
        self.time = t0 + n_tick * DT
        t = t0 + DT * np.arange(n_tick)
        return SimLog(t=t, q_ref=ref, q=q_log, saturated=sat_log)
