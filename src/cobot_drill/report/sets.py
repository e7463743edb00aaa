"""A set of trials' outputs: ``summary.json`` (SI units, unit-suffixed keys, configuration and
provenance; docs/report.md), one ``trial_XX.npz`` per trial (its signals and a ``units`` array),
figures and the console table."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from cobot_drill.analysis.assess import ScenarioPrediction
from cobot_drill.control.safety import SafetyLimits, StopReason
from cobot_drill.experiments.metrics import TrialMetrics
from cobot_drill.experiments.session import SetResult
from cobot_drill.experiments.trial import AXIS_SIGNALS, SIGNALS, TrialPhase
from cobot_drill.report.trial_figures import plot_set_signals
from cobot_drill.run.outputs import to_jsonable, write_json
from cobot_drill.run.provenance import record_of, with_provenance
from cobot_drill.world.human import Phase

#: TrialMetrics field -> (key in summary.json, factor to SI). Every field is listed (a test
#: checks), so a new metric cannot reach the file without its unit.
TRIAL_KEYS: dict[str, tuple[str, float]] = {
    "rep": ("rep", 1.0),
    "hole": ("hole", 1.0),
    "completed": ("completed", 1.0),
    "safety_stop": ("safety_stop", 1.0),
    "stop_time_s": ("stop_time_s", 1.0),
    "depth_mm": ("depth_m", 1e-3),
    "depth_error_mm": ("depth_error_m", 1e-3),
    "A_V": ("A_V_m_per_s", 1.0),
    "A_V_rms": ("A_V_rms_m_per_s", 1.0),
    "A_V_broadband": ("A_V_broadband_m_per_s", 1.0),
    "depth_overshoot_mm": ("depth_overshoot_m", 1e-3),
    "contact_losses": ("contact_losses", 1.0),
    "E_h_drive": ("E_h_drive_J", 1.0),
    "E_h_pen": ("E_h_pen_J", 1.0),
    "mean_F_h_drive": ("mean_F_h_drive_N", 1.0),
    "mean_v_drive": ("mean_v_drive_m_per_s", 1.0),
    "peak_F_int": ("peak_F_int_N", 1.0),
    "duration_s": ("duration_s", 1.0),
    "duration_drive_s": ("duration_drive_s", 1.0),
    "duration_pen_s": ("duration_pen_s", 1.0),
    "duration_withdraw_s": ("duration_withdraw_s", 1.0),
    "lateral_error_at_contact_mm": ("lateral_error_at_contact_m", 1e-3),
    "path_deviation_max_mm": ("path_deviation_max_m", 1e-3),
    "A_V_lateral": ("A_V_lateral_m_per_s", 1.0),
    "mean_F_h_lateral_drive": ("mean_F_h_lateral_drive_N", 1.0),
}
#: The hand-guiding task's metrics: in a record only when the trial was one.
GUIDE_FIELDS = ("lateral_error_at_contact_mm", "path_deviation_max_mm", "A_V_lateral",
                "mean_F_h_lateral_drive")  # fmt: skip

#: Phase codes of the logs -> names (the system's task phase, and the operator's).
PHASE_NAMES: dict[int, str] = {int(p): p.name.lower() for p in TrialPhase}
HUMAN_PHASE_NAMES: dict[int, str] = {int(p): p.name.lower() for p in Phase}
#: Safety stops that mean the loop oscillated.
OSCILLATION_STOPS = (StopReason.OSCILLATION.value, StopReason.SUSTAINED_OSCILLATION.value)


def trial_record(m: TrialMetrics, seed: int) -> dict[str, Any]:
    """One trial's metrics under SI keys (:data:`TRIAL_KEYS`) and its generator's seed."""
    out: dict[str, Any] = {}
    guided = m.path_deviation_max_mm is not None
    for f in dataclasses.fields(m):
        if f.name in GUIDE_FIELDS and not guided:
            continue
        key, scale = TRIAL_KEYS[f.name]
        v = getattr(m, f.name)
        out[key] = v * scale if scale != 1.0 and v is not None else v
    out["rng_seed"] = [seed, m.rep]
    return out


def set_configuration(result: SetResult) -> dict[str, Any]:
    """The resolved configuration a set ran with (what :class:`SetResult` knows)."""

    def rec(x: Any) -> Any:
        return None if x is None else record_of(x)

    return {
        "robot": result.robot,
        "controller": rec(result.controller),
        "material": rec(result.material),
        "operator": rec(result.human),
        "trial": rec(result.config),
        "task": "drill" if result.guide is None else {"guide": rec(result.guide)},
        "admittance": {"m_kg": result.admittance.m, "b_N_s_per_m": result.admittance.b},
        "seeds": {
            "seed": result.seed,
            "trials": "numpy.random.default_rng([seed, rep])",
            "reps": result.n,
        },
    }


def summary_dict(
    result: SetResult, extra: Mapping[str, Any] | None = None,
    configuration: Mapping[str, Any] | None = None,
) -> dict:  # fmt: skip
    """The ``summary.json`` of a set (docs/report.md); ``configuration`` overrides the result's."""
    series = {
        "files": [f"trial_{rep:02d}.npz" for rep in range(len(result.outcomes))],
        "rate_hz": result.outcomes[0].rate_hz if result.outcomes else None,
        "signal_units": {k: _unit(k) for k in SIGNALS},
        **({"task_axis_signals": {k: _unit(k) for k in AXIS_SIGNALS}} if result.guide else {}),
        "phase_names": {str(k): v for k, v in PHASE_NAMES.items()},
        "human_phase_names": {str(k): v for k, v in HUMAN_PHASE_NAMES.items()},
        "joint_arrays": {k: NPZ_UNITS[k] for k in ("q_ref", "q", "qpos")},
    }
    d: dict[str, Any] = {
        "set": result.name,
        "m_kg": result.admittance.m,
        "b_N_s_per_m": result.admittance.b,
        "seed": result.seed,
        "trials": [trial_record(m, result.seed) for m in result.metrics],
        "time_series": series,
        **(extra or {}),
    }
    config = set_configuration(result) | dict(configuration or {})
    return to_jsonable(with_provenance(d, config))


def write_set(
    result: SetResult, out_dir: Path, extra: Mapping[str, Any] | None = None,
    configuration: Mapping[str, Any] | None = None,
) -> None:  # fmt: skip
    """``summary.json``, one ``trial_XX.npz`` of time series per trial, and figures."""
    out_dir.mkdir(parents=True, exist_ok=True)
    write_json(out_dir / "summary.json", summary_dict(result, extra, configuration))
    for rep, outcome in enumerate(result.outcomes):
        arrays = outcome.log.as_dict()
        for key, names in (("phase", PHASE_NAMES), ("human_phase", HUMAN_PHASE_NAMES)):
            if key in arrays:
                code = np.asarray(arrays[key]).astype(np.int8)
                arrays[f"{key}_code"] = code
                named = [names.get(int(x), str(int(x))) for x in code]
                arrays[key] = np.array(named) if code.size else np.array([], str)
        if "saturated" in arrays:
            arrays["saturated"] = np.asarray(arrays["saturated"]).astype(bool)
        events = outcome.log.events
        arrays |= {
            "event_t": np.array([e.t for e in events]),
            "event_kind": np.array([e.kind.value for e in events]),
            "event_text": np.array([e.text for e in events]),
        }
        np.savez_compressed(out_dir / f"trial_{rep:02d}.npz", units=npz_units(arrays), **arrays)
    plot_set_signals(result, out_dir / "signals.png")


#: Units of the arrays of ``trial_XX.npz`` that are not logged signals.
NPZ_UNITS: dict[str, str] = {
    "phase": "name",
    "human_phase": "name",
    "phase_code": "code (see summary.json phase_names)",
    "human_phase_code": "code (see summary.json human_phase_names)",
    "saturated": "bool",
    "event_t": "s",
    "event_kind": "name",
    "event_text": "text",
    "q_ref": "rad",
    "q": "rad",
    "qpos": "MuJoCo qpos (m, rad)",
}


def npz_units(arrays: Mapping[str, Any]) -> np.ndarray:
    """(n, 2) strings name, unit (``-``: dimensionless); KeyError for an array of no known unit."""
    return np.array([(k, _unit(k)) for k in arrays], dtype=str).reshape(-1, 2)


def _unit(name: str) -> str:
    """The unit of a logged signal or npz array: one table for summary.json and the npz."""
    if name in NPZ_UNITS:
        return NPZ_UNITS[name]
    return AXIS_SIGNALS[name] if name in AXIS_SIGNALS else (SIGNALS[name] or "-")


def min_contact_s(limits: SafetyLimits | None = None) -> float:
    """The contact time [s] a trial needs to show an oscillation: max(growth_windows + 1,
    sustained_windows) x osc_window_s of the safety limits (default 4 x 0.2 s)."""
    lim = limits or SafetyLimits()
    return max(lim.growth_windows + 1, lim.sustained_windows) * lim.osc_window_s


def observed(result: SetResult) -> tuple[bool | None, str]:
    """(True: a trial was stopped for oscillation, False: trials long enough in contact did not
    oscillate, None: no evidence) and a phrase for the message."""
    ms = result.metrics
    osc = [m for m in ms if m.safety_stop in OSCILLATION_STOPS]
    other = sorted({m.safety_stop for m in ms if m.safety_stop and m.safety_stop not in
                    OSCILLATION_STOPS})  # fmt: skip
    av = max((m.A_V for m in ms), default=0.0) * 1e3
    tail = f"; other safety stops: {', '.join(other)}" if other else ""
    if other and all(m.safety_stop for m in ms) and not osc:
        tail += " (every trial ended in a safety stop: they say little about stability)"
    if osc:
        when = ", ".join(f"{m.safety_stop} at {m.stop_time_s:.1f} s" for m in osc)
        return True, f"{len(osc)} of {len(ms)} trial(s) were stopped for oscillation ({when}){tail}"
    need = min_contact_s(result.config.safety if result.config is not None else None)
    seen = [m for m in ms if m.duration_pen_s >= need]
    if not seen:
        longest = max((m.duration_pen_s for m in ms), default=0.0)
        depth = max((m.depth_mm for m in ms), default=0.0)
        done = sum(m.completed for m in ms)
        return None, (
            f"no trial was in contact with the board long enough to show an oscillation "
            f"({len(ms)} trial(s), {done} completed: longest contact {longest:.2f} s, the safety "
            f"monitor needs {need:.2f} s; depth at most {depth:.2f} mm){tail}"
        )
    few = ""
    if len(seen) < len(ms):
        few = f", {len(ms) - len(seen)} without {need:.2f} s of contact say nothing"
    return False, (
        f"no trial oscillated ({len(seen)} trial(s) in contact for at least {need:.2f} s{few}, "
        f"no oscillation stop, A_V at most {av:.2f} mm/s){tail}"
    )


def prediction_vs_trials(prediction: ScenarioPrediction, result: SetResult) -> str:
    """One line: the trials' evidence (:func:`observed`) against the prediction's verdicts, or
    "inconclusive", naming why, without evidence."""
    oscillated, seen = observed(result)
    if oscillated is None:
        said = "; ".join(
            f"{v.label}: {'stable' if v.stable else 'unstable'}" for v in prediction.verdicts
        )
        return f"prediction vs trials: inconclusive: {seen}; the prediction ({said}) is untested"
    return prediction.compare(oscillated, seen)


def format_table(result: SetResult) -> str:
    """Console table of the trials' metrics."""
    head = (
        f"{'rep':>3} {'hole':>4} {'done':>5} {'depth':>7} {'eps':>6} {'A_V':>8} {'A_V rms':>8} "
        f"{'lost':>4} {'F_h drv':>8} {'v drv':>7} {'E_h drv':>8} {'E_h pen':>8} {'F_int pk':>8} "
        f"{'time':>6}  stop"
    )
    units = (
        f"{'':>3} {'':>4} {'':>5} {'[mm]':>7} {'[mm]':>6} {'[mm/s]':>8} {'[mm/s]':>8} {'':>4} "
        f"{'[N]':>8} {'[mm/s]':>7} {'[J]':>8} {'[J]':>8} {'[N]':>8} {'[s]':>6}"
    )
    rows = [head, units]
    for m in result.metrics:
        rows.append(
            f"{m.rep:>3} {m.hole:>4} {'yes' if m.completed else 'no':>5} {m.depth_mm:7.2f} "
            f"{m.depth_error_mm:6.2f} {m.A_V * 1e3:8.3f} {m.A_V_rms * 1e3:8.3f} "
            f"{m.contact_losses:>4} {m.mean_F_h_drive:8.1f} {m.mean_v_drive * 1e3:7.1f} "
            f"{m.E_h_drive:8.2f} {m.E_h_pen:8.2f} {m.peak_F_int:8.1f} {m.duration_s:6.1f}  "
            f"{m.safety_stop or '-'}"
        )
    guided = [m for m in result.metrics if m.path_deviation_max_mm is not None]
    if guided:
        rows += ["", "hand guiding (across the drilling direction):",
                 f"{'rep':>3} {'aim err':>8} {'path dev':>8} {'A_V lat':>8} {'F_h lat':>8}",
                 f"{'':>3} {'[mm]':>8} {'[mm]':>8} {'[mm/s]':>8} {'[N]':>8}"]  # fmt: skip
        for m in guided:
            aim = m.lateral_error_at_contact_mm
            aim = "-" if aim is None else f"{aim:.2f}"
            rows.append(f"{m.rep:>3} {aim:>8} {m.path_deviation_max_mm:8.1f} "
                        f"{m.A_V_lateral * 1e3:8.3f} {m.mean_F_h_lateral_drive:8.1f}")  # fmt: skip
    return "\n".join(rows)
