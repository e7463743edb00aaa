"""The cobot model G(s) = V(s)/V_ref(s) = Σ k_i T_i(s) (paper eq. G = kT): the paper's, or one
read from ``identification.json``; coefficients in descending powers of s (docs/analysis.md)."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import control
import numpy as np

from cobot_drill import lti
from cobot_drill.analysis.errors import AnalysisError
from cobot_drill.config import load_toml
from cobot_drill.control.joint_dynamics import paper_joint_tfs
from cobot_drill.errors import ConfigError
from cobot_drill.resources import scenarios_dir

#: The file of the paper's published numbers (in ``scenarios/``).
PAPER_FILE = "paper"


def _paper_G() -> dict[str, float]:
    data = load_toml(scenarios_dir() / f"{PAPER_FILE}.toml")
    g = data.get("G")
    if not isinstance(g, dict):
        raise ConfigError(f"{scenarios_dir() / PAPER_FILE}.toml: missing table [G]")
    return g


def paper_weights() -> dict[int, float]:
    """The paper's k_i of G = Σ k_i T_i (paper eq. G = kT), from ``scenarios/paper.toml``."""
    return {int(k[1:]): float(v) for k, v in _paper_G().items() if k.startswith("k")}


def paper_phase_margin_deg() -> float:
    """The paper's phase margin of G [deg] (136), from ``scenarios/paper.toml``."""
    return float(_paper_G()["phase_margin_deg"])


def paper_joint_tf_coefficients() -> dict[int, tuple[tuple[float, ...], tuple[float, ...]]]:
    """The paper's T_i(s), joint -> (num, den), read from ``joint_dynamics.toml``."""
    return {j: (t.num, t.den) for j, t in paper_joint_tfs().items()}


def _poly(value: Any, field: str) -> tuple[float, ...]:
    """A polynomial from a list of finite numbers, leading zeros stripped."""
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence | np.ndarray):
        raise AnalysisError(f"{field} must be a list of numbers, got {value!r}")
    out = []
    for i, c in enumerate(value):
        if isinstance(c, bool) or not isinstance(c, (int, float, np.floating, np.integer)):
            raise AnalysisError(f"{field}[{i}] must be a number, got {c!r}")
        if not math.isfinite(float(c)):
            raise AnalysisError(f"{field}[{i}] = {c!r} is not finite")
        out.append(float(c))
    while out and out[0] == 0.0:
        out.pop(0)
    if not out:
        raise AnalysisError(f"{field} must hold at least one non-zero coefficient")
    return tuple(out)


@dataclasses.dataclass(frozen=True)
class Plant:
    """A stable, proper G(s) = num(s)/den(s), v_ref → v (else AnalysisError naming G.num, G.den).

    ``source``: "paper" or a file path; ``joints``: the T_i it was built from; ``k``: its weights;
    ``site``: the Jacobian point of the k_i ("paper_ref" for the paper's G, "tcp" the bit tip)."""

    num: tuple[float, ...]
    den: tuple[float, ...]
    source: str = "paper"
    joints: Mapping[int, tuple[tuple[float, ...], tuple[float, ...]]] = dataclasses.field(
        default_factory=dict
    )
    k: Mapping[int, float] = dataclasses.field(default_factory=dict)
    site: str = ""

    def __post_init__(self) -> None:
        num = _poly(self.num, "G.num")
        den = _poly(self.den, "G.den")
        object.__setattr__(self, "num", num)
        object.__setattr__(self, "den", den)
        if len(num) > len(den):
            raise AnalysisError(
                f"G.num has degree {len(num) - 1} > degree {len(den) - 1} of G.den: "
                "G must be proper"
            )
        if len(den) < 2:
            raise AnalysisError("G.den must have degree >= 1 (G needs at least one pole)")
        poles = self.poles()
        if np.any(poles.real >= 0.0):
            bad = ", ".join(f"{p:.4g}" for p in poles[poles.real >= 0.0])
            raise AnalysisError(
                f"G.den: G is not stable (poles with real part >= 0: {bad}); the analysis needs a "
                "stable cobot model"
            )

    def poles(self) -> np.ndarray:
        """Poles of G [rad/s]."""
        return np.roots(self.den)

    def zeros(self) -> np.ndarray:
        """Zeros of G [rad/s]."""
        return np.roots(self.num)

    def response(self, w_rad_s: np.ndarray | float) -> np.ndarray:
        """G(jω) at angular frequencies ``w_rad_s`` [rad/s] (any shape)."""
        return lti.freqresp(self.tf(), np.asarray(w_rad_s, dtype=float) / (2 * np.pi))

    def freqresp(self, f_hz: np.ndarray | float) -> np.ndarray:
        """G(j2πf) at frequencies ``f_hz`` [Hz] (any shape)."""
        return lti.freqresp(self.tf(), f_hz)

    def tf(self) -> control.TransferFunction:
        return lti.tf(self.num, self.den)

    def margins(self) -> lti.Margins:
        """Gain and phase margins of G as an open loop (python-control, :func:`lti.margins`)."""
        return lti.margins(self.tf())

    def phase_margin_deg(self) -> float:
        """Phase margin of G [deg] (the paper's 136°); AnalysisError if |G(jω)| never crosses 1."""
        pm = self.margins().phase_margin_deg
        if not math.isfinite(pm):
            raise AnalysisError("G has no gain crossover (|G(jω)| never equals 1): no phase margin")
        return float(pm)


def combine_joints(
    joints: Mapping[int, tuple[Sequence[float], Sequence[float]]], k: Mapping[int, float]
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(num, den) of G = Σ k_i T_i over the joints in ``k`` (paper eq. G = kT)."""
    num = np.zeros(1)
    den = np.ones(1)
    for i in sorted(k):
        n_i, d_i = (np.asarray(p, dtype=float) for p in joints[i])
        num = np.polyadd(np.polymul(num, d_i), k[i] * np.polymul(n_i, den))
        den = np.polymul(den, d_i)
    return tuple(num.tolist()), tuple(den.tolist())


def paper_plant() -> Plant:
    """The paper's G = −0.1896 T_2 + 1.6550 T_4 − 0.4654 T_6 (6 poles, 5 zeros)."""
    joints, k = paper_joint_tf_coefficients(), paper_weights()
    num, den = combine_joints(joints, k)
    return Plant(num=num, den=den, source="paper", joints=joints, k=k, site="paper_ref")


def _joint_entries(data: dict[str, Any]) -> dict[str, Any]:
    if "joints" in data:
        joints = data["joints"]
        if not isinstance(joints, dict):
            raise AnalysisError("joints must be an object {joint number: {num, den}}")
        return joints
    return {key: val for key, val in data.items() if key.isdigit() and isinstance(val, dict)}


def _joint_number(key: str, field: str) -> int:
    """A joint key ("2", "4", ...) as an integer, or an AnalysisError."""
    try:
        return int(key)
    except (TypeError, ValueError):
        raise AnalysisError(f"{field} key {key!r} is not a joint number (use 1, 2, ...)") from None


#: A servo follows a constant reference: the static gain of G and of each T_i read from a file
#: must lie here (the paper's G: 0.955); anything else is a wrong file, not a cobot.
SERVO_DC_GAIN = (0.5, 2.0)


def check_servo(what: str, num: Sequence[float], den: Sequence[float], max_order: int = 12) -> None:
    """AnalysisError naming ``what`` unless num/den is finite, proper, of order 1..max_order and
    of static gain within :data:`SERVO_DC_GAIN` (a servo)."""
    num = [float(c) for c in num]
    den = [float(c) for c in den]
    if not all(math.isfinite(c) for c in (*num, *den)):
        raise AnalysisError(f"{what}: coefficients must be finite")
    if len(num) > len(den):
        raise AnalysisError(
            f"{what}: numerator order {len(num) - 1} > denominator order {len(den) - 1} (a "
            "servo's transfer function is proper)"
        )
    if not 1 <= len(den) - 1 <= max_order:
        raise AnalysisError(f"{what}: order {len(den) - 1} is outside [1, {max_order}]")
    k0 = num[-1] / den[-1] if den[-1] != 0.0 else math.inf
    lo, hi = SERVO_DC_GAIN
    if not (math.isfinite(k0) and lo <= k0 <= hi):
        raise AnalysisError(
            f"{what}: static gain {k0:.4g} is outside [{lo:g}, {hi:g}] (a servo follows a constant "
            "reference: about 1)"
        )


def check_plant(plant: Plant) -> Plant:
    """``plant`` after :func:`check_servo` of G and of each T_i (order <= 4)."""
    check_servo(f"{plant.source}: G", plant.num, plant.den)
    for j, (num, den) in sorted(plant.joints.items()):
        check_servo(f"{plant.source}: T_{j}", num, den, max_order=4)
    return plant


def load_plant(path: str | Path) -> Plant:
    """G from an ``identification.json`` (docs/analysis.md); AnalysisError naming the file."""
    p = Path(path)
    if not p.is_file():
        raise AnalysisError(f"identification file not found: {p}")
    try:
        return _plant_of(p)
    except AnalysisError as exc:
        raise AnalysisError(f"{p}: {exc}") from None


def _plant_of(p: Path) -> Plant:
    """:func:`load_plant`'s reading and checks; the errors name the field, the caller the file."""
    try:
        data = json.loads(p.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise AnalysisError(f"not valid JSON: {exc}") from None
    if not isinstance(data, dict):
        raise AnalysisError('the top level must be an object holding "G"')
    g = data.get("G")
    if not isinstance(g, dict):
        raise AnalysisError('missing field "G" (an object with "num" and "den")')
    for key in ("num", "den"):
        if key not in g:
            raise AnalysisError(f"missing field G.{key}")
    joints: dict[int, tuple[tuple[float, ...], tuple[float, ...]]] = {}
    for key, entry in _joint_entries(data).items():
        if not isinstance(entry, dict) or "num" not in entry or "den" not in entry:
            raise AnalysisError(f'joint {key} must hold "num" and "den"')
        tf = (_poly(entry["num"], f"joint {key}: num"), _poly(entry["den"], f"joint {key}: den"))
        check_servo(f"T_{key}", *tf, max_order=4)
        joints[_joint_number(key, "joint")] = tf
    k: dict[int, float] = {}
    if "k" in g:
        if not isinstance(g["k"], dict):
            raise AnalysisError("G.k must be an object {joint number: weight}")
        for key, val in g["k"].items():
            if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
                raise AnalysisError(f"G.k.{key} must be a finite number, got {val!r}")
            k[_joint_number(key, "G.k")] = float(val)
    site = g.get("site", "")
    if not isinstance(site, str):
        raise AnalysisError(f"G.site must be a site name (e.g. 'tcp'), got {site!r}")
    plant = Plant(num=g["num"], den=g["den"], source=str(p), joints=joints, k=k, site=site)
    if k and all(i in joints for i in k):
        num, den = combine_joints(joints, k)
        w = 2 * np.pi * np.logspace(-2, 2, 200)
        ref = lti.evaluate(lti.tf(num, den), 1j * w)
        err = np.max(np.abs(plant.response(w) - ref) / np.maximum(np.abs(ref), 1e-12))
        if err > 1e-3:
            raise AnalysisError(
                f"G.num/G.den disagree with Σ k_i T_i of the joints (relative error {err:.3g})"
            )
    check_servo("G", plant.num, plant.den)
    return plant


def plant_from_spec(spec: str | Path) -> Plant:
    """``"paper"`` → :func:`paper_plant`; anything else is a path for :func:`load_plant`."""
    if str(spec) == "paper":
        return paper_plant()
    return load_plant(spec)
