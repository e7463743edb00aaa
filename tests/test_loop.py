"""The loop's wiring: every write on a declared port, the diagram's order and phases, and each
one-loop path of the blocks equal to its row of a batch, bit for bit."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from cobot_drill.control.admittance import AdmittancePair
from cobot_drill.control.safety import SafetyLimits
from cobot_drill.control.spec import ControllerSpec
from cobot_drill.errors import ConfigError
from cobot_drill.loop.blocks import Admittance, Safety, SensorFaultBlock, Sensors
from cobot_drill.loop.scheduler import Block, Bus, Loop
from cobot_drill.world.faults import SensorFaults

SPEC = ControllerSpec()


class Source(Block):
    """Signals given from outside (the tests' physics and safety inputs)."""

    def __init__(self, **signals):
        self.outputs = tuple(signals)
        self.signals = signals

    def declare(self, bus: Bus) -> None:
        for name, arr in self.signals.items():
            bus.alias(name, arr)

    def update(self, k, j):
        pass


def _safety_inputs(B: int, n: int = 7) -> Source:
    return Source(
        v=np.zeros(B), tau_abs=np.zeros((B, n)), qd_abs=np.zeros((B, n)), F_int_true=np.zeros(B)
    )


def test_a_sensor_fault_after_safety_is_refused(robot):
    """The fault writes F_int, which Safety reads: placed after Safety it would never reach it."""
    fault = SensorFaultBlock(SensorFaults(noise_std_N=1.0), SPEC.admittance_rate_hz)
    safety = Safety(SafetyLimits(), robot, SPEC.admittance_rate_hz)
    Loop([_safety_inputs(1), fault, safety], SPEC.ticks_per_sample, 1)  # the right order
    fault = SensorFaultBlock(SensorFaults(noise_std_N=1.0), SPEC.admittance_rate_hz)
    safety = Safety(SafetyLimits(), robot, SPEC.admittance_rate_hz)
    with pytest.raises(ConfigError, match="Safety reads 'F_int' before SensorFaultBlock writes"):
        Loop([_safety_inputs(1), safety, fault], SPEC.ticks_per_sample, 1)


class Writer(Block):
    inputs = ("a",)
    outputs = ("b",)

    def __init__(self, creates=("b",), reads=("a",), writes_input=False):
        self.creates, self.reads, self.writes_input = creates, reads, writes_input

    def declare(self, bus):
        for name in self.creates:
            bus.add(name)

    def connect(self, bus):
        self.got = [bus[name] for name in self.reads]

    def update(self, k, j):
        if self.writes_input:
            self.got[0][0] = 1.0


def test_a_block_writes_and_reads_only_its_declared_ports():
    a = Source(a=np.zeros(1))
    Loop([a, Writer()], 1, 1)
    with pytest.raises(ConfigError, match="Writer writes 'c', which it does not declare"):
        Loop([a, Writer(creates=("b", "c"))], 1, 1)
    with pytest.raises(ConfigError, match="Writer writes 'a', which it does not declare"):
        Loop([Writer(creates=("b", "a"))], 1, 1)
    with pytest.raises(ConfigError, match="Writer reads 'b', which it does not declare"):
        Loop([a, Writer(reads=("a", "b"))], 1, 1)
    loop = Loop([a, Writer(writes_input=True)], 1, 1)
    with pytest.raises(ValueError, match="read-only"):
        loop.run(1)


def test_rows_of_one_block_are_one_array_of_declared_signals():
    """``Bus.add_rows``: the signals are the rows of one array (arena rows while there is room,
    so the recorder copies them at once), each a signal of its own; undeclared names refused."""

    class Rows(Block):
        outputs = ("p", "q")

        def __init__(self, names=("p", "q")):
            self.names = names

        def declare(self, bus):
            self.rows = bus.add_rows(self.names)

        def update(self, k, j):
            self.rows[:, 0] = (k, -k)

    block, seen = Rows(), []

    class Reader(Block):
        inputs = ("p", "q")

        def connect(self, bus):
            self.p, self.q = bus["p"], bus["q"]

        def update(self, k, j):
            seen.append((self.p.item(0), self.q.item(0)))

    loop = Loop([block, Reader()], 1, 1)
    loop.run(3)
    assert seen == [(0.0, 0.0), (1.0, -1.0), (2.0, -2.0)]
    assert block.rows.shape == (2, 1)
    with pytest.raises(ConfigError, match="Rows writes 'r', which it does not declare"):
        Loop([Rows(("p", "r"))], 1, 1)


def test_a_state_output_may_be_read_before_its_writer():
    """A block may read the state of a block after it (the last update's value), no other
    output: the physics' measurements, a schedule's mode."""

    class Late(Block):
        outputs = ("s",)

        def declare(self, bus):
            self.s = bus.add("s")

        def update(self, k, j):
            self.s[0] = k

    class Early(Block):
        inputs = ("s",)

        def connect(self, bus):
            self.s, self.seen = bus["s"], []

        def update(self, k, j):
            self.seen.append(self.s.item(0))

    with pytest.raises(ConfigError, match="Early reads 's' before Late writes it"):
        Loop([Early(), Late()], 1, 1)
    Late.states = ("s",)
    early = Early()
    loop = Loop([early, Late()], 1, 1)
    loop.run(3)
    assert early.seen == [0.0, 0.0, 1.0]


def _sensor_rows(robot, B: int) -> np.ndarray:
    """(B, nsensordata) readings of the scene at B random poses near θ_nom under random loads."""
    m = robot.new_scene_model()
    d = mujoco.MjData(m)
    rng = np.random.default_rng(4)
    rows = []
    for _ in range(B):
        d.qpos[robot.qpos_adr] = robot.q_nom + rng.normal(0.0, 0.05, robot.n_joints)
        d.qvel[robot.dof_adr] = rng.normal(0.0, 0.2, robot.n_joints)
        d.xfrc_applied[m.body("hand").id, :3] = rng.normal(0.0, 20.0, 3)
        mujoco.mj_forward(m, d)
        rows.append(d.sensordata.copy())
    return m, np.array(rows)


def test_the_one_loop_controller_is_a_row_of_a_batch_bit_for_bit(robot):
    """Sensors, the fault pass-through, the safety layer and the admittance (H, Y, the
    integrator: each one kernel over the rows) of loop 0 alone equal row 0 of a batch of 3."""
    model, base = _sensor_rows(robot, 3)
    rng = np.random.default_rng(1)
    steps = [base + rng.normal(0.0, 1e-3, base.shape) * np.abs(base) for _ in range(120)]
    pairs = [AdmittancePair(20.0, 900.0), AdmittancePair(0.5, 40.0), AdmittancePair(5.0, 300.0)]
    out = {}
    for B in (1, 3):
        sd = np.array(base[:B])
        n = robot.n_joints
        src = Source(tau_abs=np.zeros((B, n)), qd_abs=np.zeros((B, n)), sensordata=sd)
        sensors = Sensors(model, robot.drilling_axis, SPEC.dt_s)
        adm = Admittance(pairs[:B], SPEC, stop_on_safety=True)
        blocks = [
            src,
            sensors,
            SensorFaultBlock(None, SPEC.admittance_rate_hz),
            Safety(SafetyLimits(), robot, SPEC.admittance_rate_hz),
            adm,
        ]
        loop = Loop(blocks, SPEC.ticks_per_sample, B)
        loop.reset()
        sensors.tare()
        adm.reset_at(sensors.x)
        rows = []
        for k, s in enumerate(steps):
            sd[...] = s[:B]
            for b in blocks[1:]:
                b.update(k, 0)
            rows.append(
                [
                    sensors.F_int_true[0],
                    sensors.F_h[0],
                    sensors.x[0],
                    sensors.v[0],
                    adm.F_filt[0],
                    adm.v_ref[0],
                    adm.x_ref[0],
                ]
            )
        out[B] = np.array(rows)
    assert np.all(np.abs(out[1][:, 0]) > 0)  # a force to filter
    np.testing.assert_array_equal(out[1], out[3])


def test_a_trial_builds_its_diagram_once(robot):
    """DrillingTrial wires its loop at construction and runs every hole on it."""
    import dataclasses

    from cobot_drill.experiments.trial import DrillingTrial, load_trial_config
    from cobot_drill.world.human import load_human
    from cobot_drill.world.workpiece import load_material

    cfg = dataclasses.replace(load_trial_config(), max_duration_s=0.1)
    t = DrillingTrial(robot, AdmittancePair(20.0, 900.0), load_human(), load_material(), cfg)
    diagram, blocks = t.diagram, t.diagram.loop.blocks
    for hole in (0, 1):
        t.run(hole, np.random.default_rng(hole))
        assert t.diagram is diagram and t.diagram.loop.blocks == blocks
