"""LTI stability and transparency analysis of the coupled human–robot–environment loop.

Independent of the simulator: it needs only transfer functions. Paper sections "The Closed-Loop
System", "Stability Analysis" and "Transparency". Entry points: :func:`stability_map`,
:func:`transparency_map`, :func:`assess_pair` (used before a trial) and
:func:`butterworth_digital` (re-exported from :mod:`cobot_drill.control.filters`: the force
filter the 500 Hz controller runs).
"""

from cobot_drill.analysis.assess import PairAssessment, assess_pair
from cobot_drill.analysis.errors import AnalysisError
from cobot_drill.analysis.hurwitz import hurwitz_stable, schur_stable
from cobot_drill.analysis.loop import (
    CharPoly,
    Corner,
    Loop,
    LoopTerms,
    ScalarLoop,
    admittance_digital,
    butterworth_analog,
    butterworth_digital,
)
from cobot_drill.analysis.plant import (
    Plant,
    load_plant,
    paper_phase_margin_deg,
    paper_plant,
    paper_weights,
    plant_from_spec,
)
from cobot_drill.analysis.settings import (
    AnalysisConfig,
    Bounds,
    CostSettings,
    FilterSettings,
    Sampling,
    load_analysis_config,
)
from cobot_drill.analysis.stability import (
    CornerMap,
    MapGrid,
    StabilityMap,
    corners_from_bounds,
    model_stability_map,
    robustness_map,
    stability_map,
)
from cobot_drill.analysis.transparency import (
    TransparencyMap,
    cost_frequencies_hz,
    cost_map,
    cost_weights,
    parasitic_cost,
    parasitic_impedance,
    transparency_map,
)

__all__ = [
    "AnalysisConfig",
    "AnalysisError",
    "Bounds",
    "CharPoly",
    "Corner",
    "CornerMap",
    "CostSettings",
    "FilterSettings",
    "Loop",
    "LoopTerms",
    "MapGrid",
    "PairAssessment",
    "Plant",
    "Sampling",
    "ScalarLoop",
    "StabilityMap",
    "TransparencyMap",
    "admittance_digital",
    "assess_pair",
    "butterworth_analog",
    "butterworth_digital",
    "corners_from_bounds",
    "cost_frequencies_hz",
    "cost_map",
    "cost_weights",
    "hurwitz_stable",
    "load_analysis_config",
    "load_plant",
    "model_stability_map",
    "paper_phase_margin_deg",
    "paper_plant",
    "paper_weights",
    "parasitic_cost",
    "parasitic_impedance",
    "plant_from_spec",
    "robustness_map",
    "schur_stable",
    "stability_map",
    "transparency_map",
]
