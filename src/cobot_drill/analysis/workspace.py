"""k_i, G and the robust region along the drilling axis at every pose of the task (drive path,
holes, a grid of start poses). docs/analysis.md, "The task's workspace"."""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Callable, Sequence

import numpy as np
from matplotlib.figure import Figure

from cobot_drill.analysis.figures import label_pair_axes
from cobot_drill.analysis.loop import Corner
from cobot_drill.analysis.models import LoopModel
from cobot_drill.analysis.plant import Plant, combine_joints
from cobot_drill.analysis.settings import Bounds
from cobot_drill.analysis.stability import corners_from_bounds, lowest_stable_on_grid
from cobot_drill.constants import DRIVE_DISTANCE_M
from cobot_drill.control.joint_dynamics import JointDynamics
from cobot_drill.errors import KinematicsError
from cobot_drill.model.kinematics import Kinematics
from cobot_drill.model.robot import RobotModel
from cobot_drill.run.outputs import to_jsonable

#: The board's hole locations along base y [m] (drilling_scene.xml).
HOLE_Y_M = (-0.15, -0.05, 0.05, 0.15)
#: Grid of start poses: tip offsets from its θ_nom position [m].
GRID_DX_M = (-0.095, -0.05, 0.0, 0.03)
GRID_DY_M = (-0.15, 0.0, 0.15)
GRID_DZ_M = (-0.05, 0.0, 0.05)
#: Drive path: tip offsets along the axis [m] from the start to the board.
DRIVE_DX_M = (-DRIVE_DISTANCE_M, -0.07, -0.045, -0.02, 0.0)
#: Joint-limit margin below which a pose is dropped [rad].
LIMIT_MARGIN_RAD = 0.1


@dataclasses.dataclass(frozen=True, eq=False)
class TaskPose:
    """One pose: kind "drive", "hole" or "grid"; offset_m the tip's from θ_nom (base axes)."""

    label: str
    kind: str
    offset_m: tuple[float, float, float]
    q: np.ndarray


def _offsets() -> list[tuple[str, str, tuple[float, float, float]]]:
    out = [("drive", f"drive {1000 * dx:+.0f} mm", (dx, 0.0, 0.0)) for dx in DRIVE_DX_M]
    out += [("hole", f"hole y={y:+.2f}", (0.0, y, 0.0)) for y in HOLE_Y_M]
    for dx, dy, dz in itertools.product(GRID_DX_M, GRID_DY_M, GRID_DZ_M):
        if dy != 0.0 or dz != 0.0:  # dy = dz = 0: on the drive path
            label = f"grid dx={1000 * dx:+.0f} dy={1000 * dy:+.0f} dz={1000 * dz:+.0f} mm"
            out.append(("grid", label, (dx, dy, dz)))
    return out


def task_poses(
    robot: RobotModel, offsets: Sequence[tuple[str, str, tuple[float, float, float]]] | None = None
) -> tuple[list[TaskPose], list[tuple[str, str]]]:
    """(poses, dropped (label, reason)) by IK from θ_nom, tool orientation held."""
    kin = Kinematics(robot)
    p_nom, R = kin.fk(robot.q_nom, robot.tcp_site)
    poses, dropped = [], []
    for kind, label, off in offsets if offsets is not None else _offsets():
        target = p_nom + np.asarray(off, dtype=float)
        try:
            q = kin.ik(target, R, robot.q_nom, robot.tcp_site)
        except KinematicsError as exc:
            dropped.append((label, f"unreachable: {exc}"))
            continue
        margin = float(np.min(np.minimum(q - robot.q_lower, robot.q_upper - q)))
        if margin < LIMIT_MARGIN_RAD:
            dropped.append((label, f"within {margin:.3f} rad of a joint limit"))
            continue
        poses.append(TaskPose(label, kind, tuple(float(x) for x in off), q))
    return poses, dropped


@dataclasses.dataclass(frozen=True)
class PoseTerms:
    """k_i at the tool point and at the reference site, G_tip = Σ k_i T_i at the tool point and its
    phase margin and gain crossover, at one pose."""

    k_tip: tuple[float, ...]
    k_paper: tuple[float, ...]
    G_tip: Plant
    phase_margin_deg: float
    crossover_rad_s: float


def pose_terms(robot: RobotModel, dynamics: JointDynamics, q: np.ndarray) -> PoseTerms:
    kin = Kinematics(robot)
    a = robot.drilling_axis
    k_tip = kin.jacobian_coefficients(q, site=robot.tcp_site, axis=a)
    k_ref = kin.jacobian_coefficients(q, site=robot.ref_site, axis=a)
    joints = {j: (dynamics.tf(j).num, dynamics.tf(j).den)
              for j in range(1, robot.n_joints + 1) if abs(k_tip[j - 1]) > 1e-9}  # fmt: skip
    k = {j: float(k_tip[j - 1]) for j in joints}
    num, den = combine_joints(joints, k)
    G = Plant(num=num, den=den, source=f"{robot.name}: configured T_i", joints=joints, k=k,
              site=robot.tcp_site)  # fmt: skip
    mg = G.margins()
    w_c = float(2 * math.pi * mg.gain_crossover_hz)
    return PoseTerms(
        tuple(map(float, k_tip)), tuple(map(float, k_ref)), G, float(mg.phase_margin_deg), w_c
    )


@dataclasses.dataclass(frozen=True, eq=False)
class WorkspaceMap:
    """The robust region over the task: ``b_min`` (n_pose, n_mass) per pose [N·s/m] (NaN: none on
    the grid), ``robust`` (n_pose, n_m, n_b) at every corner and k_eq."""

    poses: tuple[TaskPose, ...]
    terms: tuple[PoseTerms, ...]
    masses: np.ndarray
    b_min: np.ndarray
    m_grid: np.ndarray
    b_grid: np.ndarray
    robust: np.ndarray
    k_eq: tuple[float, ...]

    @property
    def robust_everywhere(self) -> np.ndarray:
        """(n_m, n_b) the pairs robustly stable at every pose of the task."""
        return np.all(self.robust, axis=0)

    def b_min_everywhere(self) -> np.ndarray:
        """(n_m,) the lowest b of the grid robustly stable at every pose (NaN: none)."""
        return lowest_stable_on_grid(self.robust_everywhere, self.b_grid)

    def b_min_over_task(self) -> np.ndarray:
        """(n_mass,) the lowest b [N·s/m] robustly stable at every pose at each of ``masses``: the
        largest per-pose b_min (exact, not the grid's; NaN: none at some pose)."""
        return np.max(self.b_min, axis=0)

    def worst_pose(self, mass_index: int) -> TaskPose:
        """The pose with the highest b_min at ``masses[mass_index]`` (the least favourable)."""
        col = np.where(np.isfinite(self.b_min[:, mass_index]), self.b_min[:, mass_index], np.inf)
        return self.poses[int(np.argmax(col))]

    def to_dict(self) -> dict:
        def by_mass(b_min: np.ndarray) -> dict[str, float | None]:
            return dict(zip((f"{m:g}" for m in self.masses), to_jsonable(b_min), strict=True))

        return {
            "k_eq_N_per_m": list(self.k_eq),
            "masses_kg": self.masses.tolist(),
            "poses": [{"label": p.label, "kind": p.kind, "tip_offset_m": list(p.offset_m),
                       "q_rad": p.q.tolist(), "k_tip": list(t.k_tip),
                       "k_paper_ref": list(t.k_paper),
                       "G_tip": {"num": list(t.G_tip.num), "den": list(t.G_tip.den)},
                       "phase_margin_deg": t.phase_margin_deg,
                       "crossover_rad_s": t.crossover_rad_s, "robust_b_min_N_s_per_m": by_mass(bm)}
                      for p, t, bm in zip(self.poses, self.terms, self.b_min, strict=True)],
            "grid": {"m_kg": self.m_grid.tolist(), "b_N_s_per_m": self.b_grid.tolist()},
            "robust_at_every_pose": self.robust_everywhere.tolist(),
            "robust_b_min_at_every_pose_N_s_per_m": to_jsonable(self.b_min_everywhere()),
            "robust_b_min_over_task_N_s_per_m": by_mass(self.b_min_over_task()),
        }  # fmt: skip


def robust_corners(bounds: Bounds | None = None) -> tuple[tuple[Corner, ...], tuple[float, ...]]:
    """The paper's 4 corners (m_eq, b_eq) and its 2 stiffness bounds k_eq."""
    bounds = bounds or Bounds()
    return corners_from_bounds(bounds), (bounds.k_eq_min, bounds.k_eq_max)


def workspace_map(
    poses: Sequence[TaskPose],
    terms: Sequence[PoseTerms],
    loop_at: Callable[[TaskPose, float], LoopModel],
    masses: Sequence[float] = (20.0, 50.0),
    m_grid: np.ndarray | None = None,
    b_grid: np.ndarray | None = None,
    bounds: Bounds | None = None,
    progress: Callable[[str], None] | None = None,
) -> WorkspaceMap:
    """The robust region over the task (docs/analysis.md); ``loop_at(pose, k_eq)`` the robot's loop
    model as simulated; ``bounds`` default the paper's."""
    corners, k_eqs = robust_corners(bounds)
    m_grid = np.linspace(2.0, 60.0, 30) if m_grid is None else np.asarray(m_grid, dtype=float)
    b_grid = np.geomspace(20.0, 5000.0, 60) if b_grid is None else np.asarray(b_grid)
    masses = np.asarray(masses, dtype=float)
    robust = np.ones((len(poses), m_grid.size, b_grid.size), dtype=bool)
    b_min = np.full((len(poses), masses.size), np.nan)
    for i, pose in enumerate(poses):
        loops = {k: loop_at(pose, k) for k in k_eqs}
        for k, lm in loops.items():
            for c in corners:
                robust[i] &= _stable_grid(lm, m_grid, b_grid, c, k)
        for j, m in enumerate(masses):
            vals = [lm.lowest_stable_b(float(m), corners, k) for k, lm in loops.items()]
            b_min[i, j] = np.nan if None in vals else max(vals)
        if progress is not None:
            progress(f"{i + 1}/{len(poses)} poses: {pose.label}")
    return WorkspaceMap(tuple(poses), tuple(terms), masses, b_min, m_grid, b_grid, robust,
                        tuple(k_eqs))  # fmt: skip


def select_poses(poses: Sequence[TaskPose], labels: Sequence[str]) -> list[TaskPose]:
    """The poses of ``labels`` in their order; KinematicsError naming the valid ones otherwise."""
    by_label = {p.label: p for p in poses}
    bad = [lab for lab in labels if lab not in by_label]
    if bad:
        raise KinematicsError(f"unknown task pose(s) {bad}; the poses: {sorted(by_label)}")
    return [by_label[lab] for lab in labels]


def robust_at_poses(
    poses: Sequence[TaskPose],
    loop_at: Callable[[TaskPose, float], LoopModel],
    m: float,
    b: float,
    bounds: Bounds | None = None,
) -> list[bool]:
    """Whether (m [kg], b [N·s/m]) is robustly stable at each pose (corners × k_eq bounds)."""
    corners, k_eqs = robust_corners(bounds)
    return [all(loop_at(p, k).stable(float(m), float(b), c, k) for k in k_eqs for c in corners)
            for p in poses]  # fmt: skip


def plot_workspace(wmap: WorkspaceMap, path, title: str) -> None:
    """k_i per pose, the per-pose robust b_min, the robust region over the task."""
    fig = Figure(figsize=(16, 4.6))
    a1, a2, a3 = fig.subplots(1, 3)
    idx = np.arange(len(wmap.poses))
    k = np.array([t.k_tip for t in wmap.terms])
    for j in range(k.shape[1]):
        if np.max(np.abs(k[:, j])) > 1e-3:
            a1.plot(idx, k[:, j], "o-", ms=3, label=f"k{j + 1}")
    shade = {"drive": "0.93", "hole": "0.85", "grid": "1.0"}
    for x, p in zip(idx, wmap.poses, strict=True):
        a1.axvspan(x - 0.5, x + 0.5, color=shade[p.kind], lw=0)
    a1.set_xlabel("pose (shaded: drive path, darker: holes, white: grid)")
    a1.set_ylabel("k_i at the tip along the axis [-]")
    a1.legend(fontsize=7)
    for j, m in enumerate(wmap.masses):
        col = wmap.b_min[:, j]
        worst = ""
        if np.isfinite(col).any():  # the least favourable pose, named and ringed
            i = int(np.nanargmax(col))
            worst = f" (worst: {i}, {wmap.poses[i].label})"
            a2.plot(i, col[i], "o", ms=9, mfc="none", color=f"C{j}")
        a2.plot(idx, col, "o-", ms=3, color=f"C{j}", label=f"m = {m:g} kg{worst}")
    nom = [i for i, p in enumerate(wmap.poses) if not any(p.offset_m)]
    for ax in (a1, a2):
        for i in nom:
            ax.axvline(i, color="0.4", ls=":", lw=0.8)
    if nom:
        a2.annotate("θ_nom", (nom[0], a2.get_ylim()[1]), xytext=(3, -10),
                    textcoords="offset points", fontsize=7, color="0.3")  # fmt: skip
    a2.set_xlabel("pose (dotted: θ_nom; ringed: the least favourable pose)")
    a2.set_ylabel("lowest robustly stable b [N·s/m]")
    a2.legend(fontsize=7)
    mm, bb = np.meshgrid(wmap.m_grid, wmap.b_grid, indexing="ij")
    for r in wmap.robust:
        if r.any() and not r.all():
            a3.contour(mm, bb, r.astype(float), levels=[0.5], colors="0.7", linewidths=0.6)
    every = wmap.robust_everywhere
    if every.any():
        a3.contourf(mm, bb, every.astype(float), levels=[0.5, 1.5], colors=["tab:green"],
                    alpha=0.35)  # fmt: skip
    a3.set_yscale("log")
    label_pair_axes(a3)
    a3.set_title("green: robustly stable at every pose (grey: each pose's boundary)", fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def _stable_grid(model: LoopModel, m: np.ndarray, b: np.ndarray, corner: Corner,
                 k_eq: float) -> np.ndarray:  # fmt: skip
    """The model's stable_grid, or per point for a LoopModel without one (the Protocol's three)."""
    grid = getattr(model, "stable_grid", None)
    if grid is not None:
        return grid(m, b, corner, k_eq)
    return np.array([[model.stable(float(mi), float(bi), corner, k_eq) for bi in b] for mi in m])
