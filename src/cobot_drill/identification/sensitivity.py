"""How the lowest robustly stable b (m = 20, 50 kg; corners (0, 0), (5, 41)) depends on the
joints' physics and the tool's mass, one assumption at a time (docs/identification.md)."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from cobot_drill.analysis.loop import Corner
from cobot_drill.identification.plant import episode_loop_at
from cobot_drill.model.robots import RobotSpec, VariantSpec, build_robot, load_robot_spec

#: The masses and corners of the study.
MASSES_KG = (20.0, 50.0)
CORNERS = (Corner(0.0, 0.0), Corner(5.0, 41.0))
#: Joint-stiffness scales of the sourced values (5000/2500 N·m/rad: 2000-15000 on J1-J5).
STIFFNESS_SCALES = (0.4, 0.6, 0.8, 1.0, 1.5, 2.0, 3.0)
#: Joint-damping scales of the assumed values (ζ = 0.1 of the motor-link mode: 0.05-0.3).
DAMPING_SCALES = (0.5, 1.0, 2.0, 3.0)
#: Tool mass beyond the sensor, added to the drill [kg] (the tool has 2.15 kg).
TOOL_EXTRA_KG = (-1.0, 0.0, 1.0, 2.0, 3.0)


def b_min_row(spec: RobotSpec, k_eq: float = 17000.0) -> dict[str, float]:
    """b_min [N·s/m] at each (m, corner) of the study (NaN: none below 5000 N·s/m), of the loop
    as the contact episodes run it at θ_nom and ``k_eq`` [N/m]."""
    loop = episode_loop_at(build_robot(spec), k_eq=k_eq, label=spec.name)
    out = {}
    for m in MASSES_KG:
        for c in CORNERS:
            b = loop.lowest_stable_b(m, (c,), k_eq)
            out[study_key(m, c)] = math.nan if b is None else float(b)
    return out


def study_key(m: float, c: Corner) -> str:
    """The row key of mass ``m`` [kg] and corner ``c``."""
    return f"m={m:g}, corner=({c.m_eq:g},{c.b_eq:g})"


def _physics(spec: RobotSpec, **changes) -> RobotSpec:
    return dataclasses.replace(spec, physics=spec.physics.replaced(**changes))


def stiffness_variant(spec: RobotSpec, scale: float) -> RobotSpec:
    """``spec`` with the joints' stiffness scaled by ``scale``, the damping by √scale."""
    p = spec.physics
    k = np.array(p.stiffness_N_m_per_rad) * scale
    d = np.array(p.damping_N_m_s_per_rad) * math.sqrt(scale)
    return _physics(spec, stiffness_N_m_per_rad=k, damping_N_m_s_per_rad=d)


def damping_variant(spec: RobotSpec, scale: float) -> RobotSpec:
    """``spec`` with every joint's damping scaled by ``scale`` (the stiffness kept)."""
    d = np.array(spec.physics.damping_N_m_s_per_rad)
    return _physics(spec, damping_N_m_s_per_rad=d * scale)


def tool_variant(spec: RobotSpec, extra_kg: float) -> RobotSpec:
    """``spec`` with ``extra_kg`` added to the drill (simulation and controller)."""
    v = spec.variant or VariantSpec()
    return dataclasses.replace(spec, variant=dataclasses.replace(v, tool_extra_kg=extra_kg))


def assumption_variants(spec: RobotSpec) -> list[tuple[str, RobotSpec]]:
    """One assumption changed at a time, from the physical definition ``spec``."""
    p = spec.physics
    d = np.array(p.damping_N_m_s_per_rad)
    return [
        ("sourced values", spec),
        ("ideal joints (today's default)", dataclasses.replace(spec, physics=None)),
        ("no friction", _physics(spec, friction=False)),
        ("Coulomb x3", _physics(spec, coulomb_N_m=np.array(p.coulomb_N_m) * 3.0)),
        ("armature x0.3", _physics(spec, armature_kg_m2=np.array(p.armature_kg_m2) * 0.3)),
        ("armature x1.8", _physics(spec, armature_kg_m2=np.array(p.armature_kg_m2) * 1.8)),
        ("rigid joints (friction, armature)", _physics(spec, elasticity=False)),
        ("joint damping x0.5", _physics(spec, damping_N_m_s_per_rad=d * 0.5)),
        ("joint damping x3", _physics(spec, damping_N_m_s_per_rad=d * 3.0)),
    ]


@dataclasses.dataclass(frozen=True)
class Sensitivity:
    """The study's rows of b_min [N·s/m] per :func:`study_key`: ``stiffness``, ``damping``
    (scale, J2's value, row); ``tool``, ``tool_ideal`` (extra kg, tool mass beyond the sensor
    [kg], row); ``assumptions``, ``servo`` (label, row)."""

    robot: str
    stiffness: tuple
    tool: tuple
    tool_ideal: tuple
    assumptions: tuple
    servo: tuple
    damping: tuple = ()

    def to_dict(self) -> dict:
        return {
            "robot": self.robot, "k_eq_N_per_m": 17000.0,
            "stiffness": [{"scale": s, "K_j2_N_m_per_rad": k, "b_min": r}
                          for s, k, r in self.stiffness],
            "tool_mass": [{"extra_kg": e, "beyond_sensor_kg": m, "b_min": r}
                          for e, m, r in self.tool],
            "tool_mass_ideal_joints": [{"extra_kg": e, "beyond_sensor_kg": m, "b_min": r}
                                       for e, m, r in self.tool_ideal],
            "assumptions": [{"change": lab, "b_min": r} for lab, r in self.assumptions],
            "servo": [{"servo": lab, "b_min": r} for lab, r in self.servo],
            "damping": [{"scale": s, "D_j2_N_m_s_per_rad": d, "b_min": r}
                        for s, d, r in self.damping],
        }  # fmt: skip


def run_sensitivity(
    robot: str = "iiwa7_physical",
    scales: Sequence[float] = STIFFNESS_SCALES,
    tool_extra_kg: Sequence[float] = TOOL_EXTRA_KG,
    assumptions: bool = True,
    damping_scales: Sequence[float] = DAMPING_SCALES,
) -> Sensitivity:
    """The study (docs/identification.md) for the physical definition ``robot``: ``scales`` and
    ``damping_scales`` of the sourced values, ``tool_extra_kg`` [kg] added to the drill, with
    ``assumptions`` one assumption changed at a time; ValueError without [joint_physics]."""
    spec = load_robot_spec(robot)
    if spec.physics is None:
        raise ValueError(f"robot {robot!r} has no [joint_physics] to vary")
    k2 = spec.physics.stiffness_N_m_per_rad[1]
    d2 = spec.physics.damping_N_m_s_per_rad[1]
    ideal = dataclasses.replace(spec, physics=None)
    tool_base = 2.15

    def rows(values, variant, base, value):  # (v, its value, the row) per value v
        return tuple((float(v), value(v), b_min_row(variant(base, v))) for v in values)

    stiff = rows(scales, stiffness_variant, spec, lambda s: float(k2 * s))
    damp = rows(damping_scales, damping_variant, spec, lambda s: float(d2 * s))
    tool = rows(tool_extra_kg, tool_variant, spec, lambda e: tool_base + e)
    tool_ideal = rows(tool_extra_kg, tool_variant, ideal, lambda e: tool_base + e)
    variants = assumption_variants(spec)[: None if assumptions else 2]
    changes = tuple((lab, b_min_row(s)) for lab, s in variants)
    return Sensitivity(robot, stiff, tool, tool_ideal, changes, (), damp)


def sensitivity_rows(sens: Sensitivity) -> tuple[tuple[str, ...], tuple[tuple[str, ...], ...]]:
    """(header, rows) of the study's table: b_min [N·s/m] per (m, corner) for every variant."""
    keys = [study_key(m, c) for m in MASSES_KG for c in CORNERS]
    labelled = [(f"K x{s:g} (J2 {k:.0f} N·m/rad)", r) for s, k, r in sens.stiffness]
    labelled += [(f"D x{s:g} (J2 {d:.3g} N·m·s/rad)", r) for s, d, r in sens.damping]
    labelled += [(f"tool {mt:.2f} kg beyond the sensor", r) for _, mt, r in sens.tool]
    labelled += [(f"ideal joints, tool {mt:.2f} kg", r) for _, mt, r in sens.tool_ideal]
    labelled += list(sens.assumptions) + list(sens.servo)
    rows = tuple((lab, *(b_min_cell(r[k]) for k in keys)) for lab, r in labelled)
    return ("variant", *keys), rows


def b_min_cell(b: float) -> str:
    """A b_min [N·s/m] for a table (NaN: none below 5000 N·s/m)."""
    return "none ≤ 5000" if math.isnan(b) else f"{b:.0f}"


def sensitivity_table(sens: Sensitivity) -> str:
    """A markdown table: b_min per (m, corner) for every variant of the study."""
    header, rows = sensitivity_rows(sens)
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def plot_sensitivity(sens: Sensitivity, path: Path) -> None:
    """b_min against joint stiffness, joint damping and tool mass, a line per (m, corner)."""
    fig, (ax1, ax3, ax2) = plt.subplots(1, 3, figsize=(15, 4.2))
    keys = [(m, c) for m in MASSES_KG for c in CORNERS]
    for i, (m, c) in enumerate(keys):
        k = study_key(m, c)
        col = f"C{i}"
        ax1.plot([s[1] for s in sens.stiffness], [s[2][k] for s in sens.stiffness], "o-",
                 color=col, label=k)  # fmt: skip
        ax2.plot([t[1] for t in sens.tool], [t[2][k] for t in sens.tool], "o-", color=col, label=k)
        ax3.plot([d[1] for d in sens.damping], [d[2][k] for d in sens.damping], "o-", color=col)
        ax2.plot([t[1] for t in sens.tool_ideal], [t[2][k] for t in sens.tool_ideal], "s--",
                 color=col, alpha=0.6)  # fmt: skip
    ax1.set(xscale="log", xlabel="joint stiffness of J1-J5 [N·m/rad] (J6-J7: half)")
    ax2.set_xlabel("tool mass beyond the F_int sensor [kg] (dashed: ideal joints)")
    ax3.set_xlabel("joint damping of J1-J2 [N·m·s/rad] (the others in proportion)")
    for ax in (ax1, ax3, ax2):
        ax.set_ylabel("lowest stable b at k_eq = 17000 N/m [N·s/m]")
        ax.grid(True, which="both", alpha=0.3)
    ax1.legend(fontsize=7)
    ax1.set_title(f"{sens.robot}: b_min vs joint stiffness", fontsize=9)
    ax3.set_title("b_min vs joint damping (stiffness kept)", fontsize=9)
    ax2.set_title("b_min vs tool mass beyond the sensor", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_sensitivity(sens: Sensitivity, folder: Path) -> None:
    """Write ``sensitivity.json``, ``.png`` and ``.md`` into ``folder`` (created if missing)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "sensitivity.json").write_text(json.dumps(sens.to_dict(), indent=1))
    plot_sensitivity(sens, folder / "sensitivity.png")
    (folder / "sensitivity.md").write_text(sensitivity_table(sens) + "\n")
