"""cobot_drill: a MuJoCo testbed for admittance-controlled collaborative drilling (KUKA iiwa 7).

Implements Aydin, Sirintuna, Basdogan, "Towards Collaborative Drilling with a Cobot Using
Admittance Controller", and goes beyond it. See README.md for the data flow.

The main entry points are exported here, each imported when first used (so ``import cobot_drill``
loads neither the simulator nor the plotting stack):

* experiments: :func:`run_trial` (one trial, one call), :func:`run_trials`, :func:`run_set`,
  batched (B trials through one loop, each bit for bit alone): :func:`run_batch`,
  :func:`run_sets`; :func:`compute_metrics`;
* the prediction of a scenario: :func:`predict` (continuous, sampled, the robot as simulated),
  :func:`assess_pair`, :func:`worst_case`;
* maps: :func:`stability_map`, :func:`transparency_map`, :class:`MapGrid`, :func:`paper_plant`;
* figures (each takes an optional matplotlib Axes and returns it): :func:`plot_stability`,
  :func:`plot_field`, :func:`plot_transparency`, :func:`plot_set_signals`, :func:`plot_bars`,
  :func:`plot_normalised_signals`;
* configuration: :func:`load_material`, :func:`load_human`, :func:`load_trial_config`,
  :func:`load_controller_spec`, :func:`load_analysis_config`, :func:`load_robot`,
  :func:`get_set`, :func:`load_sets` and their dataclasses.
"""

from __future__ import annotations

import importlib
import os
from typing import Any

# One OpenBLAS thread unless the user says otherwise (set before NumPy loads OpenBLAS, which reads
# it once): the loops' matrices are tiny, and idle BLAS threads spin after each threaded call -
# a set-II trial took 0.33 s of CPU for 0.23 s of wall, and a process pool's workers spun against
# each other on two cores (README, "Performance").
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from cobot_drill.errors import (
    CobotDrillError,
    ConfigError,
    InputError,
    KinematicsError,
    ModelError,
    RunError,
)

#: Exported name -> the module that defines it (imported on first use).
_LAZY: dict[str, str] = {
    "THETA_NOM": "cobot_drill.constants",
    "IKOptions": "cobot_drill.model.kinematics",
    "Kinematics": "cobot_drill.model.kinematics",
    "RobotModel": "cobot_drill.model.robot",
    "load_mujoco": "cobot_drill.model.robot",
    "load_pinocchio": "cobot_drill.model.robot",
    "load_robot": "cobot_drill.model.robots",
    "run_trial": "cobot_drill.experiments.api",
    "run_trials": "cobot_drill.experiments.api",
    "run_batch": "cobot_drill.experiments.api",
    "TrialResult": "cobot_drill.experiments.api",
    "run_set": "cobot_drill.experiments.session",
    "run_sets": "cobot_drill.experiments.session",
    "SetPlan": "cobot_drill.experiments.session",
    "SetResult": "cobot_drill.experiments.session",
    "compute_metrics": "cobot_drill.experiments.metrics",
    "TrialMetrics": "cobot_drill.experiments.metrics",
    "DrillingTrial": "cobot_drill.experiments.trial",
    "TrialBatch": "cobot_drill.experiments.trial",
    "TrialConfig": "cobot_drill.experiments.trial",
    "load_trial_config": "cobot_drill.experiments.trial",
    "GuideConfig": "cobot_drill.experiments.guide",
    "load_guide_config": "cobot_drill.experiments.guide",
    "predict": "cobot_drill.report.maps",
    "Scenario": "cobot_drill.analysis.assess",
    "ScenarioPrediction": "cobot_drill.analysis.assess",
    "predict_scenario": "cobot_drill.analysis.assess",
    "assess_pair": "cobot_drill.analysis.assess",
    "worst_case": "cobot_drill.analysis.robustness",
    "UncertaintyBox": "cobot_drill.analysis.box",
    "Corner": "cobot_drill.analysis.loop",
    "MapGrid": "cobot_drill.analysis.stability",
    "stability_map": "cobot_drill.analysis.stability",
    "corners_from_bounds": "cobot_drill.analysis.stability",
    "transparency_map": "cobot_drill.analysis.transparency",
    "paper_plant": "cobot_drill.analysis.plant",
    "AnalysisConfig": "cobot_drill.analysis.settings",
    "Bounds": "cobot_drill.analysis.settings",
    "load_analysis_config": "cobot_drill.analysis.settings",
    "plot_stability": "cobot_drill.analysis.figures",
    "plot_field": "cobot_drill.analysis.figures",
    "plot_transparency": "cobot_drill.analysis.figures",
    "plot_set_signals": "cobot_drill.report.trial_figures",
    "plot_bars": "cobot_drill.report.compare",
    "plot_normalised_signals": "cobot_drill.report.compare",
    "check_findings": "cobot_drill.report.compare",
    "write_set": "cobot_drill.report.sets",
    "AdmittancePair": "cobot_drill.control.admittance",
    "ControllerSpec": "cobot_drill.control.spec",
    "load_controller_spec": "cobot_drill.control.spec",
    "AdmittanceSet": "cobot_drill.control.parameter_sets",
    "get_set": "cobot_drill.control.parameter_sets",
    "load_sets": "cobot_drill.control.parameter_sets",
    "HumanParams": "cobot_drill.world.human",
    "load_human": "cobot_drill.world.human",
    "Material": "cobot_drill.world.workpiece",
    "load_material": "cobot_drill.world.workpiece",
}

#: Exported under another name than the defining module's.
_RENAMED = {"load_robot": "load_named_robot"}

__all__ = [
    "CobotDrillError",
    "ConfigError",
    "InputError",
    "KinematicsError",
    "ModelError",
    "RunError",
    *sorted(_LAZY),
]
__version__ = "0.1.0"


def __getattr__(name: str) -> Any:
    """The lazily exported names of :data:`_LAZY` (PEP 562)."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'cobot_drill' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), _RENAMED.get(name, name))
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
