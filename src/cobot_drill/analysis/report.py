"""JSON reports of the maps: no NaN or infinity (null), keys with SI units, boolean maps indexed
``[i_m][i_b]``; ``b_min_N_s_per_m`` the grid's staircase, ``boundary_curves`` bisected."""

from __future__ import annotations

from typing import Any

import numpy as np

from cobot_drill.analysis.figures import BoundaryCurves
from cobot_drill.analysis.plant import Plant
from cobot_drill.analysis.settings import AnalysisConfig
from cobot_drill.analysis.stability import StabilityMap
from cobot_drill.analysis.transparency import TransparencyMap
from cobot_drill.run.outputs import to_jsonable


def _corner_entries(smap: StabilityMap) -> list[dict[str, Any]]:
    return [
        {
            "m_eq_kg": cm.corner.m_eq,
            "b_eq_N_s_per_m": cm.corner.b_eq,
            "stable": cm.stable.tolist(),
            "b_min_N_s_per_m": to_jsonable(cm.b_min),
        }
        for cm in smap.corners
    ]


def curves_entry(curves: BoundaryCurves) -> dict[str, Any]:
    return {
        "method": "lowest stable b by bisection between grid points",
        "tol_N_s_per_m": curves.tol_N_s_per_m,
        "m_kg": curves.m.tolist(),
        "index_order": ["corner", "m"],
        "b_min_N_s_per_m": to_jsonable(curves.corners),
        "robust_b_min_N_s_per_m": to_jsonable(curves.robust),
    }


def stability_report(
    smap: StabilityMap,
    sets: dict[str, dict[str, Any]],
    plant: Plant,
    discrete: StabilityMap | None = None,
    robustness: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    *,
    pairs: dict[str, dict[str, Any]] | None = None,
    curves: BoundaryCurves | None = None,
    discrete_curves: BoundaryCurves | None = None,
) -> dict[str, Any]:
    """The ``stability_map.json`` content (``sets``/``pairs``: the entries of the paper's sets
    and of a researcher's own pairs)."""
    rep: dict[str, Any] = {
        "k_eq_N_per_m": smap.k_eq,
        "plant": plant.source,
        "index_order": ["m", "b"],
        "m_kg": smap.m.tolist(),
        "b_N_s_per_m": smap.b.tolist(),
        "corners": _corner_entries(smap),
        "robust": smap.robust.tolist(),
        "robust_b_min_N_s_per_m": to_jsonable(smap.robust_b_min),
        "sets": sets,
        "pairs": pairs or {},
    }
    if curves is not None:
        rep["boundary_curves"] = curves_entry(curves)
    if discrete is not None and discrete.sampling is not None:
        rep["discrete"] = {
            "fs_hz": discrete.sampling.fs_hz,
            "delay_samples": discrete.sampling.delay_samples,
            "admittance_method": discrete.sampling.admittance_method,
            "corners": _corner_entries(discrete),
            "robust_b_min_N_s_per_m": to_jsonable(discrete.robust_b_min),
        }
        if discrete_curves is not None:
            rep["discrete"]["boundary_curves"] = curves_entry(discrete_curves)
    if robustness is not None:
        m, b, gm = robustness
        rep["robustness"] = {
            "measure": "smallest gain margin over the corners [dB] (60 means >= 60)",
            "m_kg": m.tolist(),
            "b_N_s_per_m": b.tolist(),
            "min_gain_margin_db": to_jsonable(gm),
        }
    return rep


def transparency_report(
    tmap: TransparencyMap,
    sets: dict[str, dict[str, Any]],
    plant: Plant,
    config: AnalysisConfig,
    *,
    pairs: dict[str, dict[str, Any]] | None = None,
) -> dict[str, Any]:
    """The ``transparency_map.json`` content."""
    c = config.cost
    return {
        "k_eq_N_per_m": tmap.k_eq,
        "plant": plant.source,
        "index_order": ["m", "b"],
        "m_kg": tmap.m.tolist(),
        "b_N_s_per_m": tmap.b.tolist(),
        "cost_definition": {
            "formula": "C = sum_f W(f) log10 |dZ(j 2 pi f)| / sum_f W(f), |dZ| = 1/|G Y H| "
            "[N*s/m]: the W-weighted mean over the log-spaced f (independent of n_freq)",
            "f_min_hz": c.f_min_hz,
            "f_max_hz": c.f_max_hz,
            "n_freq": c.n_freq,
            "weight": f"|Butterworth order {c.weight_order} at {c.weight_fc_hz:g} Hz|",
        },
        "cost": to_jsonable(tmap.cost),
        "allowable": to_jsonable(tmap.allowable),
        "sets": sets,
        "pairs": pairs or {},
    }
