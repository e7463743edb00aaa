"""Injected faults of the F/T sensor (admittance rate) and the command path (1 kHz), from
``onset_s`` after taring (docs/episodes.md, "Faults"; ``scenarios/faults/*.toml``)."""

from __future__ import annotations

import dataclasses
from collections import deque
from typing import Any

import numpy as np

from cobot_drill.config import Checked, from_table, param
from cobot_drill.errors import ConfigError
from cobot_drill.run.quantities import COMMAND_LATENCY


@dataclasses.dataclass(frozen=True)
class SensorFaults(Checked):
    """Faults of the flange F/T sensor's F_int: white noise, a bias, Poisson spikes of random
    sign, dropouts holding the last good sample for ``dropout_hold_cycles`` samples."""

    noise_std_N: float = param(0.0, lo=0.0, hi=100.0, unit="N")
    bias_N: float = param(0.0, lo=-200.0, hi=200.0, unit="N")
    spike_rate_hz: float = param(0.0, lo=0.0, hi=100.0, unit="1/s")
    spike_amplitude_N: float = param(0.0, lo=0.0, hi=500.0, unit="N")
    dropout_rate_hz: float = param(0.0, lo=0.0, hi=100.0, unit="1/s")
    dropout_hold_cycles: int = param(1, lo=1, hi=1000)
    onset_s: float = param(0.0, lo=0.0, hi=600.0, unit="s")

    @property
    def active(self) -> bool:
        return bool(
            self.noise_std_N
            or self.bias_N
            or (self.spike_rate_hz and self.spike_amplitude_N)
            or self.dropout_rate_hz
        )


@dataclasses.dataclass(frozen=True)
class CommandFaults(Checked):
    """Faults of the joint-reference path to the JPC: a latency, lost 1 ms packets, and a jitter
    of a further uniform 0..``jitter_ms`` ticks per packet."""

    latency_ms: int = param(0, **COMMAND_LATENCY.meta)
    loss_probability: float = param(0.0, lo=0.0, hi=0.9, unit="")
    jitter_ms: int = param(0, lo=0, hi=50, unit="ms")
    onset_s: float = param(0.0, lo=0.0, hi=600.0, unit="s")

    @property
    def active(self) -> bool:
        return bool(self.latency_ms or self.loss_probability or self.jitter_ms)


@dataclasses.dataclass(frozen=True)
class FaultConfig:
    """All injected faults of a trial or episode (default: none)."""

    sensor: SensorFaults = dataclasses.field(default_factory=SensorFaults)
    command: CommandFaults = dataclasses.field(default_factory=CommandFaults)

    def __post_init__(self) -> None:
        if not isinstance(self.sensor, SensorFaults) or not isinstance(self.command, CommandFaults):
            raise ConfigError("FaultConfig takes a SensorFaults and a CommandFaults")

    @property
    def active(self) -> bool:
        return self.sensor.active or self.command.active


FAULT_TABLES = ("sensor", "command")


def fault_config_from_tables(data: dict[str, Any], source: str) -> FaultConfig:
    """A :class:`FaultConfig` from a file's ``[sensor]`` and ``[command]`` tables; ConfigError."""
    parts: dict[str, Any] = {}
    for name, cls in (("sensor", SensorFaults), ("command", CommandFaults)):
        if name in data:
            if not isinstance(data[name], dict):
                raise ConfigError(f"{source}: {name} must be a table")
            parts[name] = from_table(cls, data[name], source=source, section=name)
    return FaultConfig(**parts)


class SensorFaultInjector:
    """Corrupts the tared F_int samples at the admittance rate ``fs_hz`` (draws from ``rng``)."""

    def __init__(self, faults: SensorFaults, fs_hz: float, rng: np.random.Generator):
        self.f = faults
        self.dt = 1.0 / fs_hz
        self.rng = rng
        self.p_spike = 1.0 - np.exp(-faults.spike_rate_hz * self.dt)
        self.p_drop = 1.0 - np.exp(-faults.dropout_rate_hz * self.dt)
        self._last = 0.0
        self._hold = 0
        self.n_spikes = 0
        self.n_dropouts = 0

    def step(self, F: float, t: float) -> float:
        """The reading the controller sees for the true tared reading ``F`` [N] at ``t`` [s]."""
        f = self.f
        if t < f.onset_s:
            self._last = F
            return F
        if self._hold > 0:
            self._hold -= 1
            return self._last
        if self.p_drop and self.rng.random() < self.p_drop:
            self.n_dropouts += 1
            self._hold = f.dropout_hold_cycles - 1
            return self._last
        out = F + f.bias_N
        if f.noise_std_N:
            out += f.noise_std_N * self.rng.standard_normal()
        if self.p_spike and f.spike_amplitude_N and self.rng.random() < self.p_spike:
            self.n_spikes += 1
            out += f.spike_amplitude_N * (1.0 if self.rng.random() < 0.5 else -1.0)
        self._last = out
        return out


class CommandChannel:
    """The 1 kHz reference path to the JPC with latency, loss and jitter; it holds ``q0`` [rad]
    until the first packet arrives (draws from ``rng``)."""

    def __init__(self, faults: CommandFaults, q0: np.ndarray, rng: np.random.Generator):
        self.f = faults
        self.rng = rng
        self._held = np.array(q0, dtype=float)
        self._queue: deque[tuple[int, int, np.ndarray]] = deque()  # (arrival, sent, q_ref)
        self._tick = 0
        self._last_sent = -1
        self.n_lost = 0
        self.n_stale = 0

    def step(self, q_ref: np.ndarray, t: float) -> np.ndarray:
        """Send ``q_ref`` at time ``t`` [s]; returns the reference the JPC applies this tick."""
        f = self.f
        k = self._tick
        self._tick = k + 1
        if t < f.onset_s:
            self._held = np.array(q_ref, dtype=float)
            self._last_sent = k
            return self._held
        lost = f.loss_probability and self.rng.random() < f.loss_probability
        if lost:
            self.n_lost += 1
        else:
            jitter = int(self.rng.integers(0, f.jitter_ms + 1)) if f.jitter_ms else 0
            delay = f.latency_ms + jitter
            self._queue.append((k + delay, k, np.array(q_ref, dtype=float)))
        due = [p for p in self._queue if p[0] <= k]
        if due:
            self._queue = deque(p for p in self._queue if p[0] > k)
            newest = max(due, key=lambda p: p[1])
            self.n_stale += len(due) - 1
            if newest[1] > self._last_sent:
                self._held = newest[2]
                self._last_sent = newest[1]
            else:
                self.n_stale += 1
        return self._held
