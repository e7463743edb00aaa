"""The Cartesian stability map of ``scripts/cartesian_map.py``: the MIMO admittance loop
(:mod:`cobot_drill.analysis.mimo`) of the robot as simulated and of the paper's T_i, per axis the
robust b_min over the masses, the worst direction and the coupling's share (docs/analysis.md,
"K(s) and the MIMO loop")."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from cobot_drill.analysis.errors import AnalysisError
from cobot_drill.analysis.loop import Corner, corners_from_bounds
from cobot_drill.analysis.mimo import (
    AXES,
    Admittance3,
    ArmTerms3,
    CartesianPlant,
    Environment3,
    MimoLoop,
    PhysicalCartesianPlant,
    paper_joints,
)
from cobot_drill.analysis.models import ArmLoop, LoopModel
from cobot_drill.analysis.settings import FilterSettings
from cobot_drill.control.jpc import load_joint_dynamics
from cobot_drill.control.spec import ControllerSpec
from cobot_drill.identification.plant import SimPlantOptions, arm_mobility, sensed_rows, sim_loop
from cobot_drill.model.kinematics import Kinematics
from cobot_drill.model.robot import RobotModel


def sim_mimo_loop(
    robot: RobotModel, controller: ControllerSpec | None = None, k_e: float = 16599.0,
    k_h_max: float = 401.0, tangential_n_per_m: float = 0.0, q0: np.ndarray | None = None,
    delay_samples: int = 0,
) -> MimoLoop:  # fmt: skip
    """The MIMO loop of ``robot`` as simulated at ``q0`` (default θ_nom), docs/analysis.md "The
    ideal arm's force path": K at the tool point of the configured T_i, the hand and board loading
    :func:`physical_mimo_loop`'s arm, the scalar terms as ``arm``; physical joints: that loop."""
    q = np.asarray(robot.q_nom if q0 is None else q0, dtype=float)
    body = physical_mimo_loop(robot, controller, k_e, k_h_max, tangential_n_per_m, q, delay_samples)
    if robot.joint_physics is not None and not robot.joint_physics.ideal:
        return body
    opts = SimPlantOptions(multibody=False, delay_samples=delay_samples)
    scalar = sim_loop(robot, opts, controller, k_e=k_e, q0=q)
    dyn = load_joint_dynamics(robot.joint_dynamics, robot.n_joints)
    joints = {j: (dyn.tf(j).num, dyn.tf(j).den) for j in range(1, robot.n_joints + 1)}
    sources = {j: f"configured ({dyn.tf(j).source})" for j in joints}
    J = Kinematics(robot).jacobian(q, robot.tcp_site)
    plant = CartesianPlant(J, joints, sources, robot.tcp_site, q)
    arm = ArmTerms3(scalar.terms.m_tool_kg, arm_mobility(robot, q, robot.tcp_site), dyn.servo.kp,
                    dyn.servo.kd)  # fmt: skip
    return MimoLoop(plant, body.env, body.filt, body.sampling, arm, body=body.plant,
                    label=f"{robot.name} as simulated (K at {robot.tcp_site}, the multibody "
                          "arm loaded in 3-D)")  # fmt: skip


def physical_mimo_loop(
    robot: RobotModel, controller: ControllerSpec | None = None, k_e: float = 16599.0,
    k_h_max: float = 401.0, tangential_n_per_m: float = 0.0, q0: np.ndarray | None = None,
    delay_samples: int = 0,
) -> MimoLoop:  # fmt: skip
    """The MIMO loop of the ``--plant sim`` multibody arm at ``q0`` (default θ_nom) loaded in 3-D,
    the board's normal along the drilling axis."""
    q = np.asarray(robot.q_nom if q0 is None else q0, dtype=float)
    one = sim_loop(robot, SimPlantOptions(delay_samples=delay_samples), controller, k_e=k_e,
                   k_h_max=k_h_max, q0=q)  # fmt: skip
    if not isinstance(one, ArmLoop):
        raise AnalysisError(f"{robot.name}: the sim loop is not a multibody model")
    arm = one.arm
    sources = {j: "physics: the arm model's commanded → reported joints (coupled)"
               for j in range(1, robot.n_joints + 1)}  # fmt: skip
    plant = PhysicalCartesianPlant(arm, sensed_rows(robot, q), sources, robot.tcp_site, q)
    normal = np.eye(3)[robot.drilling_axis]
    env = Environment3(tuple(normal), k_h_max, tangential_n_per_m, arm.contact_stiffness_n_per_m,
                       arm.env_mass_kg)  # fmt: skip
    return MimoLoop(plant, env, one.filt, one.sampling,
                    label=f"{robot.name} as simulated (K = J T J† at {robot.tcp_site}, "
                          "physical joints)")  # fmt: skip


def paper_mimo_loop(
    robot: RobotModel, controller: ControllerSpec | None = None, k_h_max: float = 401.0,
    tangential_n_per_m: float = 0.0, stand_ins: dict[int, int] | None = None,
    q: np.ndarray | None = None,
) -> MimoLoop:  # fmt: skip
    """The paper's analysis in 3-D: K of its T_i (stand-ins for 1, 3, 5, 7) at the reference site
    and ``q`` (default θ_nom), rigid arm and contact, continuous time, the controller's H."""
    joints, sources = paper_joints(robot.n_joints, stand_ins)
    q = np.asarray(robot.q_nom if q is None else q, dtype=float)
    J = Kinematics(robot).jacobian(q, robot.ref_site)
    plant = CartesianPlant(J, joints, sources, robot.ref_site, q)
    normal = np.eye(3)[robot.drilling_axis]
    env = Environment3(tuple(normal), k_h_max, tangential_n_per_m)
    return MimoLoop(plant, env, FilterSettings.of(controller), None,
                    label=f"the paper's T_i (K at {robot.ref_site})")  # fmt: skip


#: The directions of the map (base frame; normalised): the axes, the face and the body diagonals.
DIRECTIONS: dict[str, tuple[float, float, float]] = {
    "x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0), "xy": (1.0, 1.0, 0.0),
    "xz": (1.0, 0.0, 1.0), "yz": (0.0, 1.0, 1.0), "xyz": (1.0, 1.0, 1.0),
}  # fmt: skip
#: The admittances whose coupling's share is mapped (the axes, and M = m I, B = b I).
COUPLING_OF = ("x", "y", "z", "isotropic")


def admittance_of(name: str) -> Callable[[float, float], Admittance3]:
    """(m, b) → the admittance ``name``: one of :data:`DIRECTIONS` (others held) or isotropic."""
    if name == "isotropic":
        return Admittance3.isotropic
    if name in AXES:
        i = AXES.index(name)
        return lambda m, b: Admittance3.axis(i, m, b)
    u = DIRECTIONS[name]
    return lambda m, b: Admittance3.direction(u, m, b)


@dataclasses.dataclass(frozen=True)
class CartesianMap:
    """Robust b_min [N·s/m] per admittance and mass [kg] (NaN: none up to b_max): ``b_min[name]``
    (K full), ``b_min_diagonal`` (K's off-diagonal entries dropped), ``one_axis`` (the one-axis
    analysis's boundary at the same masses)."""

    label: str
    masses: np.ndarray
    b_min: dict[str, np.ndarray]
    b_min_diagonal: dict[str, np.ndarray]
    one_axis: np.ndarray
    seconds: float

    def worst(self) -> list[str]:
        """Per mass, the direction with the largest b_min (the isotropic admittance aside)."""
        names = [n for n in self.b_min if n != "isotropic"]
        vals = np.array([self.b_min[n] for n in names])
        return [names[int(np.nanargmax(vals[:, j]))] for j in range(self.masses.size)]

    def coupling_share(self, name: str) -> np.ndarray:
        """(b_min − b_min with K diagonal)/b_min with K diagonal, per mass."""
        return (self.b_min[name] - self.b_min_diagonal[name]) / self.b_min_diagonal[name]

    def x_against_one_axis(self) -> np.ndarray:
        """The x entry's relative difference from the one-axis robust boundary, per mass."""
        return (self.b_min["x"] - self.one_axis) / self.one_axis

    def to_dict(self) -> dict:
        return {
            "label": self.label, "masses_kg": self.masses.tolist(),
            "b_min_N_s_per_m": {n: _nan_none(v) for n, v in self.b_min.items()},
            "b_min_diagonal_K_N_s_per_m": {n: _nan_none(v) for n, v in self.b_min_diagonal.items()},
            "coupling_share": {n: _nan_none(self.coupling_share(n)) for n in self.b_min_diagonal},
            "worst_direction": self.worst(),
            "one_axis_b_min_N_s_per_m": _nan_none(self.one_axis),
            "x_minus_one_axis_rel": _nan_none(self.x_against_one_axis()), "seconds": self.seconds,
        }  # fmt: skip


def _nan_none(a: np.ndarray) -> list[float | None]:
    return [None if not np.isfinite(x) else float(x) for x in np.asarray(a, dtype=float)]


def _none_nan(bs) -> np.ndarray:
    return np.array([np.nan if b is None else b for b in bs])


def cartesian_map(
    loop: MimoLoop, one_axis: LoopModel, masses: Sequence[float], corners: Sequence[Corner],
    k_eq: float, directions: Sequence[str] = tuple(DIRECTIONS),
    coupling_of: Sequence[str] = COUPLING_OF, progress: Callable[[str], None] | None = None,
) -> CartesianMap:  # fmt: skip
    """The robust b_min of each admittance and ``one_axis`` at each mass over the corners at normal
    stiffness ``k_eq`` [N/m] (per direction the box: the hand's corners, the board's k_eq along
    its normal, the hand's k_h and the tangential stiffness across)."""
    t0 = time.perf_counter()
    m = np.asarray(masses, dtype=float)
    flat = loop.uncoupled()
    names = list(dict.fromkeys([*directions, *coupling_of]))

    def col(lp: MimoLoop, name: str) -> np.ndarray:
        adm = admittance_of(name)
        return _none_nan(lp.lowest_stable_b(adm, float(mi), corners, [k_eq]) for mi in m)

    b_min, b_diag = {}, {}
    for name in names:
        b_min[name] = col(loop, name)
        if name in coupling_of:
            b_diag[name] = col(flat, name)
        if progress:
            progress(f"{loop.label}: {name} done ({time.perf_counter() - t0:.0f} s)")
    one = _none_nan(one_axis.lowest_stable_b(float(mi), tuple(corners), k_eq) for mi in m)
    return CartesianMap(loop.label, m, b_min, b_diag, one, time.perf_counter() - t0)


def plot_cartesian(maps: Sequence[CartesianMap], path: str | Path, title: str) -> None:
    """Per loop a column: b_min vs m, the one-axis boundary marked; below, the coupling's share
    and x against the one-axis analysis [%]."""
    fig = Figure(figsize=(6.2 * len(maps), 7.4))
    axes = fig.subplots(2, len(maps), squeeze=False, sharey="row", height_ratios=(3, 2))
    styles = {"isotropic": ("0.55", "-", 4.0), "x": ("C0", "-", 1.5), "y": ("C1", "-", 1.5),
              "z": ("C2", "-", 1.5)}  # fmt: skip
    for top, bottom, mp in zip(axes[0], axes[1], maps, strict=True):
        for name, (c, ls, lw) in styles.items():
            line = {"color": c, "lw": lw, "marker": "o", "ms": 3}
            if name in mp.b_min:
                label = {"x": "x (y, z held)", "isotropic": "M = m I, B = b I"}.get(
                    name, f"{name} (others held)"
                )
                top.plot(mp.masses, mp.b_min[name], ls, label=label, **line)
            if name in mp.b_min_diagonal:
                share = 100 * mp.coupling_share(name)
                bottom.plot(mp.masses, share, ls, label=f"{name}: coupling's share", **line)
        label = "one-axis analysis (stability_map.py)"
        top.plot(mp.masses, mp.one_axis, "x", color="r", ms=8, mew=1.5, label=label)
        x_rel = 100 * mp.x_against_one_axis()
        bottom.plot(mp.masses, x_rel, "--", color="r", lw=1.2, label="x − one-axis analysis")
        top.set_yscale("log")
        top.set_ylabel("robust b_min [N·s/m]")
        top.set_title(mp.label, fontsize=9)
        bottom.set_xlabel("admittance mass m [kg]")
        bottom.set_ylabel("Δb_min [%]")
        bottom.axhline(0.0, color="k", lw=0.6)
        for ax in (top, bottom):
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7, loc="center right" if ax is top else "best")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def guide_prediction(
    robot: RobotModel, analysis, scenario, M: Sequence[float], B: Sequence[float],
    tilt_deg: float = 0.0,
) -> str:  # fmt: skip
    """One line: the robot's MIMO loop at θ_nom (the board along the drilling axis: a turned
    board's task frame as the base axes) with diagonal ``M`` [kg], ``B`` [N*s/m], robust over
    ``analysis``'s bounds, and the ``scenario``'s operator's least-damped oscillatory pole."""
    b, d = analysis.bounds, analysis.sampled.delay_samples
    adm = Admittance3(*(tuple(tuple(float(x) for x in r) for r in np.diag(a)) for a in (M, B)))
    box = sim_mimo_loop(robot, analysis.controller, scenario.k_e, b.k_h_max, delay_samples=d)
    robust = all(box.stable(adm, c, scenario.k_e + b.k_h_max) for c in corners_from_bounds(b))
    own = sim_mimo_loop(robot, analysis.controller, scenario.k_e, scenario.k_h, delay_samples=d)
    p = own.poles(adm, Corner(scenario.m_h, scenario.b_h + scenario.b_e), scenario.k_eq)
    osc = p[np.abs(p.imag) >= 2 * np.pi * 1.0]  # the modes of 1 Hz and above
    top = osc[np.argmax(osc.real)] if osc.size else p[np.argmax(p.real)]
    verdict = "stable" if np.all(p.real < 0) else "UNSTABLE"
    diag = ", ".join
    untilted = f"; for the board untilted (the pose at {tilt_deg:g} deg is not analysed)"
    return (
        f"  MIMO, robot as simulated (M = diag({diag(f'{x:g}' for x in M)}) kg, B = diag("
        f"{diag(f'{x:g}' for x in B)}) N·s/m, at theta_nom, the hand passive): this operator "
        f"{verdict} (least-damped pole of 1 Hz or more σ = {top.real:+.2f} 1/s at "
        f"{abs(top.imag) / (2 * np.pi):.2f} Hz); over the operator bounds "
        f"{'robustly stable' if robust else 'NOT robustly stable'}; it has no model of the "
        "operator's delayed voluntary control (docs/operator.md, 'Hand guiding')"
        + (untilted if tilt_deg else "")
    )
