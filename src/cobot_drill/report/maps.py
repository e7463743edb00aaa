"""The map runs of ``scripts/stability_map.py`` and ``scripts/transparency_map.py``, own pairs
(``--pair M,B``) and a scenario's prediction; the folder appears only when complete."""

from __future__ import annotations

import argparse
import dataclasses
import functools
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cobot_drill.analysis.assess import Scenario, ScenarioPrediction, predict_scenario
from cobot_drill.analysis.box import UncertaintyBox
from cobot_drill.analysis.errors import AnalysisError
from cobot_drill.analysis.figures import (
    BoundaryCurves,
    mark_sets,
    plot_field,
    plot_stability,
    plot_transparency,
)
from cobot_drill.analysis.loop import Corner
from cobot_drill.analysis.models import LoopModel, ScalarLoop, model_stability_map
from cobot_drill.analysis.plant import Plant, check_plant, plant_from_spec
from cobot_drill.analysis.rays import RayEngine
from cobot_drill.analysis.report import stability_report, transparency_report
from cobot_drill.analysis.robustness import worst_case
from cobot_drill.analysis.settings import (
    AnalysisConfig,
    FilterSettings,
    Sampling,
    load_analysis_config,
)
from cobot_drill.analysis.stability import (
    MapGrid,
    StabilityMap,
    corners_from_bounds,
    robustness_map,
)
from cobot_drill.analysis.transparency import parasitic_cost, transparency_map
from cobot_drill.config import DEFAULT_ROBOT, toml_source
from cobot_drill.control.jpc import load_joint_dynamics
from cobot_drill.control.parameter_sets import AdmittanceSet, load_sets
from cobot_drill.control.spec import ControllerSpec, load_controller_spec
from cobot_drill.experiments.api import check_pair
from cobot_drill.identification.plant import SimPlantOptions, configured_plant, sim_loop
from cobot_drill.model.robot import RobotModel
from cobot_drill.model.robots import load_named_robot, load_robot_spec
from cobot_drill.run.outputs import (
    RunDir,
    check_output_folder,
    live_run_dirs,
    to_jsonable,
    write_json,
)
from cobot_drill.run.provenance import with_provenance
from cobot_drill.validation.empirical import BoundaryMap, boundary_report, plot_boundary_map
from cobot_drill.world.human import HumanParams, load_human
from cobot_drill.world.workpiece import Material, load_material

#: Masses at most on a multibody model's boundary curves (a scalar loop's take every grid mass).
MAX_CURVE_POINTS_MULTIBODY = 30
#: Bisection steps of the boundary curves (the bracket ends at 2**-20 of the grid's b spacing).
CURVE_BISECTIONS = 20


@dataclasses.dataclass(frozen=True, eq=False)
class SimAnalysis:
    """``--plant sim``: the robot as simulated (sim_loop) at θ_nom; ``plant``: G at its tool point
    (the transparency cost's G)."""

    robot: RobotModel
    controller: ControllerSpec
    plant: Plant

    @property
    def source(self) -> str:
        return (f"{self.robot.name} as simulated (G at {self.robot.tcp_site}, tool mass, "
                "multibody arm, contact)")  # fmt: skip

    def model(
        self, sampling: Sampling | None = None, k_e: float = 16599.0, k_h_max: float = 401.0
    ) -> LoopModel:
        """The loop, continuous (``sampling`` None) or sampled; the board's ``k_e``, the hand's
        stiffness min(k_h_max, k_eq) [N/m]."""
        spec, opts = self.controller, SimPlantOptions(sampled=False, sensor_timing=False)
        if sampling is not None:
            spec = dataclasses.replace(
                spec, admittance_rate_hz=sampling.fs_hz, reference_mode=sampling.reference_mode,
                admittance_method=sampling.admittance_method,
            )  # fmt: skip
            opts = SimPlantOptions(delay_samples=sampling.delay_samples)
        return sim_loop(self.robot, opts, spec, k_e=k_e, label=self.source, k_h_max=k_h_max)


def map_inputs(args: argparse.Namespace) -> tuple[AnalysisConfig, Plant | SimAnalysis, MapGrid]:
    """Validated settings (``--config``, ``--controller``), G and grid of a map script's options;
    AnalysisError (as MapGrid's) for an inverted or empty range, before any work."""
    for ax, unit in (("m", "kg"), ("b", "N*s/m")):
        lo, hi = getattr(args, f"{ax}_min"), getattr(args, f"{ax}_max")
        if lo is not None and not lo < hi:
            raise AnalysisError(f"--{ax}-min {lo:g} {unit} must be below --{ax}-max {hi:g} {unit}")
    config = load_analysis_config(args.config, controller=getattr(args, "controller", None))
    plant = resolve_plant(getattr(args, "robot", DEFAULT_ROBOT), args.plant, config.controller)
    check_plant(_cost_plant(plant))  # a G (and T_i) no servo has is bad input
    grid = MapGrid(args.m_max, args.b_max, args.n_m, args.n_b, args.m_min, args.b_min)
    return config, plant, grid


def config_source(path: str | Path | None, default: str) -> str:
    """The file a settings option names (for records and messages)."""
    return toml_source(path if path is not None else default)


def resolve_plant(
    robot: str = DEFAULT_ROBOT, plant: str | None = None, controller: ControllerSpec | None = None
) -> Plant | SimAnalysis:
    """G of ``--robot``/``--plant`` (default the robot's): "paper" (the iiwa's), "model" (Σ k_i T_i
    of the configured joints at θ_nom), "sim" (:class:`SimAnalysis`) or an identification.json;
    ConfigError: unknown robot, AnalysisError: a G that does not belong to the robot."""
    spec = load_robot_spec(robot)
    choice = plant or spec.plant
    if choice == "paper" and spec.plant != "paper":
        raise AnalysisError(
            f"the paper's G belongs to the iiwa; for --robot {robot} use --plant model or an "
            "identification.json of that robot"
        )
    if choice == "sim" and spec.source != "mjcf":
        raise AnalysisError(
            f"--plant sim needs the drilling tool and scene (F/T sensor, board); robot "
            f"{robot!r} has neither; use --plant model"
        )
    if choice in ("model", "sim"):
        r = load_named_robot(robot)
        dyn = load_joint_dynamics(r.joint_dynamics)
        if choice == "model":
            return configured_plant(r, dyn)
        return SimAnalysis(
            r, controller or load_controller_spec(), configured_plant(r, dyn, site=r.tcp_site)
        )
    return plant_from_spec(choice)


# --- own pairs ---------------------------------------------------------------------------------
def pairs_of(values: Sequence[tuple[float, float]] | None) -> dict[str, AdmittanceSet]:
    """``--pair`` values as named pairs (``"35,1100"``), in the order given, duplicates once."""
    out: dict[str, AdmittanceSet] = {}
    for m, b in values or ():
        name = f"{m:g},{b:g}"
        out.setdefault(name, AdmittanceSet(name=name, m=float(m), b=float(b)))
    return out


def scenario_k_e(k_eq: float | None, k_h_max: float) -> float:
    """k_e [N/m] of a map at ``k_eq`` = k_e + k_h_max (16599 when k_eq is None or <= k_h_max)."""
    return 16599.0 if k_eq is None or k_eq <= k_h_max else k_eq - k_h_max


def loop_models(
    plant: Plant | SimAnalysis, config: AnalysisConfig, sampling: Sampling | None,
    k_eq: float | None = None,
) -> dict[str, LoopModel]:  # fmt: skip
    """``{"continuous": ..., "sampled": ...}`` (the latter with ``sampling``) of a map's G."""
    k_h = config.bounds.k_h_max

    def model(s: Sampling | None, label: str) -> LoopModel:
        if isinstance(plant, SimAnalysis):
            return plant.model(s, k_e=scenario_k_e(k_eq, k_h), k_h_max=k_h)
        return ScalarLoop(plant, filt=config.filter, sampling=s, label=label)

    out = {"continuous": model(None, "continuous")}
    if sampling is not None:
        out["sampled"] = model(sampling, "sampled")
    return out


def plant_title(plant: Plant | SimAnalysis) -> str:
    """What a map's G is, for headers and titles."""
    if isinstance(plant, SimAnalysis):
        return plant.source
    if plant.source == "paper":
        return "the paper's G"
    if plant.source.endswith(".json"):
        return f"G identified in {plant.source}"
    return f"G of {plant.source}"


def loops_title(sampling: Sampling | None) -> str:
    """The loops a map shows: continuous, and sampled as ``sampling`` says (if given)."""
    if sampling is None:
        return "continuous loop"
    return (
        f"continuous and sampled at {sampling.fs_hz:g} Hz (Y {sampling.admittance_method}, "
        f"+{sampling.delay_samples} samples)"
    )


def _cost_plant(plant: Plant | SimAnalysis) -> Plant:
    return plant.plant if isinstance(plant, SimAnalysis) else plant


def pair_entries(
    pairs: Mapping[str, AdmittanceSet],
    models: Mapping[str, LoopModel],
    k_eq: float,
    config: AnalysisConfig,
    cost_plant: Plant,
) -> dict[str, dict[str, Any]]:
    """Per pair and model: stability per corner at ``k_eq`` and robust, the lowest robust b at its
    m, the worst-case margin over the operator bounds and where, the cost C."""
    b = config.bounds
    corners = corners_from_bounds(b)
    box = UncertaintyBox(b.m_h_max, b.b_h_max, float(k_eq), float(k_eq))
    engines = {name: RayEngine(model) for name, model in models.items()}
    out: dict[str, dict[str, Any]] = {}
    for name, s in pairs.items():
        entry: dict[str, Any] = {"m_kg": s.m, "b_N_s_per_m": s.b}
        for label, model in models.items():
            stable = [bool(model.stable(s.m, s.b, c, k_eq)) for c in corners]
            wc = worst_case(engines[label], s.m, s.b, box)
            bmin = model.lowest_stable_b(s.m, corners, k_eq)
            entry[label] = {
                "robust": all(stable),
                "stable_per_corner": stable,
                "b_min_robust_N_s_per_m": bmin,
                "worst_case_gain_margin_db": float(wc.value),
                "worst_case_point": wc.point.to_dict(),
            }
        cost = float(parasitic_cost(cost_plant, s.m, s.b, config.cost, config.filter))
        entry["cost"] = cost if np.isfinite(cost) else None
        out[name] = entry
    return out


def pair_table(doc: Mapping[str, Any], title: str = "") -> str:
    """Console table of a map's record: :func:`pair_entries` of its sets and pairs."""
    entries = {**doc.get("sets", {}), **doc.get("pairs", {})}
    models = [k for k in ("continuous", "sampled") if any(k in e for e in entries.values())]
    head = f"{'pair':<12} {'m':>7} {'b':>8}"
    units = f"{'':<12} {'[kg]':>7} {'[N·s/m]':>8}"
    for k in models:
        head += f" | {k + ': robust':>18} {'b_min':>8} {'GM worst':>8}"
        units += f" | {'':>18} {'[N·s/m]':>8} {'[dB]':>8}"
    head += f" | {'cost C':>8}"
    rows = ([title] if title else []) + [head, units]
    for name, e in entries.items():
        row = f"{name:<12} {e['m_kg']:7g} {e['b_N_s_per_m']:8g}"
        for k in models:
            v = e.get(k)
            if v is None:
                row += f" | {'-':>18} {'-':>8} {'-':>8}"
                continue
            bmin = v["b_min_robust_N_s_per_m"]
            row += (f" | {'yes' if v['robust'] else 'NO':>18} "
                    f"{'none' if bmin is None else f'{bmin:.1f}':>8} "
                    f"{v['worst_case_gain_margin_db']:+8.2f}")  # fmt: skip
        cost = e.get("cost")
        row += f" | {'n/a' if cost is None else f'{cost:.2f}':>8}"
        rows.append(row)
    return "\n".join(rows)


# --- boundaries from the lowest stable b -------------------------------------------------------
def _point_stable(model: LoopModel, k_eq: float) -> Callable[[Corner, np.ndarray, np.ndarray],
                                                              np.ndarray]:  # fmt: skip
    """``f(corner, m, b)``: stability at the points (m[i], b[i]), batched for a scalar loop."""
    if isinstance(model, ScalarLoop):
        loop = functools.cache(lambda c: model.at(c, k_eq))
        return lambda c, m, b: np.asarray(loop(c).charpoly.stable(m, b), dtype=bool)
    return lambda c, m, b: np.array(
        [bool(model.stable(float(x), float(y), c, k_eq)) for x, y in zip(m, b, strict=True)],
        dtype=bool,
    )


def boundary_curves(model: LoopModel, smap: StabilityMap, label: str = "") -> BoundaryCurves:
    """The map's boundaries (per corner and robust) bisected :data:`CURVE_BISECTIONS` times below
    the grid's, at every mass or :data:`MAX_CURVE_POINTS_MULTIBODY` of them."""
    n = smap.m.size
    if isinstance(model, ScalarLoop) or n <= MAX_CURVE_POINTS_MULTIBODY:
        idx = np.arange(n)
    else:
        idx = np.unique(np.round(np.linspace(0, n - 1, MAX_CURVE_POINTS_MULTIBODY)).astype(int))
    m, bg = smap.m[idx], smap.b
    f = _point_stable(model, smap.k_eq)

    def bisect(grid_b_min: np.ndarray, corners: list[Corner]) -> np.ndarray:
        out = grid_b_min[idx].astype(float)
        j = np.searchsorted(bg, out)  # index of the grid's lowest stable b
        sel = np.isfinite(out) & (j > 0)
        mm, lo, hi = m[sel], bg[j[sel] - 1], out[sel]
        for _ in range(CURVE_BISECTIONS):
            mid = 0.5 * (lo + hi)
            st = np.logical_and.reduce([f(c, mm, mid) for c in corners])
            hi, lo = np.where(st, mid, hi), np.where(st, lo, mid)
        out[sel] = hi
        return out

    per_corner = np.array([bisect(cm.b_min, [cm.corner]) for cm in smap.corners])
    robust = bisect(smap.robust_b_min, [cm.corner for cm in smap.corners])
    spacing = float(bg[1] - bg[0]) if bg.size > 1 else 0.0
    return BoundaryCurves(m, per_corner, robust, label, spacing / 2**CURVE_BISECTIONS)


# --- the map runs ------------------------------------------------------------------------------
def map_configuration(
    plant: Plant | SimAnalysis, k_eq: float, grid: MapGrid, config: AnalysisConfig,
    sampling: Sampling | None, pairs: Mapping[str, AdmittanceSet], **more: Any,
) -> dict[str, Any]:  # fmt: skip
    """The ``"configuration"`` of a map's record: plant, robot, controller, bounds, cost, grid,
    k_eq, sampled loop, pairs (and ``more``)."""
    return {
        "plant": plant.source,
        "robot": plant.robot.name if isinstance(plant, SimAnalysis) else None,
        "controller": config.controller, "bounds": config.bounds, "cost": config.cost,
        "sampled_extra_delay": config.sampled, "k_eq_N_per_m": float(k_eq),
        "grid": {"m_min_kg": float(grid.m[0]), "m_max_kg": grid.m_max, "n_m": grid.n_m,
                 "b_min_N_s_per_m": float(grid.b[0]), "b_max_N_s_per_m": grid.b_max,
                 "n_b": grid.n_b},
        "sampling": sampling,
        "pairs": {n: {"m_kg": p.m, "b_N_s_per_m": p.b} for n, p in pairs.items()},
        **more,
    }  # fmt: skip


def _entries(plant, models, k_eq, config, pairs) -> tuple[dict[str, Any], dict[str, Any]]:
    """:func:`pair_entries` of the paper's sets and of ``pairs``."""
    cost = _cost_plant(plant)
    sets_rep = pair_entries(load_sets(), models, k_eq, config, cost)
    pairs_rep = pair_entries(pairs, models, k_eq, config, cost)
    return sets_rep, pairs_rep


def _write_record(target: Path, name: str, rep: dict, configuration: dict) -> None:
    target.mkdir(parents=True, exist_ok=True)
    write_json(target / f"{name}.json", with_provenance(rep, configuration))


def _publish(prefix: str, out: Path | None, write: Callable[[Path], None]) -> Path:
    """``write(folder)`` into ``out`` if it lies in a run folder being written (a script's or the
    report's :class:`RunDir` publishes it), else into a new :class:`RunDir` (``out``, or one of
    ``runs/``) published once complete (nothing if interrupted)."""
    open_runs = [r.path.absolute() for r in live_run_dirs()]
    if out is not None and any(out.absolute().is_relative_to(p) for p in open_runs):
        write(out)
        return out
    with RunDir.create(prefix, out) as run:
        write(run.path)
        return run.publish()


def run_stability_map(
    plant: Plant | SimAnalysis,
    k_eq: float,
    grid: MapGrid,
    config: AnalysisConfig,
    out: str | Path | None = None,
    sampling: Sampling | None = None,
    robustness_grid: MapGrid | None = None,
    pairs: Mapping[str, AdmittanceSet] | None = None,
    record: Mapping[str, Any] | None = None,
) -> Path:
    """The folder of ``stability_map.json``/``.png``, the sampled comparison (``sampling``) and the
    robustness map (``robustness_grid``, paper's loop only); docs/report.md. ``out`` (None: a new
    folder of ``runs/``) appears complete or not at all (:func:`_publish`)."""
    out = None if out is None else check_output_folder(out)  # before any work
    sets, pairs = load_sets(), dict(pairs or {})
    corners = corners_from_bounds(config.bounds)
    models = loop_models(plant, config, sampling, k_eq)
    smap = model_stability_map(models["continuous"], k_eq, grid, corners)
    curves = boundary_curves(models["continuous"], smap, "continuous")
    dmap = dcurves = rob = None
    if sampling:
        dmap = model_stability_map(models["sampled"], k_eq, grid, corners)
        dcurves = boundary_curves(models["sampled"], dmap, "sampled")
    if not isinstance(plant, SimAnalysis) and robustness_grid is not None:
        gm = robustness_map(models["continuous"], k_eq, robustness_grid, corners)
        rob = (robustness_grid.m, robustness_grid.b, gm)
    sets_rep, pairs_rep = _entries(plant, models, k_eq, config, pairs)
    rep = stability_report(smap, sets_rep, plant, dmap, rob, pairs=pairs_rep, curves=curves,
                           discrete_curves=dcurves)  # fmt: skip
    conf = map_configuration(plant, k_eq, grid, config, sampling, pairs, **dict(record or {}))
    title = plant_title(plant)

    def write(target: Path) -> None:
        _write_record(target, "stability_map", rep, conf)
        plot_stability(smap, sets, target / "stability_map.png", title_plant=title,
                       pairs=pairs, curves=curves)  # fmt: skip
        if dmap is not None:
            plot_stability(smap, sets, target / "stability_continuous_vs_sampled.png",
                           discrete=dmap, title_plant=title, pairs=pairs, curves=curves,
                           discrete_curves=dcurves)  # fmt: skip
        if rob is not None:
            plot_field(
                rob[0], rob[1], rob[2], sets, target / "robustness_map.png",
                f"Smallest gain margin over the corners, k_eq = {k_eq:g} N/m\n{title}, "
                f"continuous loop (H at {config.filter.fc_hz:g} Hz)",
                "gain margin [dB] (blank: not robustly stable)", pairs=pairs,
            )  # fmt: skip

    return _publish("stability_map", out, write)


def run_transparency_map(
    plant: Plant | SimAnalysis,
    k_eq: float,
    grid: MapGrid,
    config: AnalysisConfig,
    out: str | Path | None = None,
    pairs: Mapping[str, AdmittanceSet] | None = None,
    record: Mapping[str, Any] | None = None,
) -> Path:
    """The folder of ``transparency_map.json`` and the cost and allowable PNGs at ``k_eq``
    (:class:`SimAnalysis`: G at the tool point, allowable where the sampled robot is robust);
    ``out`` (None: a new folder of ``runs/``) appears complete or not at all (:func:`_publish`)."""
    out = None if out is None else check_output_folder(out)  # before any work
    pairs = dict(pairs or {})
    if isinstance(plant, SimAnalysis):
        models = {"sampled": loop_models(plant, config, config.discrete, k_eq)["sampled"]}
    else:
        models = loop_models(plant, config, None)
    model = next(iter(models.values()))
    smap = model_stability_map(model, k_eq, grid, corners_from_bounds(config.bounds))
    tmap = transparency_map(_cost_plant(plant), smap, config.cost, config.filter)
    sets_rep, pairs_rep = _entries(plant, models, k_eq, config, pairs)
    rep = transparency_report(tmap, sets_rep, plant, config, pairs=pairs_rep)
    conf = map_configuration(plant, k_eq, grid, config, None, pairs, **dict(record or {}))

    def write(target: Path) -> None:
        _write_record(target, "transparency_map", rep, conf)
        plot_transparency(tmap, load_sets(), target, pairs=pairs)

    return _publish("transparency_map", out, write)


# --- the prediction of a scenario --------------------------------------------------------------
def scenario_models(
    robot: RobotModel, controller: ControllerSpec, k_e: float, k_h: float, delay_samples: int = 0
) -> dict[str, LoopModel]:
    """The robot's G continuous and sampled, and with the drilling scene the robot as simulated
    (board ``k_e``, hand ``k_h`` [N/m])."""
    spec = load_robot_spec(robot.name)
    g = scenario_cost_plant(robot, controller)
    filt = FilterSettings.of(controller)
    sampling = Sampling.of(controller, delay_samples)
    rate = f"{controller.admittance_rate_hz:g} Hz"
    of = " (paper's G)" if spec.plant == "paper" else ""
    out: dict[str, LoopModel] = {
        f"continuous{of}": ScalarLoop(g, filt=filt, label="continuous"),
        f"sampled at {rate}{of}": ScalarLoop(g, filt=filt, sampling=sampling, label="sampled"),
    }
    if spec.source == "mjcf":
        opts = SimPlantOptions(delay_samples=delay_samples)
        out[f"robot as simulated (sim plant, sampled at {rate})"] = sim_loop(
            robot, opts, controller, k_e=k_e, label=f"{robot.name} as simulated", k_h_max=k_h
        )
    return out


def scenario_of(human: HumanParams, material: Material) -> Scenario:
    """The equivalent impedance of an operator on a workpiece (k_eq = k_e + k_h, ...)."""
    return Scenario(m_h=human.m_h, b_h=human.b_h, k_h=human.k_h, k_e=material.k_e, b_e=material.b_e)


def predict(
    m: float,
    b: float,
    material: str | Material = "strand_board",
    human: str | HumanParams = "human",
    controller: str | Path | ControllerSpec | None = None,
    robot: str | RobotModel = DEFAULT_ROBOT,
    config: str | Path | AnalysisConfig | None = None,
) -> ScenarioPrediction:
    """:func:`predict_scenario` of (m [kg], b [N*s/m]); each argument a name, file or object;
    InputError: a bad pair, file or value."""
    m, b = check_pair(m, b)
    mat = material if isinstance(material, Material) else load_material(material)
    hum = human if isinstance(human, HumanParams) else load_human(human)
    spec = controller if isinstance(controller, ControllerSpec) else load_controller_spec(
        controller)  # fmt: skip
    if isinstance(config, AnalysisConfig):
        cfg, source = dataclasses.replace(config, controller=spec), "the given settings"
    else:
        cfg, source = load_analysis_config(config, controller=spec), config_source(
            config, "analysis")  # fmt: skip
    rob = robot if isinstance(robot, RobotModel) else load_named_robot(robot)
    models = scenario_models(rob, spec, mat.k_e, hum.k_h, cfg.sampled.delay_samples)
    return predict_scenario(m, b, scenario_of(hum, mat), models, cfg, bounds_source=source,
                            cost_plant=scenario_cost_plant(rob, spec))  # fmt: skip


def scenario_cost_plant(robot: RobotModel, controller: ControllerSpec) -> Plant:
    """G of a scenario's transparency cost: the robot's own, as its maps use it."""
    return _cost_plant(resolve_plant(robot.name, None, controller))


# --- own pairs against the simulated boundary (empirical_map.py) -------------------------------
def _at_mass(masses: np.ndarray, values: np.ndarray, m: float) -> tuple[float | None, str]:
    """``values`` (over ascending ``masses``) linearly interpolated at ``m``: (value, "") or
    (None, why not): outside the masses, or no boundary at a neighbouring mass."""
    masses = np.asarray(masses, dtype=float)
    near = np.flatnonzero(np.isclose(m, masses))
    if masses.size == 1 and not near.size:
        return None, f"m = {m:g} kg is not the one mass searched ({masses[0]:g} kg)"
    if masses.size > 1 and not masses[0] <= m <= masses[-1]:
        return None, (f"m = {m:g} kg is outside the masses searched "
                      f"({masses[0]:g}..{masses[-1]:g} kg)")  # fmt: skip
    if near.size:
        v = float(values[near[0]])
    else:
        j = int(np.searchsorted(masses, m))
        w = (m - masses[j - 1]) / (masses[j] - masses[j - 1])
        v = (1.0 - w) * float(values[j - 1]) + w * float(values[j])
    if not np.isfinite(v):
        return None, "no simulated boundary at a neighbouring mass (no bracket)"
    return v, ""


def empirical_pair_entries(
    bmap: BoundaryMap, pairs: Mapping[str, AdmittanceSet]
) -> dict[str, dict[str, Any]]:
    """Per pair and corner: the simulated b_min interpolated at its m, the analysis' b_min there
    and whether b lies above (None: no boundary at m); ``above_everywhere`` over the corners."""
    ref = bmap.curves[bmap.reference]
    out: dict[str, dict[str, Any]] = {}
    for name, s in pairs.items():
        rows = []
        for i, c in enumerate(bmap.corners):
            b_sim, why = _at_mass(bmap.masses, bmap.b_sim[i], s.m)
            b_ref, _ = _at_mass(bmap.curve_m, ref[i], s.m)
            rows.append({
                "m_eq_kg": c.m_eq, "b_eq_N_s_per_m": c.b_eq, "b_sim_N_s_per_m": b_sim,
                "b_analysis_N_s_per_m": b_ref, "above": None if b_sim is None else s.b > b_sim,
                "note": why,
            })  # fmt: skip
        above = [r["above"] for r in rows]
        out[name] = {
            "m_kg": s.m, "b_N_s_per_m": s.b, "corners": rows,
            "above_everywhere": None if None in above else all(above),
        }  # fmt: skip
    return out


def format_empirical_pair_table(entries: Mapping[str, Mapping[str, Any]], title: str = "") -> str:
    """Console table of :func:`empirical_pair_entries`: one row per pair and corner."""
    head = (f"{'pair':<12} {'m':>7} {'b':>8} | {'corner':<28} {'b_sim':>8} {'analysis':>8} | "
            f"{'above the simulated boundary'}")  # fmt: skip
    units = f"{'':<12} {'[kg]':>7} {'[N·s/m]':>8} | {'':<28} {'[N·s/m]':>8} {'[N·s/m]':>8} |"
    rows = ([title] if title else []) + [head, units]
    for name, e in entries.items():
        for k, r in enumerate(e["corners"]):
            c = Corner(m_eq=r["m_eq_kg"], b_eq=r["b_eq_N_s_per_m"])
            lead = (f"{name:<12} {e['m_kg']:7g} {e['b_N_s_per_m']:8g}" if k == 0
                    else f"{'':<12} {'':>7} {'':>8}")  # fmt: skip
            b_sim, b_ref = r["b_sim_N_s_per_m"], r["b_analysis_N_s_per_m"]
            verdict = ("n/a: " + r["note"]) if r["above"] is None else (
                "yes" if r["above"] else "NO")  # fmt: skip
            rows.append(
                f"{lead} | {c.label:<28} {'-' if b_sim is None else f'{b_sim:.1f}':>8} "
                f"{'-' if b_ref is None else f'{b_ref:.1f}':>8} | {verdict}"
            )
    return "\n".join(rows)


def write_empirical_map(
    bmap: BoundaryMap,
    folder: str | Path,
    pairs: Mapping[str, AdmittanceSet] | None = None,
    configuration: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """The record written to ``folder`` as ``empirical_map.json``, with ``empirical_map.png``."""
    folder, sets, pairs = Path(folder), load_sets(), dict(pairs or {})
    rep = boundary_report(bmap) | {
        "sets": empirical_pair_entries(bmap, sets),
        "pairs": empirical_pair_entries(bmap, pairs),
    }
    rep = to_jsonable(with_provenance(rep, configuration))
    write_json(folder / "empirical_map.json", rep)
    plot_boundary_map(
        bmap, folder / "empirical_map.png", mark=lambda ax: mark_sets(ax, sets, pairs)
    )
    return rep
