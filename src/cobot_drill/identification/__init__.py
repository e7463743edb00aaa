"""Sine-sweep identification of the joints' T_i(s) and of the robot's G(s) (paper's
Identification Method): measure (:mod:`.sweep`), fit 2/1 models (:mod:`.fit`), combine into
G = Σ k_i T_i (:mod:`.plant`), write figures and JSON (:mod:`.report`)."""

from cobot_drill.identification.fit import Fit21, FitError, fit_tf21, tf21_response
from cobot_drill.identification.plant import PlantG, jacobian_k, robot_plant
from cobot_drill.identification.report import (
    Identification,
    comparison_table,
    identify,
    to_json,
    write_outputs,
)
from cobot_drill.identification.sweep import (
    IdentificationError,
    JointFRF,
    SweepConfig,
    SweepResult,
    plan_experiments,
    run_sweep,
)

__all__ = [
    "Fit21",
    "FitError",
    "Identification",
    "IdentificationError",
    "JointFRF",
    "PlantG",
    "SweepConfig",
    "SweepResult",
    "comparison_table",
    "fit_tf21",
    "identify",
    "jacobian_k",
    "plan_experiments",
    "robot_plant",
    "run_sweep",
    "tf21_response",
    "to_json",
    "write_outputs",
]
