"""The paper's admittance loop around the simulated iiwa as blocks, each on B loops at once (the
trial: B = 1); their order: :mod:`.diagram`; what each does and costs: docs/episodes.md.

Ports (bus signals, shape (B,) unless stated; units SI):

=============  ===========================================================  ============
signal         meaning                                                      written by
=============  ===========================================================  ============
sensordata     MuJoCo sensors (B, nsensordata)                              Physics
q_meas, qd_meas measured joints (B, n) [rad], [rad/s]                       Physics
qpos           the whole MuJoCo position (B, nq)                            Physics
w_hand         wrench on the hand body (B, 6) [N, N*m]                      world blocks
w_faces        wrenches on the cutting faces (B, n_faces, 6) [N, N*m]       Board
F_int_true     flange F/T force along the primary axis, tared [N]           Sensors
F_int          the same as the controller sees it (after sensor faults)     SensorFaultBlock
F_h            handle F/T force along the axis, tared [N]                   Sensors
x, v           bit tip position along the axis [m], its difference [m/s]    Sensors
F_int_axes     with r > 1 free task axes: F_int along each, (B, r) [N]      Sensors
F_h_axes       with r > 1 free task axes: F_h along each, (B, r) [N]        Sensors
x_axes         the tip's position along each free axis, (B, r) [m]          Sensors
v_axes         with r > 1: its difference, (B, r) [m/s]                     Sensors
stopped        the safety layer has stopped this loop (bool)                Safety
F_filt, v_ref  after H [N]; admittance output [m/s]                         Admittance
x_ref          integrated reference along the axis [m]                      Admittance
*_axes         with r > 1: F_filt, v_ref, x_ref per free axis, (B, r)       Admittance
admittance_mode index of the active admittance pair (scheduled)             a schedule
q_target       IK of x_ref, (B, n) [rad]; q_prev the previous sample's      IK
q_ref          the 1 ms reference (interpolated or held), (B, n) [rad]      References
q_cmd          the reference the JPC receives (after command faults)        CommandFaultBlock
                                                                            (ReferenceTable)
tau            the torques held over the tick, (B, n) [N*m]                 Servo
tau_abs        largest commanded |τ| since the sample began, (B, n) [N*m]   Servo
qd_abs         largest measured |q̇| since the sample began, (B, n) [rad/s]  Servo
=============  ===========================================================  ============

The primary axis: the controller's first admittance-controlled task axis (the drilling axis of the
paper's task, ``ControllerSpec.directions[0]``); held task axes do not move.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from cobot_drill import constants as C
from cobot_drill.control.admittance import AdmittanceController, AdmittancePair, CartesianPair
from cobot_drill.control.jpc import JointPositionController
from cobot_drill.control.safety import SafetyLimits, SafetyMonitor, Stop
from cobot_drill.control.spec import ControllerSpec
from cobot_drill.errors import ConfigError, KinematicsError, SimulationError
from cobot_drill.loop.scheduler import Block, Bus, Rate
from cobot_drill.model.kinematics import IKOptions, Kinematics
from cobot_drill.model.robot import RobotModel
from cobot_drill.run.kernels import kernel
from cobot_drill.world.faults import (
    CommandChannel,
    CommandFaults,
    SensorFaultInjector,
    SensorFaults,
)


def _sensor_adr(model, name: str) -> int:
    return int(model.sensor_adr[model.sensor(name).id])


class Sensors(Block):
    """The measurements the controller reads, from MuJoCo's sensors (see module docstring);
    ``model``'s sensor layout is every loop's, ``dt`` the sample period [s]; along base axis
    ``axis`` (other directions: :class:`CartesianSensors`)."""

    rate = Rate.SAMPLE
    inputs = ("sensordata",)
    outputs = ("F_int_true", "F_h", "x", "v")

    def __init__(self, model, axis: int, dt: float):
        self.axis = int(axis)
        self.dt = float(dt)
        a_fi = _sensor_adr(model, C.SENSOR_F_INT)
        a_fh = _sensor_adr(model, C.SENSOR_F_H)
        ax_i = [_sensor_adr(model, s) + self.axis for s in C.SENSOR_F_INT_AXES]
        ax_h = [_sensor_adr(model, s) + self.axis for s in C.SENSOR_F_H_AXES]
        # One gather per sample, (6, 2): for c = 0, 1, 2 the axis row's component c of each
        # sensor's frame, then the sensors' force components c; columns (flange, handle).
        self._gather = np.array(
            [*([ax_i[c], ax_h[c]] for c in range(3)), *([a_fi + c, a_fh + c] for c in range(3))]
        )
        self._a_x = _sensor_adr(model, C.SENSOR_TCP_POS) + self.axis

    def _declare_outputs(self, bus: Bus) -> None:
        """The four scalar outputs, in this order (their arena rows)."""
        self.F_int_true = bus.add("F_int_true")
        self.F_h = bus.add("F_h")
        self.x = bus.add("x")
        self.v = bus.add("v")

    def declare(self, bus: Bus) -> None:
        self._declare_outputs(bus)
        self._s_tare = np.zeros((bus.batch, 2))  # the sums at the tare (flange, handle)

    def connect(self, bus: Bus) -> None:
        self.sd = bus["sensordata"]

    def _sample(self, tare: bool) -> None:
        _axis_sample(self.sd, self._gather, self._a_x, self._s_tare, self.dt, tare,
                     self.F_int_true, self.F_h, self.x, self.v)  # fmt: skip

    def tare(self) -> None:
        """Zero both force readings at the current state and start the velocity from rest."""
        self._sample(True)

    @property
    def positions(self) -> np.ndarray:
        """The tip's position along the free axes, (B·r,) [m] (here: x)."""
        return self.x

    def update(self, k: int, j: int) -> None:
        self._sample(False)


@kernel
def _axis_sample(sd, gather, a_x, s_tare, dt, tare, F_int, F_h, x, v):
    """Both sensors' R_a0 f_0 + R_a1 f_1 + R_a2 f_2 (minus the force on the tool along the axis:
    MuJoCo reports the force on the sensor's parent; ``gather`` (6, 2) their sensordata columns),
    then F = (the sum at the tare) − sum [N] and v = (x − x_prev)/dt [m/s]; ``tare``: the sums
    and x kept as the zero instead."""
    for i in range(sd.shape[0]):
        row = sd[i]
        x_now = row[a_x]
        for col in range(2):
            g = gather[:, col]
            total = (row[g[0]] * row[g[3]] + row[g[1]] * row[g[4]]) + row[g[2]] * row[g[5]]
            if tare:
                s_tare[i, col] = total
            elif col == 0:
                F_int[i] = s_tare[i, 0] - total
            else:
                F_h[i] = s_tare[i, 1] - total
        if not tare:
            v[i] = (x_now - x[i]) / dt
        x[i] = x_now


class CartesianSensors(Sensors):
    """:class:`Sensors` along the unit ``directions`` (r, 3) of the free task axes: F_int, F_h,
    x, v along the first; F_int_axes, F_h_axes, x_axes, v_axes (B, r) along all when r > 1."""

    def __init__(self, model, directions: np.ndarray, dt: float):
        self.dt = float(dt)
        D = np.atleast_2d(np.asarray(directions, dtype=float))
        if D.ndim != 2 or D.shape[1] != 3 or not 1 <= D.shape[0] <= 3:
            raise ConfigError(f"sensor directions must be (r, 3), r in 1..3, got {D.shape}")
        self.D = D
        self.r = D.shape[0]
        a_f = [_sensor_adr(model, s) for s in (C.SENSOR_F_INT, C.SENSOR_F_H)]
        a_ax = [[_sensor_adr(model, s) for s in axes]
                for axes in (C.SENSOR_F_INT_AXES, C.SENSOR_F_H_AXES)]  # fmt: skip
        # R[s, a, c] = sensor s's frame axis c, component a (world); f[s, c]; the tip p[a]
        self._iR = np.array([[[a_ax[k][c] + a for c in range(3)] for a in range(3)]
                             for k in range(2)])  # fmt: skip
        self._if = np.array([[a_f[k] + c for c in range(3)] for k in range(2)])
        self._ip = _sensor_adr(model, C.SENSOR_TCP_POS) + np.arange(3)
        if self.r > 1:
            self.outputs = (*Sensors.outputs, "F_int_axes", "F_h_axes", "x_axes", "v_axes")

    def declare(self, bus: Bus) -> None:
        B = bus.batch
        self._declare_outputs(bus)
        if self.r > 1:
            self.F_axes = bus.add("F_int_axes", (self.r,))
            self.F_h_axes = bus.add("F_h_axes", (self.r,))
            self.x_axes = bus.add("x_axes", (self.r,))
            self.v_axes = bus.add("v_axes", (self.r,))
        self._S_tare = np.zeros((B, 2, 3))

    def _world(self) -> tuple[np.ndarray, np.ndarray]:
        """(−(forces on the tool) of both sensors (B, 2, 3), the tip (B, 3)), base frame."""
        sd = self.sd
        return _along(sd[:, self._iR], sd[:, self._if][:, :, None, :]), sd[:, self._ip]

    def tare(self) -> None:
        S, p = self._world()
        self._S_tare[...] = S
        x_axes = _along(self.D, p[:, None, :])  # (B, r); x: along the first
        self.x[...] = x_axes[:, 0]
        if self.r > 1:
            self.x_axes[...] = x_axes

    @property
    def positions(self) -> np.ndarray:
        return self.x if self.r == 1 else self.x_axes.reshape(-1)

    def update(self, k: int, j: int) -> None:
        S, p = self._world()
        F = _along(self.D, (self._S_tare - S)[:, :, None, :])  # (B, 2, r)
        self.F_int_true[...] = F[:, 0, 0]
        self.F_h[...] = F[:, 1, 0]
        x_axes = _along(self.D, p[:, None, :])  # (B, r); x: along the first
        x = x_axes[:, 0]
        self.v[...] = (x - self.x) / self.dt
        self.x[...] = x
        if self.r > 1:
            self.F_axes[...] = F[:, 0]
            self.F_h_axes[...] = F[:, 1]
            self.v_axes[...] = (x_axes - self.x_axes) / self.dt
            self.x_axes[...] = x_axes


def _along(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Σ_c A[..., c] b[..., c] summed in the order c = 0, 1, 2 (broadcast): the same numbers in
    any batch (a matmul's order depends on the shapes)."""
    return (A[..., 0] * b[..., 0] + A[..., 1] * b[..., 1]) + A[..., 2] * b[..., 2]


class _Injected(Block):
    """Injected faults of one signal, inputs[0] → outputs[0], by one channel per loop
    (:attr:`channels`, set by ``seed``; time t = k dt_s + j dt_t [s]); none: passed through."""

    def __init__(self, faults, dt_s: float, dt_t: float = 0.0, shape: tuple[int, ...] = ()):
        self.faults = faults if faults is not None and faults.active else None
        self.dt_s, self.dt_t, self.shape = float(dt_s), float(dt_t), shape
        self.channels: list = []

    def declare(self, bus: Bus) -> None:
        self.out = bus.add(self.outputs[0], self.shape)

    def connect(self, bus: Bus) -> None:
        self.src = bus[self.inputs[0]]

    def update(self, k: int, j: int) -> None:
        if self.faults is None:
            self.out[...] = self.src
            return
        t = k * self.dt_s + j * self.dt_t
        for i, ch in enumerate(self.channels):
            self.out[i] = ch.step(self.src[i], t)


class SensorFaultBlock(_Injected):
    """Injected F/T sensor faults, F_int_true → F_int [N] (a
    :class:`~cobot_drill.world.faults.SensorFaultInjector` per loop)."""

    rate = Rate.SAMPLE
    inputs = ("F_int_true",)
    outputs = ("F_int",)

    def __init__(self, faults: SensorFaults | None, fs_hz: float):
        super().__init__(faults, 1.0 / fs_hz)
        self.fs = float(fs_hz)

    def seed(self, rngs: list[np.random.Generator]) -> None:
        """Fresh injectors drawing from ``rngs`` (one per loop) for the next run."""
        if self.faults is not None:
            self.channels = [SensorFaultInjector(self.faults, self.fs, g) for g in rngs]


class Safety(Block):
    """The safety layer (:class:`~cobot_drill.control.safety.SafetyMonitor`) on every loop;
    ``on_stop(i, stop, t)`` is called when loop ``i`` stops. With ``axes`` r > 1 admittance-
    controlled task axes it watches v_axes and F_int_axes (each axis and their norms)."""

    rate = Rate.SAMPLE
    inputs = ("v", "F_int", "tau_abs", "qd_abs")
    outputs = ("stopped",)

    def __init__(
        self,
        limits: SafetyLimits,
        robot: RobotModel,
        fs_hz: float,
        on_stop: Callable[[int, Stop, float], None] | None = None,
        axes: int = 1,
    ):
        self.limits, self.robot, self.fs = limits, robot, float(fs_hz)
        self.on_stop = on_stop
        self.r = int(axes)
        if self.r > 1:
            self.inputs = ("v_axes", "F_int_axes", "tau_abs", "qd_abs")

    def declare(self, bus: Bus) -> None:
        self.monitor = SafetyMonitor(
            self.limits, self.fs, self.robot.tau_max, self.robot.qd_max, self.robot.joint_names,
            batch=bus.batch, axes=self.r,
        )  # fmt: skip
        self.stopped = bus.add("stopped", dtype=bool)
        self.stop_time = np.full(bus.batch, np.nan)

    def connect(self, bus: Bus) -> None:
        self.v, self.F = bus[self.inputs[0]], bus[self.inputs[1]]
        self.tau_abs, self.qd_abs = bus["tau_abs"], bus["qd_abs"]

    def reset(self) -> None:
        self.monitor.reset()
        self.stopped[:] = False
        self.stop_time[:] = np.nan

    @property
    def stops(self) -> list[Stop | None]:
        return self.monitor.stops

    def update(self, k: int, j: int) -> None:
        new = self.monitor.step(self.v, self.F, self.tau_abs, self.qd_abs)
        if new is not self.monitor.no_stop and new.any():
            t = k / self.fs
            for i in np.flatnonzero(new):
                self.stop_time[i] = t
                if self.on_stop is not None:
                    self.on_stop(int(i), self.monitor.stops[i], t)
            self.stopped |= new


class Admittance(Block):
    """H → Y → integration (:class:`~cobot_drill.control.admittance.AdmittanceController`);
    ``stop_on_safety``: a stopped loop's v_ref ramps to 0 over ``stop_ramp_s`` [s] (False: none);
    ``modes`` (one loop): the pair ``modes[admittance_mode]``, switched bumplessly next sample;
    with r > 1 free task axes: F_int_axes in, the ``*_axes`` signals out."""

    rate = Rate.SAMPLE
    outputs = ("F_filt", "v_ref", "x_ref")

    def __init__(
        self,
        pairs: list[AdmittancePair | CartesianPair],
        spec: ControllerSpec,
        stop_on_safety: bool = True,
        stop_ramp_s: float = 0.1,
        modes: tuple[AdmittancePair, ...] = (),
    ):
        self.ctrl = AdmittanceController(pairs, spec)
        self.dt = spec.dt_s
        self.stop_on_safety = stop_on_safety
        self.stop_ramp_s = float(stop_ramp_s)
        self.modes = tuple(modes)
        self.r = self.ctrl.r
        force = "F_int" if self.r == 1 else "F_int_axes"
        self.inputs = (force, "stopped", *(("admittance_mode",) if self.modes else ()))
        if self.r > 1:
            self.outputs = (*Admittance.outputs, "F_filt_axes", "v_ref_axes", "x_ref_axes")

    def connect(self, bus: Bus) -> None:
        self.stopped = bus["stopped"]
        self.F = bus["F_int"] if self.r == 1 else bus["F_int_axes"].reshape(-1)
        if self.modes:
            self._mode_in = bus["admittance_mode"]

    def declare(self, bus: Bus) -> None:
        # the controller writes its outputs straight into the bus's signals
        self.F_filt = bus.add("F_filt")
        self.v_ref = bus.add("v_ref")
        self.x_ref = bus.add("x_ref")
        if self.r == 1:
            self.ctrl.use_buffers(self.F_filt, self.v_ref, self.x_ref)
        else:  # per free axis (B, r), their rows the controller's (loop-major)
            self._axes = [bus.add(f"{n}_axes", (self.r,)) for n in ("F_filt", "v_ref", "x_ref")]
            self.ctrl.use_buffers(*(a.reshape(-1) for a in self._axes))
        B = bus.batch * self.r  # the controller's rows
        self._v, self._x = self.ctrl.v_ref, self.ctrl.x_ref
        self._v_stop = np.zeros(B)
        self._k_stop = np.full(B, -1)
        self._held = np.zeros(B, dtype=bool)
        self._one = B == 1

    def reset_at(self, x0: np.ndarray) -> None:
        """At rest at ``x0`` [m] (B,), the filter settled on zero force (after taring), in the
        first mode."""
        if self.modes:
            self._mode = 0
            self.ctrl.set_pair(0, self.modes[0])
        self.ctrl.reset(x0)
        self._held[:] = False
        self._k_stop[:] = -1

    def update(self, k: int, j: int) -> None:
        if self.modes:
            mode = int(self._mode_in.item(0))
            if mode != self._mode:
                self._mode = mode
                self.ctrl.set_pair(0, self.modes[mode])
        stopped = self.stopped.item(0) if self._one else np.count_nonzero(self.stopped)
        if not (self.stop_on_safety and stopped):
            self.ctrl.step(self.F)
            self._primary()
            return
        rows = self.stopped if self.r == 1 else np.repeat(self.stopped, self.r)
        v_ref, x_ref = self._v, self._x
        newly = rows & ~self._held
        self._v_stop[newly] = v_ref[newly]
        self._k_stop[newly] = k
        self._held |= newly
        x_keep = x_ref.copy()
        self.ctrl.step(self.F)
        h = self._held
        if self.stop_ramp_s > 0:
            ramp = np.maximum(0.0, 1.0 - (k - self._k_stop[h]) * self.dt / self.stop_ramp_s)
        else:
            ramp = 0.0
        v_ref[h] = self._v_stop[h] * ramp  # logged as sent
        x_ref[h] = x_keep[h] + v_ref[h] * self.dt
        self._primary()

    def _primary(self) -> None:
        """With r > 1: F_filt, v_ref, x_ref along the primary axis from the per-axis signals."""
        if self.r > 1:
            for dst, src in zip((self.F_filt, self.v_ref, self.x_ref), self._axes, strict=True):
                dst[...] = src[:, 0]


class IK(Block):
    """Joint references for the tip at x_ref along base ``axis`` (or the unit ``directions`` (r,
    3): x_ref_axes with r > 1), the rest of its pose (``p0`` [m], ``R``) held: one damped
    least-squares step per sample, a full solve above :attr:`FULL_SOLVE_ABOVE` (docs/episodes.md);
    unreachable: SimulationError with ``strict``, else the last target kept, :attr:`unreachable`."""

    rate = Rate.SAMPLE
    inputs = ("x_ref",)
    outputs = ("q_target", "q_prev")

    #: Error above which the IK solves fully instead of stepping [m or rad].
    FULL_SOLVE_ABOVE = 1e-3

    def __init__(
        self,
        kin: Kinematics,
        p0: np.ndarray,
        R: np.ndarray,
        axis: int,
        strict: bool = True,
        directions: np.ndarray | None = None,
    ):
        self.kin = kin
        self.strict = strict
        self.p = np.array(p0, dtype=float)
        self.R = np.array(R, dtype=float)
        self.axis = int(axis)
        self.site = kin.robot.tcp_site
        self.options = IKOptions(tol_pos=1e-8, tol_rot=1e-8, max_iter=20)
        self.D = None if directions is None else np.atleast_2d(np.asarray(directions, float))
        if self.D is not None:  # p = (p0 off the free axes) + Dᵀ x_ref
            self._p_held = self.p - self.D.T @ (self.D @ self.p)
            if self.D.shape[0] > 1:
                self.inputs = ("x_ref_axes",)

    def connect(self, bus: Bus) -> None:
        self.x_ref = bus[self.inputs[0]]

    def declare(self, bus: Bus) -> None:
        n = self.kin.robot.n_joints
        self.q_target = bus.add("q_target", (n,))
        self.q_prev = bus.add("q_prev", (n,))
        self.unreachable = np.zeros(bus.batch, dtype=bool)

    def reset_at(self, q0: np.ndarray) -> None:
        """Start at ``q0`` (n,) or (B, n) [rad]."""
        self.q_target[:] = q0
        self.q_prev[:] = q0
        self.unreachable[:] = False

    def update(self, k: int, j: int) -> None:
        self.q_prev[...] = self.q_target
        p, kin, R, site, D = self.p, self.kin, self.R, self.site, self.D
        for i, q_row in enumerate(self.q_target):
            if self.unreachable[i]:
                continue
            if D is None:
                p[self.axis] = self.x_ref.item(i)
            elif D.shape[0] > 1:
                p[...] = self._p_held + self.x_ref[i] @ D
            else:
                p[...] = self._p_held + self.x_ref.item(i) * D[0]
            q, err = kin.ik_step(p, R, q_row, site)
            if err > self.FULL_SOLVE_ABOVE:
                try:
                    q = kin.ik(p, R, q, site, self.options)
                except KinematicsError as exc:
                    if self.strict:
                        msg = f"the loop drove the tip out of the workspace: {exc}"
                        raise SimulationError(msg) from None
                    self.unreachable[i] = True
                    continue
            q_row[...] = q


class References(Block):
    """The 1 ms references between two samples: linear from q_prev to q_target, reaching the
    target one tick before the next sample (``interpolate``), or q_target held (``hold``)."""

    rate = Rate.TICK
    inputs = ("q_prev", "q_target")
    outputs = ("q_ref",)

    def __init__(self, spec: ControllerSpec, n_joints: int):
        self.n = int(n_joints)
        self.ratio = spec.ticks_per_sample
        self.interpolate = spec.reference_mode == "interpolate"

    def connect(self, bus: Bus) -> None:
        self.q_prev, self.q_target = bus["q_prev"], bus["q_target"]

    def declare(self, bus: Bus) -> None:
        self.q_ref = bus.add("q_ref", (self.n,))
        self._dq = np.zeros((bus.batch, self.n))  # q_target - q_prev of this sample

    def update(self, k: int, j: int) -> None:
        if self.interpolate:
            _interpolate(self.q_prev, self.q_target, self._dq, (j + 1) / self.ratio, j == 0,
                         self.q_ref)  # fmt: skip
        else:
            self.q_ref[...] = self.q_target


@kernel
def _interpolate(q_prev, q_target, dq, a, new_sample, q_ref):
    """q_ref = q_prev + a (q_target − q_prev) [rad], the step dq taken at a sample's first tick
    (``new_sample``: the targets change only there); a: the fraction of it reached."""
    B, n = q_ref.shape
    for b in range(B):
        for j in range(n):
            if new_sample:
                dq[b, j] = q_target[b, j] - q_prev[b, j]
            q_ref[b, j] = dq[b, j] * a + q_prev[b, j]


class CommandFaultBlock(_Injected):
    """Injected faults of the reference path to the JPC, q_ref → q_cmd [rad] (a
    :class:`~cobot_drill.world.faults.CommandChannel` per loop)."""

    rate = Rate.TICK
    inputs = ("q_ref",)
    outputs = ("q_cmd",)

    def __init__(self, faults: CommandFaults | None, spec: ControllerSpec, n_joints: int):
        super().__init__(faults, spec.dt_s, spec.jpc_dt_s, (int(n_joints),))

    def seed(self, rngs: list[np.random.Generator], q0: np.ndarray) -> None:
        """Fresh channels drawing from ``rngs`` (one per loop), holding ``q0`` ((n,) or (B, n))."""
        if self.faults is not None:
            q0 = np.atleast_2d(q0)
            self.channels = [
                CommandChannel(self.faults, q0[min(i, len(q0) - 1)], g) for i, g in enumerate(rngs)
            ]


class ReferenceTable(Block):
    """Joint references from a table (N, n) [rad], one row per tick (row ``k *
    ticks_per_sample + j``): q_cmd of one arm."""

    rate = Rate.TICK
    outputs = ("q_cmd",)

    def __init__(self, table: np.ndarray, ticks_per_sample: int = 1):
        self.table = np.ascontiguousarray(table, dtype=float)
        self.ticks = int(ticks_per_sample)

    def declare(self, bus: Bus) -> None:
        self.q_cmd = bus.add("q_cmd", self.table.shape[1:])

    def update(self, k: int, j: int) -> None:
        self.q_cmd[0] = self.table[k * self.ticks + j]


class Servo(Block):
    """The JPC (:class:`~cobot_drill.control.jpc.JointPositionController`) per tick: q_cmd,
    q_meas, qd_meas → tau [N*m] (held over the tick by :class:`Physics`); per sample the largest
    |τ| commanded and |q̇| measured for the safety layer (tau_abs, qd_abs)."""

    rate = Rate.TICK
    inputs = ("q_cmd", "q_meas", "qd_meas")
    outputs = ("tau", "tau_abs", "qd_abs")

    def __init__(self, jpc: JointPositionController):
        self.jpc = jpc
        self._compute = jpc.compute

    def connect(self, bus: Bus) -> None:
        self.q_cmd, self.q, self.qd = bus["q_cmd"], bus["q_meas"], bus["qd_meas"]

    def declare(self, bus: Bus) -> None:
        n = self.jpc.n
        self.tau = bus.alias("tau", self.jpc.tau_buffer)
        # tau_abs and qd_abs side by side in one array, (B, 2n), kept by the JPC's kernel
        self._both = self.jpc.peaks_buffer
        self.tau_abs = bus.alias("tau_abs", self._both[:, :n])
        self.qd_abs = bus.alias("qd_abs", self._both[:, n:])

    def reset(self) -> None:
        self._both[:] = 0.0

    def hold(self, q_hold: np.ndarray) -> None:
        """The settle phase's tick: tau for the reference ``q_hold`` (B, n) [rad]."""
        self._compute(q_hold, self.q, self.qd)

    def update(self, k: int, j: int) -> None:
        self._compute(self.q_cmd, self.q, self.qd, j)


class Physics(Block):
    """The arm's physics (:class:`~cobot_drill.world.sim.ArmPhysics`), one 1 ms tick of tau (B, n)
    [N*m] and ``wrenches`` (port → body id, (B, 6), or consecutive bodies, (B, k, 6) [N, N*m],
    world frame, at the centre of mass); outputs: its state at the tick's start."""

    rate = Rate.TICK
    outputs = ("q_meas", "qd_meas", "sensordata", "qpos")
    states = outputs

    def __init__(self, physics, wrenches: dict[str, int | range] | None = None):
        self.physics = physics
        self.wrenches: dict[str, int | slice] = {}
        for name, bodies in (wrenches or {}).items():
            if isinstance(bodies, range):
                if bodies.step != 1 or not len(bodies):
                    raise ConfigError(f"wrench port {name!r}: bodies must be consecutive")
                bodies = slice(bodies.start, bodies.stop)
            self.wrenches[name] = bodies
        self.inputs = ("tau", *self.wrenches)
        self._apply = physics.apply_torques

    def declare(self, bus: Bus) -> None:
        p = self.physics
        for name in self.outputs:
            bus.alias(name, getattr(p, name))

    def connect(self, bus: Bus) -> None:
        self.tau = bus["tau"]
        xfrc = self.physics.xfrc
        self._ports = [(xfrc[:, at], bus[name]) for name, at in self.wrenches.items()]

    def update(self, k: int, j: int) -> None:
        for dst, w in self._ports:
            dst[...] = w
        self._apply(self.tau)


class Recorder(Block):
    """Records ``names`` once per sample (or tick), up to ``n_max`` rows, as floats (bool and int
    signals exactly; :meth:`series` returns their dtype). ConfigError: a signal that cannot be
    viewed as (B, -1) without a copy."""

    def __init__(self, names: tuple[str, ...], n_max: int, rate: Rate = Rate.SAMPLE):
        self.rate = rate
        self.names = tuple(names)
        self.inputs = self.names
        self.n_max = int(n_max)

    def connect(self, bus: Bus) -> None:
        self.src = [bus[nm] for nm in self.names]
        flat, self._cols = [], {}
        c = 0
        # The scalar float signals in the bus's arena: one block of its rows (B, hi - lo), the
        # rows between them that nobody records included (copying them costs less than a call)
        # - as long as they are at most as many as the recorded ones (the buffer is n_max x B
        # x columns: a sparse selection, as the episodes record, takes a view per signal).
        slots = {nm: bus.slot(nm) for nm in self.names}
        in_arena = {nm: i for nm, i in slots.items() if i is not None}
        lo, hi = min(in_arena.values(), default=0), max(in_arena.values(), default=0) + 1
        if len(in_arena) > 1 and hi - lo <= 2 * len(in_arena):
            flat.append((c, bus.arena[lo:hi].T))
            for nm, i in in_arena.items():
                self._cols[nm] = (c + i - lo, c + i - lo + 1, (), bus.arena.dtype)
            c += hi - lo
        else:
            in_arena = {}
        for nm, a in zip(self.names, self.src, strict=True):
            if nm in in_arena:
                continue
            v = a.view()
            try:
                v.shape = (a.shape[0], -1)
            except AttributeError:
                raise ConfigError(f"the recorder cannot view signal {nm!r} as (B, -1)") from None
            flat.append((c, v))
            self._cols[nm] = (c, c + v.shape[1], a.shape[1:], a.dtype)
            c += v.shape[1]
        self._rows = np.zeros((self.n_max, bus.batch, c))
        # one copy per source into its columns (cheaper than one concatenate of them all)
        self._copies = [(self._rows[:, :, c0 : c0 + v.shape[1]], v) for c0, v in flat]
        self.n = 0

    def reset(self) -> None:
        self.n = 0

    def update(self, k: int, j: int) -> None:
        n = self.n
        for dst, src in self._copies:
            dst[n] = src
        self.n = n + 1

    def series(self, name: str) -> np.ndarray:
        """The recorded samples of ``name``: (n, B, ...), in the signal's dtype."""
        c0, c1, shape, dtype = self._cols[name]
        out = self._rows[: self.n, :, c0:c1].reshape(self.n, self._rows.shape[1], *shape)
        return out.astype(dtype, copy=False)
