"""The world's blocks (operator, board, passive hands, contact): they read the physics' state
and write the wrench ports ``w_hand``, ``w_faces`` of the next tick, never the controller's
signals (models: docs/operator.md, docs/workpiece.md, docs/episodes.md)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import mujoco
import numpy as np

from cobot_drill import constants as C
from cobot_drill.loop.events import Event, EventKind
from cobot_drill.loop.scheduler import Block, Bus, Rate
from cobot_drill.world.excitation import SpindleParams
from cobot_drill.world.human import (
    E_IN,
    FRAME,
    GRAVITY,
    H_SUP,
    H_XPREV,
    I_CHG,
    L_EPREV,
    X_IN,
    Human,
    LateralHand,
    OperatorState,
    set_hand_mass,
    step_operators,
)
from cobot_drill.world.workpiece import Workpiece


class Operator(Block):
    """The scripted operators of B arms (a :class:`~cobot_drill.world.human.Human` each, per run
    by :meth:`use`; kernel :func:`~cobot_drill.world.human.step_operators`) on the AR display:
    ``w_hand`` the force along the axis, the weight m_h·g supported [N]; ``x_plan`` the intended
    handle position [m] at a sample's last tick (NaN once released); ``target_reached`` judged at
    this sample."""

    rate = Rate.TICK
    inputs = ("display_depth", "in_contact", "depth")
    outputs = ("w_hand", "human_phase", "x_plan", "target_reached")

    def __init__(
        self,
        models: Sequence[mujoco.MjModel],
        datas: Sequence[mujoco.MjData],
        axis: int,
        dt_tick: float,
        dt_sample: float,
        m_h: Sequence[float],
        emit: Callable[[int, Event], None],
    ):
        self.models, self.datas = tuple(models), tuple(datas)
        self.w_support = [m * GRAVITY for m in m_h]
        self.axis = int(axis)
        self.dt = float(dt_tick)
        self.dt_sample = float(dt_sample)
        self.emit = emit
        self.hand = models[0].body(C.BODY_HAND).id
        self.handle = models[0].site(C.SITE_FT_H).id
        self._last_tick = round(self.dt_sample / self.dt) - 1
        self._handle_pos = [d.site_xpos[self.handle] for d in datas]  # views, made once
        self.frame = np.zeros((3, 3))  # the task frame (GuideOperator); along a base axis none

    def use(self, humans: Sequence[Human], laterals: Sequence[LateralHand] = ()) -> None:
        """The operators of the next run (one per arm) and their lateral hands (GuideOperator)."""
        self.humans, self.laterals = tuple(humans), tuple(laterals)
        self.state = s = OperatorState.join(self.humans, self.laterals)
        s.st[:, H_SUP] = self.w_support
        s.st[:, FRAME : FRAME + 9] = self.frame.ravel()
        self._x, self._e = s.st[:, X_IN], s.st[:, E_IN : E_IN + 2]  # the kernel's inputs
        self._args = (
            s.st, s.ist, s.ring, s.noise, self.display_depth, self.in_contact, self.depth,
            self.mask, self.w_hand, self.phase, self.reached, self.x_plan,
        )  # fmt: skip

    def connect(self, bus: Bus) -> None:
        self.display_depth, self.in_contact = bus["display_depth"], bus["in_contact"]
        self.depth = bus["depth"]
        self.live = bus.elements.live
        self.mask = bus.elements.mask

    def declare(self, bus: Bus) -> None:
        self.w_hand = bus.add("w_hand", (6,))
        self._w = list(self.w_hand)  # row views
        self.phase = bus.add("human_phase", dtype=int)
        self.x_plan = bus.add("x_plan")
        self.reached = bus.add("target_reached", dtype=bool)

    def rest(self) -> None:
        """The hands' weight supported, no force along the axis."""
        for w, support in zip(self._w, self.w_support, strict=True):
            w[:] = 0.0
            w[2] = support

    def start(self) -> None:
        st = self.state.st
        for i, h in enumerate(self.humans):
            st[i, H_XPREV] = self._handle_pos[i].item(self.axis)
            self.phase[i] = h.phase
            self.reached[i] = False
            self.x_plan[i] = h.plan(h.t)[0]

    def update(self, k: int, j: int) -> None:
        x, pos, ax = self._x, self._handle_pos, self.axis
        for i in self.live:
            x[i] = pos[i].item(ax)
        n = step_operators(*self._args, ax, j == 0, j == self._last_tick, True)
        if n:
            self._events(k, n)

    def _events(self, k: int, n: int) -> None:
        """The events of the ``n`` operators whose phase changed at this sample ``k``."""
        for i in self.state.ist[:n, I_CHG].tolist():
            h, t = self.humans[i], k * self.dt_sample
            if h.released:
                set_hand_mass(self.models[i], self.hand, 0.0)
                self.emit(i, Event(t, EventKind.RELEASE))
            else:
                self.emit(i, Event(t, EventKind.OPERATOR_PHASE, {"phase": h.phase.name.lower()}))


class GuideOperator(Operator):
    """:class:`Operator` in the task ``frame`` (rows: d, then two lateral axes; base frame): the
    :class:`~cobot_drill.world.human.Human` along d (the handle's position), with ``laterals``
    (:meth:`use`) a :class:`~cobot_drill.world.human.LateralHand` across d aiming the bit's tip
    (what the operator looks at) at the hole's axis through ``hole_point`` [m]; ``w_hand`` = F_d d
    + F_1 t_1 + F_2 t_2 [N], the weight supported."""

    def __init__(self, models, datas, frame, hole_point, tip_site: str, dt_tick, dt_sample, m_h,
                 emit):  # fmt: skip
        super().__init__(models, datas, 0, dt_tick, dt_sample, m_h, emit)
        self.frame = np.asarray(frame, dtype=float)
        self._lat = self.frame[1:]
        self._hole_lat = self._lat @ np.asarray(hole_point, dtype=float)
        tip = models[0].site(tip_site).id
        self._tip_pos = [d.site_xpos[tip] for d in datas]  # views, made once
        self.laterals: tuple[LateralHand, ...] = ()

    def lateral_offset(self, i: int) -> np.ndarray:
        """Arm ``i``'s tip off the hole's axis along the lateral task axes [m] (2,)."""
        return self._lat @ self._tip_pos[i] - self._hole_lat

    def start(self) -> None:
        super().start()
        d, st = self.frame[0], self.state.st
        for i in range(len(self.humans)):  # the handle along d, not along a base axis
            st[i, H_XPREV] = float(d @ self._handle_pos[i])
            st[i, L_EPREV : L_EPREV + 2] = self.lateral_offset(i)

    def update(self, k: int, j: int) -> None:
        d, x, e, lateral = self.frame[0], self._x, self._e, bool(self.laterals)
        for i in self.live:
            x[i] = d @ self._handle_pos[i]
            if lateral:
                e[i] = self.lateral_offset(i)
        n = step_operators(*self._args, -1, j == 0, j == self._last_tick, True)
        if n:
            self._events(k, n)


class Board(Block):
    """The workpieces of B arms at every tick: the cutting law deepens each active hole, the
    spindle ripple (None: none; ``phase`` φ [rad] per run) on its face, ``w_faces`` (B, n_faces,
    6) [N] (docs/workpiece.md)."""

    rate = Rate.TICK
    outputs = ("w_faces",)

    def __init__(
        self,
        workpieces: Sequence[Workpiece],
        datas: Sequence[mujoco.MjData],
        dt: float,
        axis: int = 0,
        spindle: SpindleParams | None = None,
        direction: np.ndarray | None = None,
    ):
        self.wps, self.datas, self.dt = tuple(workpieces), tuple(datas), float(dt)
        self.axis = int(axis)
        #: the drilling direction d of a turned board (the ripple along it); None: the axis
        self.direction = None if direction is None else np.asarray(direction, dtype=float)
        on = spindle is not None and spindle.ripple_fraction > 0 and spindle.frequency_hz > 0
        self.ripple = spindle.ripple_fraction if on else 0.0
        self.omega = 2.0 * math.pi * spindle.frequency_hz if on else 0.0
        self.phase = [0.0] * len(self.wps)
        self._n = [0] * len(self.wps)

    @property
    def bodies(self) -> range:
        """The cutting faces' body ids (consecutive), the bodies of ``w_faces``."""
        f = self.wps[0].face_bodies
        return range(f[0], f[0] + len(f))

    def declare(self, bus: Bus) -> None:
        self.w_faces = bus.add("w_faces", (len(self.wps[0].face_bodies), 6))

    def connect(self, bus: Bus) -> None:
        self.live = bus.elements.live

    def rest(self) -> None:
        self.w_faces[:] = 0.0

    def reset(self) -> None:
        self._n = [0] * len(self.wps)
        self.w_faces[:] = 0.0
        # views, made once per run
        self._w_face = [self.w_faces[i, wp.active] for i, wp in enumerate(self.wps)]

    def update(self, k: int, j: int) -> None:
        ripple, n = self.ripple, self._n
        for i in self.live:
            wp = self.wps[i]
            wp.step(self.datas[i], self.dt)
            if ripple:
                n_i = n[i]
                n[i] = n_i + 1
                F = -ripple * wp.thrust * math.sin(self.omega * n_i * self.dt + self.phase[i])
                if self.direction is None:
                    self._w_face[i][self.axis] = F
                else:
                    self._w_face[i][:3] = F * self.direction


class PassiveHand(Block):
    """A batch of passive hands (docs/episodes.md): on the hand body along the axis
    ``F = preload(t) + pulse(t) + k_h (x_0 − x) − b_h v_h`` [N] (x the tip, v_h the handle, x_0
    the tip at the start), the weight m_h·g supported; m_h, b_h, k_h, preload_N per loop (B,)."""

    rate = Rate.TICK
    inputs = ("sensordata",)
    outputs = ("w_hand",)

    def __init__(
        self,
        model: mujoco.MjModel,
        m_h: np.ndarray,
        b_h: np.ndarray,
        k_h: np.ndarray,
        preload_N: np.ndarray,
        ramp_s: float,
        pulse_N: float,
        pulse_at_s: float,
        pulse_s: float,
        axis: int,
        dt_sample: float,
        dt_tick: float,
    ):
        self.hand = model.body(C.BODY_HAND).id
        self.a_x = int(model.sensor_adr[model.sensor(C.SENSOR_TCP_POS).id]) + axis
        self.a_v = int(model.sensor_adr[model.sensor(C.SENSOR_HANDLE_VEL).id]) + axis
        self.m_h, self.b_h, self.k_h = (np.asarray(a, dtype=float) for a in (m_h, b_h, k_h))
        self.preload, self.ramp = np.asarray(preload_N, dtype=float), float(ramp_s)
        self.pulse, self.t_on, self.t_off = float(pulse_N), float(pulse_at_s), pulse_at_s + pulse_s
        self.axis = int(axis)
        self.dt_s, self.dt_t = float(dt_sample), float(dt_tick)

    def declare(self, bus: Bus) -> None:
        self.w_hand = bus.add("w_hand", (6,))
        self.x0 = np.zeros(bus.batch)

    def connect(self, bus: Bus) -> None:
        self.sd = bus["sensordata"]

    def rest(self) -> None:
        """The hands' weight supported."""
        self.w_hand[:, 2] = self.m_h * GRAVITY

    def start(self) -> None:
        """The springs' rest position: the tip's position now."""
        self.x0[:] = self.sd[:, self.a_x]

    def feed_force(self, t: float) -> np.ndarray:
        """Feed force plus pulse at time ``t`` [s] [N] (B,)."""
        ramp = 1.0
        if self.ramp > 0 and t < self.ramp:
            ramp = 0.5 - 0.5 * math.cos(math.pi * t / self.ramp)
        return self.preload * ramp + (self.pulse if self.t_on <= t < self.t_off else 0.0)

    def update(self, k: int, j: int) -> None:
        t = k * self.dt_s + j * self.dt_t
        x, vh = self.sd[:, self.a_x], self.sd[:, self.a_v]
        self.w_hand[:, self.axis] = self.feed_force(t) + self.k_h * (self.x0 - x) - self.b_h * vh


class PassiveHand3(PassiveHand):
    """:class:`PassiveHand`, isotropic, feeding along the unit ``direction`` u (Cartesian
    episodes; the face: :class:`BoardContact` along u): ``F = (preload(t) + pulse(t)) u + k_h (p_0
    − p) − b_h v_h`` [N] (3-D, base frame; p the tip, v_h the handle, p_0 the tip at the start)."""

    def __init__(self, model, m_h, b_h, k_h, preload_N, ramp_s, pulse_N, pulse_at_s, pulse_s,
                 direction: np.ndarray, dt_sample: float, dt_tick: float):  # fmt: skip
        super().__init__(model, m_h, b_h, k_h, preload_N, ramp_s, pulse_N, pulse_at_s, pulse_s,
                         0, dt_sample, dt_tick)  # fmt: skip
        self.u = np.asarray(direction, dtype=float)
        self.a_p = self.a_x + np.arange(3)
        self.a_vh = self.a_v + np.arange(3)

    def declare(self, bus: Bus) -> None:
        super().declare(bus)
        self.p0 = np.zeros((bus.batch, 3))
        self._support = np.zeros((bus.batch, 3))
        self._support[:, 2] = self.m_h * GRAVITY

    def start(self) -> None:
        self.p0[...] = self.sd[:, self.a_p]

    def update(self, k: int, j: int) -> None:
        t = k * self.dt_s + j * self.dt_t
        p, vh = self.sd[:, self.a_p], self.sd[:, self.a_vh]
        F = self.feed_force(t)[:, None] * self.u + self.k_h[:, None] * (self.p0 - p)
        self.w_hand[:, :3] = F - self.b_h[:, None] * vh + self._support


class HeldWrench(Block):
    """A wrench held constant on ``port`` (e.g. a hand's weight), (6,) or (B, 6) [N, N*m]."""

    rate = Rate.TICK

    def __init__(self, port: str, wrench: np.ndarray):
        self.outputs = (port,)
        self.wrench = np.asarray(wrench, dtype=float)

    def declare(self, bus: Bus) -> None:
        self.w = bus.add(self.outputs[0], (6,))

    def rest(self) -> None:
        self.w[:] = self.wrench

    reset = rest  # held in every phase

    def update(self, k: int, j: int) -> None:
        pass


class BoardContact(Block):
    """``contact``: each loop's tip at or beyond its cutting face (within ``tol_m``; ``x_surface``
    the face at rest [m]); ``F_board``: the face's spring force k_e·(face displacement) [N];
    k_e per loop (B,) [N/m], 0: no board."""

    rate = Rate.SAMPLE
    inputs = ("x", "qpos")
    outputs = ("contact", "F_board")

    def __init__(self, x_surface: float, face_qadr: int, k_e: np.ndarray, tol_m: float = 1e-4):
        self.x_surface, self.qadr = float(x_surface), int(face_qadr)
        self.k_e = np.asarray(k_e, dtype=float)
        self.tol = float(tol_m)

    def connect(self, bus: Bus) -> None:
        self.x, self.qpos = bus["x"], bus["qpos"]

    def declare(self, bus: Bus) -> None:
        self.contact = bus.add("contact", dtype=bool)
        self.F_board = bus.add("F_board")

    def update(self, k: int, j: int) -> None:
        face = self.qpos[:, self.qadr]
        np.greater_equal(self.x, self.x_surface + face - self.tol, out=self.contact)
        self.contact &= self.k_e > 0
        np.multiply(self.k_e, face, out=self.F_board)
