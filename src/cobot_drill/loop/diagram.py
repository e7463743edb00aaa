"""The one diagram builder: the blocks of a closed loop around the arm, wired once.

Per sample: [Sensors → SensorFaultBlock → Safety → Admittance] → observers → [IK] → a sample
recorder; per tick: [References → CommandFaultBlock] or a reference block → world → Servo → a tick
recorder → Physics (brackets: with a :class:`Controller`). Phases: :meth:`Diagram.settle`,
:meth:`Diagram.start`, :meth:`Diagram.run`, each loop ending alone by :meth:`Diagram.retire`; used
by the trials (one or B), the episodes and the identification sweeps (docs/episodes.md).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np

from cobot_drill.control.admittance import AdmittancePair, CartesianPair
from cobot_drill.control.jpc import JointPositionController
from cobot_drill.control.safety import SafetyLimits, Stop
from cobot_drill.control.spec import ControllerSpec
from cobot_drill.errors import ConfigError
from cobot_drill.loop.blocks import (
    IK,
    Admittance,
    CartesianSensors,
    CommandFaultBlock,
    Physics,
    Recorder,
    References,
    Safety,
    SensorFaultBlock,
    Sensors,
    Servo,
)
from cobot_drill.loop.scheduler import Block, Loop, Rate
from cobot_drill.model.kinematics import Kinematics
from cobot_drill.world.faults import FaultConfig
from cobot_drill.world.sim import ArmPhysics


@dataclasses.dataclass(frozen=True, eq=False)
class Controller:
    """The admittance controller of a diagram (the blocks' arguments: :mod:`~.blocks`)."""

    spec: ControllerSpec
    kin: Kinematics
    p0: np.ndarray  # the tip's start [m] (3,), held but along the free task axes
    R: np.ndarray  # its orientation (3, 3), held
    pairs: Sequence[AdmittancePair | CartesianPair]  # one per loop
    safety: SafetyLimits
    modes: tuple[AdmittancePair, ...] = ()  # a scheduled admittance's pairs (one loop)
    on_stop: Callable[[int, Stop, float], None] | None = None  # on_stop(i, stop, t)
    stop_on_safety: bool = True
    stop_ramp_s: float = 0.1
    strict_ik: bool = True
    faults: FaultConfig | None = None


class Diagram:
    """One closed loop around the arm (module docstring), built once, run many times; without a
    ``controller`` the tick block ``reference`` writes ``q_cmd``; ``observers``: sample blocks
    after the admittance; ``wrenches``: port → body id or range (:class:`Physics`)."""

    def __init__(
        self,
        physics: ArmPhysics,
        jpc: JointPositionController,
        *,
        controller: Controller | None = None,
        reference: Block | None = None,
        world: Sequence[Block] = (),
        observers: Sequence[Block] = (),
        recorder: Recorder | None = None,
        wrenches: dict[str, int | range] | None = None,
        ticks_per_sample: int | None = None,
    ):
        self.physics, self.jpc, self.controller = physics, jpc, controller
        robot = physics.robot
        self.servo, self.phys = Servo(jpc), Physics(physics, wrenches)
        self.recorder = recorder
        sample: list[Block] = []
        tick: list[Block] = []
        if controller is not None:
            c, spec = controller, controller.spec
            f = c.faults
            ax, dirs = spec.base_axis, spec.directions  # base axis None: along ``dirs``
            if len(dirs) > 1 and f is not None and f.sensor.active:
                raise ConfigError("sensor faults act along one axis: with more than one "
                                  "admittance-controlled axis give no [sensor] faults")  # fmt: skip
            if ax is None:
                self.sensors: Sensors = CartesianSensors(physics.model, dirs, spec.dt_s)
            else:
                self.sensors = Sensors(physics.model, ax, spec.dt_s)
            self.sensor_faults = SensorFaultBlock(f and f.sensor, spec.admittance_rate_hz)
            self.safety = Safety(c.safety, robot, spec.admittance_rate_hz, c.on_stop, len(dirs))
            self.admittance = Admittance(
                list(c.pairs), spec, c.stop_on_safety, c.stop_ramp_s, c.modes
            )
            self.ik = IK(c.kin, c.p0, c.R, ax or 0, c.strict_ik, None if ax is not None else dirs)
            self.command_faults = CommandFaultBlock(f and f.command, spec, robot.n_joints)
            ctrl = [self.sensors, self.sensor_faults, self.safety, self.admittance]
            sample = [*ctrl, *observers, self.ik]
            tick = [References(spec, robot.n_joints), self.command_faults]
            ticks_per_sample = ticks_per_sample or spec.ticks_per_sample
        else:
            sample = list(observers)
            tick = [] if reference is None else [reference]
        tick += [*world, self.servo]
        if recorder is not None:
            (sample if recorder.rate is Rate.SAMPLE else tick).append(recorder)
        tick.append(self.phys)
        self.blocks = (*sample, *tick)
        self.loop = Loop(self.blocks, ticks_per_sample or 1, physics.batch)
        #: The loops still running (a retired one is held: :meth:`retire`).
        self.elements = self.loop.elements
        follow = [getattr(p, "follow", None) for p in (physics, jpc)]
        self._follows = all(f is not None for f in follow)
        if self._follows:
            for f in follow:
                f(self.elements.live)

    def seed(self, rngs: list[np.random.Generator], q0: np.ndarray) -> None:
        """The injected faults' generators for the next run (one per loop; the sensor and the
        command faults of a loop draw from one), the command channel holding ``q0``."""
        self.sensor_faults.seed(rngs)
        self.command_faults.seed(rngs, q0)

    def settle(
        self,
        q_hold: np.ndarray,
        n_min: int,
        until: Callable[[], bool | np.ndarray] | None = None,
        n_max: int | None = None,
    ) -> np.ndarray | None:
        """Hold ``q_hold`` [rad] with the world at rest (``Block.rest``; JPC and physics only) for
        ``n_min`` ticks and until ``until()`` (a bool, or (B,): loop i is held, paused, from its
        own arrival while the others settle); the ticks each loop ran (B,), None if one did not
        arrive within ``n_max``. ConfigError: a pause on a physics that cannot pause a loop."""
        for b in self.blocks:
            b.rest()
        q = np.ascontiguousarray(np.broadcast_to(q_hold, self.jpc.tau_buffer.shape), dtype=float)
        hold, step, el = self.servo.hold, self.phys.update, self.elements
        el.restart()
        ticks = np.zeros(el.batch, dtype=int)
        n = 0
        while True:
            if n >= n_min:
                if until is None:
                    break
                arrived = np.broadcast_to(until(), (el.batch,))
                newly = [i for i in el.live if arrived[i]]
                ticks[newly] = n
                if len(newly) == len(el.live):  # the last ones arrived together
                    return ticks
                for i in newly:
                    self._pause(i)
            if n_max is not None and n >= n_max:
                return None
            hold(q)
            step(0, 0)
            n += 1
        ticks[:] = n
        return ticks

    def _pause(self, i: int) -> None:
        el = self.elements
        if not self._follows and len(el.live) > 1:
            raise ConfigError(
                f"{type(self.physics).__name__} steps its loops together: loop {i} cannot stop "
                "alone (use world.arms.side_by_side)"
            )
        el.retire(i)

    def retire(self, i: int) -> None:
        """Loop ``i`` ends here: its physics and JPC are held, the IK keeps its target (its
        ``unreachable`` flag), the per-loop blocks skip it; the others run on."""
        self._pause(i)
        if self.controller is not None:
            self.ik.unreachable[i] = True

    def start(self, q0: np.ndarray) -> None:
        """Reset every block, tare the sensors and start the controller at rest at ``q0`` [rad]
        ((n,) or (B, n)), then the other blocks (``Block.start``)."""
        self.elements.restart()
        self.loop.reset()
        if self.controller is not None:
            self.sensors.tare()
            self.admittance.reset_at(self.sensors.positions)
            self.ik.reset_at(q0)
        for b in self.blocks:
            b.start()

    def run(self, n_samples: int, done: Callable[[int], bool] | None = None) -> int:
        """Run up to ``n_samples`` samples (:meth:`~cobot_drill.loop.scheduler.Loop.run`)."""
        return self.loop.run(n_samples, done)
