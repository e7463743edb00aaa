"""Fault scenarios: ``scenarios/faults/*.toml`` (``[scenario]``, ``[sensor]``, ``[command]``;
strict), each run as trials of some sets; per trial the safety stop, finiteness and a log digest."""

from __future__ import annotations

import dataclasses
import hashlib
from pathlib import Path
from typing import Any

import numpy as np

from cobot_drill.config import check_params, from_table, load_toml, param, require_tables
from cobot_drill.control.admittance import AdmittancePair
from cobot_drill.control.parameter_sets import load_sets
from cobot_drill.control.safety import oscillation_window_rms
from cobot_drill.control.spec import ControllerSpec
from cobot_drill.errors import ConfigError
from cobot_drill.experiments.trial import DrillingTrial, TrialOutcome, load_trial_config
from cobot_drill.model.robot import RobotModel
from cobot_drill.resources import scenarios_dir
from cobot_drill.run.converters import (
    FAULT_SETS,
    fault_scenario_files,  # noqa: F401 (the scenarios' list, read here by their users)
    fault_trial_labels,
)
from cobot_drill.world.faults import FAULT_TABLES, FaultConfig, fault_config_from_tables
from cobot_drill.world.human import load_human
from cobot_drill.world.workpiece import load_material


@dataclasses.dataclass(frozen=True)
class ScenarioHeader:
    """The ``[scenario]`` table."""

    description: str = ""
    sets: tuple[str, ...] = FAULT_SETS
    pairs: tuple[tuple[float, float], ...] = ()
    human: str = "human"
    material: str = "strand_board"
    seed: int = param(0, lo=0, hi=2**31)
    max_duration_s: float = param(25.0, lo=0.5, hi=600.0, unit="s")

    def __post_init__(self) -> None:
        check_params(self)


@dataclasses.dataclass(frozen=True)
class FaultScenario:
    """A scenario file: its name (the file's stem), its header and its faults."""

    name: str
    header: ScenarioHeader
    faults: FaultConfig

    def labels(self) -> tuple[str, ...]:
        """The labels of its trials, in order: the sets, then ``m<m>_b<b>`` per extra pair."""
        return fault_trial_labels(self.header.sets, self.header.pairs)


def load_fault_scenario(path: str | Path) -> FaultScenario:
    """One scenario file (bare names: in ``scenarios/faults/``); ConfigError names what is wrong."""
    p = Path(path)
    if p.suffix != ".toml":  # a bare name: a file of scenarios/faults/
        p = scenarios_dir() / "faults" / p.with_suffix(".toml")
    data = load_toml(p)
    src = str(p)
    require_tables(data, source=src, allowed=("scenario", *FAULT_TABLES), required=("scenario",))
    header = from_table(ScenarioHeader, data["scenario"], source=src, section="scenario")
    known = load_sets()
    for s in header.sets:
        if s not in known:
            raise ConfigError(
                f"{src}: [scenario].sets: unknown set {s!r}; valid: {', '.join(known)}"
            )
    if not header.sets and not header.pairs:
        raise ConfigError(f"{src}: [scenario] names no trial (give sets or pairs)")
    checks = [(f"pairs[{i}]", AdmittancePair, pair) for i, pair in enumerate(header.pairs)]
    checks += [(f"material = {header.material!r}", load_material, (header.material,))]
    checks += [(f"human = {header.human!r}", load_human, (header.human,))]
    for what, check, args in checks:
        try:
            check(*args)
        except ConfigError as exc:
            raise ConfigError(f"{src}: [scenario].{what}: {exc}") from None
    return FaultScenario(p.stem, header, fault_config_from_tables(data, src))


@dataclasses.dataclass(frozen=True)
class ScenarioTrial:
    """One trial of a scenario: what happened and how to check it again."""

    label: str
    m: float
    b: float
    completed: bool
    safety_stop: str | None
    stop_time: float | None
    final_depth_mm: float
    max_osc_rms_mm_s: float
    finite: bool
    digest: str
    fault_counts: dict[str, int]


def _digest(o: TrialOutcome) -> str:
    h = hashlib.sha256()
    for a in (o.log.data, o.log.q_ref, o.log.qpos):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def run_fault_scenario(
    robot: RobotModel,
    scenario: FaultScenario,
    only: tuple[str, ...] | None = None,
    controller: ControllerSpec | None = None,
) -> list[ScenarioTrial]:
    """One trial per set/pair of ``scenario`` (``only``: those labels; ConfigError if unknown)."""
    h = scenario.header
    if only is not None:
        unknown = [x for x in only if x not in scenario.labels()]
        if unknown:
            raise ConfigError(
                f"scenario {scenario.name!r} has no trial {unknown[0]!r}; its trials: "
                + ", ".join(scenario.labels())
            )
    cfg = dataclasses.replace(load_trial_config(), max_duration_s=h.max_duration_s)
    human = load_human(h.human)
    material = load_material(h.material)
    sets = load_sets()
    mb = [(sets[s].m, sets[s].b) for s in h.sets] + list(h.pairs)
    out = []
    for label, (m, b) in zip(scenario.labels(), mb, strict=True):
        if only is not None and label not in only:
            continue
        trial = DrillingTrial(
            robot, AdmittancePair(m=m, b=b), human, material, cfg, controller, scenario.faults
        )
        o = trial.run(1, np.random.default_rng([h.seed, 1]))
        data = np.delete(o.log.data, list(o.log.as_dict()).index("x_plan"), axis=1)
        rms = oscillation_window_rms(o.log["v"], o.rate_hz, 0.2)  # over 0.2 s windows
        out.append(
            ScenarioTrial(
                label=label,
                m=m,
                b=b,
                completed=o.completed,
                safety_stop=o.safety_stop.value if o.safety_stop else None,
                stop_time=o.stop_time,
                final_depth_mm=o.final_depth * 1e3,
                max_osc_rms_mm_s=(float(rms.max()) if rms.size else 0.0) * 1e3,
                finite=bool(np.all(np.isfinite(data)) and np.all(np.isfinite(o.log.qpos))),
                digest=_digest(o),
                fault_counts=dict(o.fault_counts),
            )
        )
    return out


def scenario_report(scenario: FaultScenario, trials: list[ScenarioTrial]) -> dict[str, Any]:
    return {
        "scenario": scenario.name,
        "description": scenario.header.description,
        "material": scenario.header.material,
        "human": scenario.header.human,
        "faults": dataclasses.asdict(scenario.faults),
        "trials": [dataclasses.asdict(t) for t in trials],
    }
