"""The joints' reference dynamics T_i(s) = θ_i/θ_i^ref (paper eq. for T2, T4, T6, stored only in
``scenarios/joint_dynamics.toml``; the other joints assumed) and the servo gains (docs/jpc.md)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from cobot_drill import lti
from cobot_drill.config import (
    Checked,
    check_params,
    from_table,
    load_toml,
    param,
    require_tables,
    toml_source,
)
from cobot_drill.errors import ConfigError
from cobot_drill.resources import scenarios_dir

#: Default file of the iiwa's per-joint reference dynamics (in ``scenarios/``).
JOINT_DYNAMICS_FILE = "joint_dynamics"

#: Sources a joint's T_i may state.
TF_SOURCES = ("paper", "assumed", "identified")


@dataclasses.dataclass(frozen=True)
class JointTF:
    """One joint's target T_i(s) = (b1 s + b0)/(s² + a1 s + a0) [1/s, 1/s², 1/s, 1/s²]; ``source``
    "paper" (its identification), "assumed" or "identified" (by this project's sweep)."""

    b1: float = param(lo=0.0, hi=1e4, unit="1/s")
    b0: float = param(lo=0.0, hi=1e6, lo_open=True, unit="1/s^2")
    a1: float = param(lo=0.0, hi=1e4, lo_open=True, unit="1/s")
    a0: float = param(lo=0.0, hi=1e6, lo_open=True, unit="1/s^2")
    source: str = param("assumed", choices=TF_SOURCES)

    def __post_init__(self) -> None:
        check_params(self)
        if not 0.9 <= self.dc_gain <= 1.1:
            raise ConfigError(
                f"T(0) = b0/a0 = {self.dc_gain:.4f} is not a position controller's DC gain; "
                "keep b0/a0 within [0.9, 1.1]"
            )

    @property
    def num(self) -> tuple[float, float]:
        """Numerator coefficients ``[b1, b0]`` (descending powers of s)."""
        return (self.b1, self.b0)

    @property
    def den(self) -> tuple[float, float, float]:
        """Denominator coefficients ``[1, a1, a0]``."""
        return (1.0, self.a1, self.a0)

    @property
    def tf(self) -> lti.TransferFunction:
        """T_i as a python-control transfer function."""
        return lti.tf(self.num, self.den)

    @property
    def dc_gain(self) -> float:
        return self.b0 / self.a0

    @property
    def omega_n(self) -> float:
        """Natural frequency of the poles [rad/s]."""
        return float(np.sqrt(self.a0))

    @property
    def zeta(self) -> float:
        """Damping ratio of the poles [-]."""
        return self.a1 / (2.0 * np.sqrt(self.a0))

    def freqresp(self, f_hz: np.ndarray | float) -> np.ndarray:
        """Complex T(j2πf)."""
        return lti.freqresp(self.tf, f_hz)

    def scaled_bandwidth(self, factor: float) -> JointTF:
        """The same shape at ``factor`` times the bandwidth: T(s/factor) (source "assumed")."""
        f = float(factor)
        return JointTF(b1=self.b1 * f, b0=self.b0 * f * f, a1=self.a1 * f, a0=self.a0 * f * f)


@dataclasses.dataclass(frozen=True)
class ServoGains(Checked):
    """Rigid joints' computed-torque servo, bandwidth ``omega`` [rad/s] and damping ratio ``zeta``:
    Kp = omega², Kd = 2·zeta·omega (elastic joints have their own gains, docs/jpc.md)."""

    omega: float = param(300.0, lo=10.0, hi=1000.0, unit="rad/s")
    zeta: float = param(1.0, lo=0.3, hi=2.0)

    @property
    def kp(self) -> float:
        """Position gain [1/s²]."""
        return self.omega**2

    @property
    def kd(self) -> float:
        """Velocity gain [1/s]."""
        return 2.0 * self.zeta * self.omega


@dataclasses.dataclass(frozen=True)
class JointDynamics:
    """An arm's T_1..T_n (``joints``, in joint order) and the servo gains."""

    joints: tuple[JointTF, ...]
    servo: ServoGains = dataclasses.field(default_factory=ServoGains)

    def __post_init__(self) -> None:
        if not self.joints or not all(isinstance(j, JointTF) for j in self.joints):
            raise ConfigError("JointDynamics needs one JointTF per joint")

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    tfs = property(lambda self: self.joints, doc="T_1..T_n in joint order")

    def tf(self, joint: int) -> JointTF:
        """T_i of joint number ``joint`` (1..n)."""
        if joint not in range(1, self.n_joints + 1):
            raise ConfigError(f"unknown joint {joint!r}; valid joints: 1..{self.n_joints}")
        return self.joints[joint - 1]


def load_joint_dynamics(path: str | Path | None = None, n_joints: int = 7) -> JointDynamics:
    """``[j1]`` .. ``[jN]`` (N = ``n_joints``) and an optional ``[servo]`` of ``path`` (default
    ``scenarios/joint_dynamics``); ``base = "<name>"`` takes a file of ``scenarios/`` whose
    tables this file's replace whole (one level). ConfigError (naming the file, table and key):
    a missing file, an unknown or missing table or key, a non-finite, non-positive or unstable
    coefficient, a base that is missing or has a base itself."""
    name = JOINT_DYNAMICS_FILE if path is None else path
    data = dict(load_toml(name))
    source = toml_source(name)
    tables = tuple(f"j{i}" for i in range(1, n_joints + 1))
    if "base" in data:
        base = data.pop("base")
        if not isinstance(base, str) or not base or base.endswith(".toml"):
            raise ConfigError(f"{source}: base = {base!r} must name a file in scenarios/")
        base_path = scenarios_dir() / f"{base}.toml"
        base_data = load_toml(base_path)
        if "base" in base_data:
            raise ConfigError(f"{source}: base {base!r} has a base itself; one level only")
        require_tables(base_data, source=toml_source(base_path), allowed=(*tables, "servo"))
        data = {**base_data, **data}
    require_tables(data, source=source, allowed=(*tables, "servo"), required=tables)
    joints = tuple(from_table(JointTF, data[t], source=source, section=t) for t in tables)
    servo = from_table(ServoGains, data.get("servo", {}), source=source, section="servo")
    return JointDynamics(joints=joints, servo=servo)


def paper_joint_tfs() -> dict[int, JointTF]:
    """The paper's T2, T4, T6 from the package's ``joint_dynamics.toml`` (their one place);
    ConfigError if it no longer marks them source = "paper"."""
    dyn = load_joint_dynamics(scenarios_dir() / f"{JOINT_DYNAMICS_FILE}.toml")
    out = {j: dyn.tf(j) for j in (2, 4, 6)}
    bad = [j for j, t in out.items() if t.source != "paper"]
    if bad:
        raise ConfigError(
            f"{scenarios_dir() / JOINT_DYNAMICS_FILE}.toml: joints {bad} are not marked "
            "source = \"paper\"; the paper's T2, T4, T6 must stay in the package's file"
        )
    return out
