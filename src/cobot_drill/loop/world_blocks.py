"""The world's blocks (operator, board, passive hands, contact): they read the physics' state
and write the wrench ports ``w_hand``, ``w_faces`` of the next tick, never the controller's
signals (models: docs/operator.md, docs/workpiece.md, docs/episodes.md)."""

from __future__ import annotations

import math
from collections.abc import Callable

import mujoco
import numpy as np

from cobot_drill import constants as C
from cobot_drill.loop.events import Event, EventKind
from cobot_drill.loop.scheduler import Block, Bus, Rate
from cobot_drill.world.excitation import SpindleParams
from cobot_drill.world.human import GRAVITY, Human, set_hand_mass
from cobot_drill.world.workpiece import Workpiece


class Operator(Block):
    """The scripted operator on one arm (:class:`~cobot_drill.world.human.Human`, set per run
    by :meth:`use`); the inputs are the AR display's (held from the last sample).

    ``w_hand``: the force along the axis and the hand's weight m_h·g supported [N];
    ``x_plan``: the intended handle position [m] (NaN once released), written at a sample's last
    tick; ``target_reached``: judged at this sample.
    """

    rate = Rate.TICK
    inputs = ("display_depth", "in_contact", "depth")
    outputs = ("w_hand", "human_phase", "x_plan", "target_reached")

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        axis: int,
        dt_tick: float,
        dt_sample: float,
        m_h: float,
        emit: Callable[[Event], None],
    ):
        self.model, self.data = model, data
        self.w_support = m_h * GRAVITY
        self.axis = int(axis)
        self.dt = float(dt_tick)
        self.dt_sample = float(dt_sample)
        self.emit = emit
        self.hand = model.body(C.BODY_HAND).id
        self.handle = model.site(C.SITE_FT_H).id
        self._last_tick = round(self.dt_sample / self.dt) - 1
        self._handle_pos = data.site_xpos[self.handle]  # a view of the MjData, made once

    def use(self, human: Human) -> None:
        """The operator of the next run."""
        self.human = human

    def connect(self, bus: Bus) -> None:
        self.display_depth, self.in_contact = bus["display_depth"], bus["in_contact"]
        self.depth = bus["depth"]

    def declare(self, bus: Bus) -> None:
        self.w_hand = bus.add("w_hand", (6,))
        self._w = self.w_hand[0]
        self.phase = bus.add("human_phase", dtype=int)
        self.x_plan = bus.add("x_plan")
        self.reached = bus.add("target_reached", dtype=bool)

    def rest(self) -> None:
        """The hand's weight supported, no force along the axis."""
        self._w[:] = 0.0
        self._w[2] = self.w_support

    def start(self) -> None:
        self._x_prev = self._handle_pos.item(self.axis)
        self.phase[0] = self.human.phase
        self.reached[0] = False
        self.x_plan[0] = self.human.plan(self.human.t)[0]

    def update(self, k: int, j: int) -> None:
        h, ax = self.human, self.axis
        x = self._handle_pos.item(ax)
        v = (x - self._x_prev) / self.dt
        self._x_prev = x
        before = h.phase
        out = h.step(x, v, self.display_depth.item(0), self.in_contact.item(0),
                     self.depth.item(0))  # fmt: skip
        if h.phase is not before:
            t = k * self.dt_sample
            if out.released:
                set_hand_mass(self.model, self.hand, 0.0)
                self.emit(Event(t, EventKind.RELEASE))
            else:
                self.emit(Event(t, EventKind.OPERATOR_PHASE, {"phase": h.phase.name.lower()}))
            self.phase[0] = h.phase
        if j == 0:
            self.reached[0] = out.target_reached
        elif out.target_reached:
            self.reached[0] = True
        w = self._w
        w[ax] = out.F_x
        w[2] = 0.0 if h.released else self.w_support
        if j == self._last_tick:  # x_plan is logged at the samples: the plan after this tick
            self.x_plan[0] = math.nan if h.released else h.plan(h.t)[0]


class Board(Block):
    """The workpiece at every tick (one arm): the cutting law deepens the active hole and the
    spindle ripple acts on its face, ``w_faces`` (1, n_faces, 6) [N] (docs/workpiece.md).

    ``spindle`` None: no ripple; ``phase``: the ripple's φ [rad] (a trial draws it per run).
    """

    rate = Rate.TICK
    outputs = ("w_faces",)

    def __init__(
        self,
        workpiece: Workpiece,
        data: mujoco.MjData,
        dt: float,
        axis: int = 0,
        spindle: SpindleParams | None = None,
        phase: float = 0.0,
    ):
        self.wp, self.data, self.dt = workpiece, data, float(dt)
        self.axis = int(axis)
        on = spindle is not None and spindle.ripple_fraction > 0 and spindle.frequency_hz > 0
        self.ripple = spindle.ripple_fraction if on else 0.0
        self.omega = 2.0 * math.pi * spindle.frequency_hz if on else 0.0
        self.phase = float(phase)
        self._n = 0

    @property
    def bodies(self) -> range:
        """The cutting faces' body ids (consecutive), the bodies of ``w_faces``."""
        f = self.wp.face_bodies
        return range(f[0], f[0] + len(f))

    def declare(self, bus: Bus) -> None:
        self.w_faces = bus.add("w_faces", (len(self.wp.face_bodies), 6))

    def rest(self) -> None:
        self.w_faces[:] = 0.0

    def reset(self) -> None:
        self._n = 0
        self.w_faces[:] = 0.0
        self._w_face = self.w_faces[0, self.wp.active]  # a view, made once per run

    def update(self, k: int, j: int) -> None:
        wp = self.wp
        wp.step(self.data, self.dt)
        if self.ripple:
            n = self._n
            self._n = n + 1
            self._w_face[self.axis] = (
                -self.ripple * wp.thrust * math.sin(self.omega * n * self.dt + self.phase)
            )


class PassiveHand(Block):
    """A batch of passive hands (docs/episodes.md): on the hand body along the axis
    ``F = preload(t) + pulse(t) + k_h (x_0 − x) − b_h v_h`` [N] (x the tip, v_h the handle, x_0
    the tip at the start), the weight m_h·g supported; m_h, b_h, k_h, preload_N per loop (B,).
    """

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

    def reset(self) -> None:
        self.w[:] = self.wrench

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
