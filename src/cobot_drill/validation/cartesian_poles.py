"""Pole for pole along Cartesian directions: the Cartesian contact episodes beside the MIMO
analysis; goal |Δσ| ≤ 0.05 /s, |Δf| ≤ 2 % per point, boundary within 2 % (docs/report.md)."""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from cobot_drill.analysis.loop import Corner
from cobot_drill.analysis.mimo import Admittance3, MimoLoop, spec_admittance
from cobot_drill.analysis.settings import Bounds
from cobot_drill.config import DEFAULT_ROBOT
from cobot_drill.control.admittance import AdmittancePair
from cobot_drill.control.spec import ControllerSpec, direction_of
from cobot_drill.experiments.cartesian import BIT_TIP_GEOM, along, run_cartesian_episodes
from cobot_drill.experiments.episodes import EpisodeSettings
from cobot_drill.identification.plant import operating_point
from cobot_drill.model.robot import RobotModel
from cobot_drill.model.robots import load_named_robot
from cobot_drill.run.backends import Backend
from cobot_drill.validation.boundary import secant_zero
from cobot_drill.validation.poles import (
    PoleComparison,
    by_group,
    compare_poles,
    pole_points,
    summary,
    write_poles,
)

#: The issue's goal for the boundaries: the episodes' within 2 % of the analysis'.
BOUNDARY_TOL_REL = 0.02

#: The directions checked by default: the base axes and one oblique (the body diagonal).
DEFAULT_DIRECTIONS = ("x", "y", "z", "xyz")

#: θ [rad] (n,) → the robot's MIMO loop linearised there (the board's normal: any; replaced).
MimoFactory = Callable[[np.ndarray], MimoLoop]


@dataclasses.dataclass(frozen=True, eq=False)
class DirectionLoop:
    """A :class:`MimoLoop` with ``spec``'s task frame, (m, b) on its admittance axes."""

    loop: MimoLoop
    spec: ControllerSpec
    label: str = ""

    def admittance(self, m: float, b: float) -> Admittance3:
        return spec_admittance(self.spec, AdmittancePair(m, b))

    def poles(self, m: float, b: float, corner: Corner, k_eq: float) -> np.ndarray:
        return self.loop.poles(self.admittance(m, b), corner, k_eq)

    def stable(self, m: float, b: float, corner: Corner, k_eq: float) -> bool:
        return self.loop.stable(self.admittance(m, b), corner, k_eq)

    def lowest_stable_b(self, m: float, corners: tuple[Corner, ...], k_eq: float) -> float | None:
        return self.loop.lowest_stable_b(self.admittance, m, corners, [k_eq])


def direction_loop(
    factory: MimoFactory, robot: RobotModel, settings: EpisodeSettings, name: str, k_eq: float,
    all_axes: bool = False,
) -> DirectionLoop:  # fmt: skip
    """The analysis of the episodes along direction ``name`` (board normal u): ``factory``'s loop
    linearised at the tip pressed ``preload_N / k_eq`` along u, the controller's task frame
    (``all_axes``: every axis admittance-controlled), the face at :func:`face_contact_jacobian`."""
    assert settings.controller is not None
    u = np.array(direction_of(name))
    loop = factory(operating_point(robot, settings.preload_N / k_eq, direction=u))
    loop = dataclasses.replace(loop, env=dataclasses.replace(loop.env, normal=tuple(u)))
    b = loop.multibody
    if b is not None:  # the hand at the tip, the face at the tip sphere's front
        contact = face_contact_jacobian(robot, b.q if b.q is not None else robot.q_nom, u)
        arm = dataclasses.replace(b.arm, J_hand=b.arm.J_tip)
        b = dataclasses.replace(b, arm=arm, contact=contact)
        loop = dataclasses.replace(loop, **{"body" if loop.body is not None else "plant": b})
    spec = along(settings.controller, u, all_axes)
    return DirectionLoop(loop, spec, f"{loop.label}, along {name}")


def face_contact_jacobian(robot: RobotModel, q: np.ndarray, u: Sequence[float]) -> np.ndarray:
    """(3, n) [m/rad]: the linear Jacobian at ``q`` of the tip sphere's front along unit ``u``."""
    m = robot.mj_model
    d = mujoco.MjData(m)
    robot.place(d, q)
    mujoco.mj_forward(m, d)
    g = m.geom(BIT_TIP_GEOM).id
    point = d.geom_xpos[g] + m.geom_size[g][0] * np.asarray(u, dtype=float)
    jacp = np.zeros((3, m.nv))
    mujoco.mj_jac(m, d, jacp, None, point, int(m.geom_bodyid[g]))
    return jacp[:, robot.arm_dof_adr]


def crossing(b: np.ndarray, sigma: np.ndarray) -> float:
    """The b [N·s/m] where σ(b) [1/s] first crosses 0 from above, linearly (NaN: no bracket)."""
    order = np.argsort(b)
    b, s = np.asarray(b, float)[order], np.asarray(sigma, float)[order]
    for i in range(len(b) - 1):
        if s[i] > 0 >= s[i + 1]:
            return float(secant_zero(b[i], s[i], b[i + 1], s[i + 1]))
    return math.nan


@dataclasses.dataclass(frozen=True)
class GroupBoundary:
    """One group's b_min [N·s/m]: the analysis' (the middle point) and σ_sim's :func:`crossing`."""

    group: str
    b_analysis: float
    b_sim: float

    @property
    def rel(self) -> float:
        return (self.b_sim - self.b_analysis) / self.b_analysis

    @property
    def within_goal(self) -> bool:
        return math.isfinite(self.rel) and abs(self.rel) <= BOUNDARY_TOL_REL

    def as_dict(self) -> dict:
        return {"group": self.group, "b_analysis_N_s_per_m": self.b_analysis,
                "b_sim_N_s_per_m": self.b_sim, "rel": self.rel,
                "within_goal": self.within_goal}  # fmt: skip


def boundaries(comparisons: Sequence[PoleComparison]) -> list[GroupBoundary]:
    """Per group (three b around the analysis' b_min): the two boundaries."""
    out = []
    for g, cs in by_group(comparisons).items():
        b = np.array([c.point.b for c in cs])
        mid = cs[len(cs) // 2].point.b if len(cs) % 2 else math.nan
        sigma = np.array([c.episode.sigma_per_s for c in cs])
        out.append(GroupBoundary(g, mid, crossing(b, sigma)))
    return out


def cartesian_summary(comparisons: Sequence[PoleComparison]) -> dict:
    """:func:`~.poles.summary` overall and per direction, and the boundaries."""
    dirs = list(dict.fromkeys(c.point.case for c in comparisons))
    bs = boundaries(comparisons)
    return {
        **summary(comparisons),
        "boundaries_within_goal": sum(b.within_goal for b in bs),
        "boundaries": len(bs),
        "max_abs_boundary_rel": max(
            (abs(b.rel) for b in bs if math.isfinite(b.rel)), default=math.nan
        ),
        "boundary_goal_rel": BOUNDARY_TOL_REL,
        "per_direction": {d: summary([c for c in comparisons if c.point.case == d]) for d in dirs},
    }


def met(comparisons: Sequence[PoleComparison]) -> bool:
    """Every point and every boundary within the goal."""
    s = cartesian_summary(comparisons)
    return s["within_goal"] == s["points"] and s["boundaries_within_goal"] == s["boundaries"]


def around(b0: float, offsets: Sequence[float]) -> list[float]:
    """b [N·s/m] at ``b0`` + each offset, the offsets scaled so that none falls below b0/2."""
    reach = max((-d for d in offsets), default=0.0)
    scale = min(1.0, 0.5 * b0 / reach) if reach > 0 else 1.0
    return [round(b0 + scale * d, 1) for d in offsets]


def run_cartesian_poles(
    factory: MimoFactory,
    robot: str = DEFAULT_ROBOT,
    directions: Sequence[str] = DEFAULT_DIRECTIONS,
    k_eq: float = 17000.0,
    masses: Sequence[float] = (20.0, 50.0),
    settings: EpisodeSettings | None = None,
    backend: Backend | None = None,
    bounds: Bounds | None = None,
    corners: Sequence[Corner] | None = None,
    offsets: Sequence[float] = (-40.0, 0.0, 40.0),
    progress: Callable[[str], None] | None = None,
    all_axes: bool = False,
) -> list[PoleComparison]:
    """Per direction (names: :func:`~cobot_drill.control.spec.direction_of`): the points of
    :func:`~.poles.pole_points` around ``factory``'s boundary (``offsets``: :func:`around`;
    ``corners``: default the bounds'), simulated and analysed by :func:`direction_loop`
    (``all_axes``: the admittance on every axis, M = m I, B = b I)."""
    settings = settings or EpisodeSettings()
    bounds = bounds or Bounds()
    r = load_named_robot(robot)
    out: list[PoleComparison] = []
    for name in directions:
        model = direction_loop(factory, r, settings, name, k_eq, all_axes)
        pts = [
            dataclasses.replace(p, b=b, case=name, group=f"{name}: {p.group}")
            for p in pole_points(model, k_eq, masses, (0.0,), bounds)
            if corners is None or p.corner in corners
            for b in around(p.b, offsets)
        ]
        runner = functools.partial(run_cartesian_episodes, direction=direction_of(name),
                                   all_axes=all_axes)  # fmt: skip
        if progress:
            progress(f"{name}: {len(pts)} episodes")
        out += compare_poles(pts, {name: model}, settings, backend, robot=robot, runner=runner)
    return out


def write_cartesian_poles(
    comparisons: Sequence[PoleComparison],
    folder: Path,
    robot: str,
    configuration: Mapping[str, Any] | None = None,
) -> dict:
    """Write ``cartesian_poles.json`` (with the boundaries) and ``.png`` into ``folder``."""
    doc = {
        "summary": cartesian_summary(comparisons),
        "boundaries": [b.as_dict() for b in boundaries(comparisons)],
        "points": [{"direction": c.point.case, **c.as_dict()} for c in comparisons],
    }
    return write_poles(comparisons, folder, robot, configuration, "cartesian_poles", doc)
