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

#: Module (under ``cobot_drill.``) -> the names exported from it, each imported when first used.
_EXPORTS = {
    "constants": "THETA_NOM",
    "model.kinematics": "IKOptions Kinematics",
    "model.robot": "RobotModel load_mujoco load_pinocchio",
    "model.robots": "load_robot",
    "experiments.api": "run_trial run_trials run_batch TrialResult",
    "experiments.session": "run_set run_sets SetPlan SetResult",
    "experiments.metrics": "compute_metrics TrialMetrics",
    "experiments.trial": "DrillingTrial TrialBatch TrialConfig load_trial_config",
    "experiments.guide": "GuideConfig load_guide_config",
    "report.maps": "predict",
    "analysis.assess": "Scenario ScenarioPrediction predict_scenario assess_pair",
    "analysis.robustness": "worst_case",
    "analysis.box": "UncertaintyBox",
    "analysis.loop": "Corner",
    "analysis.stability": "MapGrid stability_map corners_from_bounds",
    "analysis.transparency": "transparency_map",
    "analysis.plant": "paper_plant",
    "analysis.settings": "AnalysisConfig Bounds load_analysis_config",
    "analysis.figures": "plot_stability plot_field plot_transparency",
    "report.trial_figures": "plot_set_signals",
    "report.compare": "plot_bars plot_normalised_signals check_findings",
    "report.sets": "write_set",
    "control.admittance": "AdmittancePair",
    "control.spec": "ControllerSpec load_controller_spec",
    "control.parameter_sets": "AdmittanceSet get_set load_sets",
    "world.human": "HumanParams load_human",
    "world.workpiece": "Material load_material",
}
#: Exported name -> the module that defines it.
_LAZY = {name: f"cobot_drill.{mod}" for mod, names in _EXPORTS.items() for name in names.split()}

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
