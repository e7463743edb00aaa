"""The world of the Cartesian contact episodes (docs/episodes.md, "Cartesian episodes"): an
isotropic passive hand feeding along a direction u, the 3-D form of
:class:`~.world_blocks.PassiveHand` (the face's contact: :class:`~.world_blocks.BoardContact`
along u)."""

from __future__ import annotations

import numpy as np

from cobot_drill import constants as C
from cobot_drill.loop.scheduler import Bus
from cobot_drill.loop.world_blocks import PassiveHand
from cobot_drill.world.human import GRAVITY


class PassiveHand3(PassiveHand):
    """A batch of isotropic passive hands on the hand body: ``F = (preload(t) + pulse(t)) u +
    k_h (p_0 − p) − b_h v_h`` [N] (3-D, base frame; p the tip, v_h the handle, p_0 the tip at
    the start), the weight m_h·g supported; ``direction`` u the unit feed direction."""

    def __init__(self, model, m_h, b_h, k_h, preload_N, ramp_s, pulse_N, pulse_at_s, pulse_s,
                 direction: np.ndarray, dt_sample: float, dt_tick: float):  # fmt: skip
        super().__init__(model, m_h, b_h, k_h, preload_N, ramp_s, pulse_N, pulse_at_s, pulse_s,
                         0, dt_sample, dt_tick)  # fmt: skip
        self.u = np.asarray(direction, dtype=float)
        self.a_p = int(model.sensor_adr[model.sensor(C.SENSOR_TCP_POS).id]) + np.arange(3)
        self.a_vh = int(model.sensor_adr[model.sensor(C.SENSOR_HANDLE_VEL).id]) + np.arange(3)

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
