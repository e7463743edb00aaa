"""LTI stability and transparency analysis of the human–robot–environment loop, from transfer
functions alone (no simulator); paper sections "The Closed-Loop System", "Stability Analysis",
"Transparency" (docs/analysis.md)."""

import importlib
from typing import Any

#: Submodule -> the names exported from it, each imported when first used (the settings loader
#: then does not load python-control and SciPy's signal processing).
_EXPORTS = {
    "assess": "PairAssessment assess_pair",
    "errors": "AnalysisError",
    "hurwitz": "hurwitz_stable",
    "loop": "CharPoly Corner Loop LoopTerms ScalarLoop admittance_digital butterworth_analog "
    "butterworth_digital",
    "plant": "Plant load_plant paper_plant plant_from_spec",
    "settings": "AnalysisConfig Bounds CostSettings FilterSettings Sampling load_analysis_config",
    "stability": "CornerMap MapGrid StabilityMap corners_from_bounds model_stability_map "
    "robustness_map stability_map",
    "transparency": "TransparencyMap cost_frequencies_hz cost_map cost_weights parasitic_cost "
    "parasitic_impedance transparency_map",
}
_LAZY = {
    name: f"cobot_drill.analysis.{mod}" for mod, names in _EXPORTS.items() for name in names.split()
}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    """The exported names of :data:`_EXPORTS`, imported on first use (PEP 562)."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'cobot_drill.analysis' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
