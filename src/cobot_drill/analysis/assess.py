"""One pair's predicted stability, robustness and transparency before a trial: :func:`assess_pair`
(the paper's analysis) and :func:`predict_scenario` (several loop models). docs/analysis.md."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from cobot_drill.analysis.box import BoxPoint, UncertaintyBox
from cobot_drill.analysis.errors import AnalysisError
from cobot_drill.analysis.loop import Corner, ScalarLoop, check_pair
from cobot_drill.analysis.models import LoopModel, dominant
from cobot_drill.analysis.plant import Plant, paper_plant
from cobot_drill.analysis.rays import RayEngine
from cobot_drill.analysis.robustness import worst_case
from cobot_drill.analysis.settings import AnalysisConfig, Bounds
from cobot_drill.analysis.stability import corners_from_bounds
from cobot_drill.analysis.transparency import parasitic_cost
from cobot_drill.run.outputs import to_jsonable


@dataclasses.dataclass(frozen=True)
class PairAssessment:
    """One pair at one k_eq over the corners of the human bounds: gain margins NaN where unstable
    (60 means >= 60), ``b_min_robust`` None: none up to 5000 N*s/m, ``cost``: C."""

    m: float
    b: float
    k_eq: float
    corners: tuple[Corner, ...]
    stable: tuple[bool, ...]
    robust: bool
    b_min_robust: float | None
    gain_margin_db: tuple[float, ...]
    min_gain_margin_db: float
    cost: float

    def summary(self) -> str:
        """One line for a console, e.g. before a trial."""
        state = "robustly stable" if self.robust else "NOT robustly stable"
        bmin = "none" if self.b_min_robust is None else f"{self.b_min_robust:.1f} N·s/m"
        gm = "n/a" if math.isnan(self.min_gain_margin_db) else f"{self.min_gain_margin_db:.2f} dB"
        return (
            f"m = {self.m:g} kg, b = {self.b:g} N·s/m at k_eq = {self.k_eq:g} N/m: {state}; "
            f"lowest robust b at this m = {bmin}; min gain margin = {gm}; cost C = {self.cost:.2f}"
        )


def assess_pair(
    m: float,
    b: float,
    k_eq: float = 17000.0,
    plant: Plant | None = None,
    config: AnalysisConfig | None = None,
) -> PairAssessment:
    """Robust stability, lowest robust b and cost C of (m, b) at k_eq; defaults: the paper's
    worst case 17000 N/m, G, bounds, H and cost."""
    m_arr, b_arr = check_pair(m, b)
    if m_arr.ndim or b_arr.ndim:
        raise AnalysisError(f"m and b must be scalars, got m={m!r}, b={b!r}")
    m, b = float(m_arr), float(b_arr)
    plant = plant or paper_plant()
    config = config or AnalysisConfig()
    corners = corners_from_bounds(config.bounds)
    model = ScalarLoop(plant, filt=config.filter)
    loops = [model.at(c, k_eq) for c in corners]
    stable = tuple(bool(lp.stable(m, b)) for lp in loops)
    gms = tuple(float(lp.gain_margin_db(m, b)) for lp in loops)
    robust = all(stable)
    b_min = model.lowest_stable_b(m, corners, k_eq)
    min_gm = float(np.min(gms)) if robust else float("nan")
    cost = float(parasitic_cost(plant, m, b, config.cost, config.filter))
    return PairAssessment(m, b, float(k_eq), corners, stable, robust, b_min, gms, min_gm, cost)


# --- the prediction of a drilling scenario -----------------------------------------------------
#: The coarse grid of the worst-case search over a scenario's box (m_eq, b_eq, k_eq), before its
#: local refinement: the box's k_eq spans only the hand's share (k_e .. k_e + k_h_max).
WORST_CASE_GRID = (2, 2, 3)


@dataclasses.dataclass(frozen=True)
class Scenario:
    """An operator (m_h, b_h, k_h) on a workpiece (k_e, b_e) (paper section "Equivalent Impedance"):
    m_eq = m_h, b_eq = b_h + b_e, k_eq = k_h + k_e."""

    m_h: float
    b_h: float
    k_h: float
    k_e: float
    b_e: float = 0.0

    def __post_init__(self) -> None:
        for name in ("m_h", "b_h", "k_h", "k_e", "b_e"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise AnalysisError(f"scenario {name} = {v!r} must be a finite number")
            if v < 0.0 or (name == "k_e" and v == 0.0):
                raise AnalysisError(
                    f"scenario {name} = {v!r} must be {'> 0' if name == 'k_e' else '>= 0'}"
                )

    @property
    def m_eq(self) -> float:
        """[kg]"""
        return float(self.m_h)

    @property
    def b_eq(self) -> float:
        """[N*s/m]"""
        return float(self.b_h + self.b_e)

    @property
    def k_eq(self) -> float:
        """[N/m]"""
        return float(self.k_h + self.k_e)

    @property
    def corner(self) -> Corner:
        """The operator's own (m_eq, b_eq)."""
        return Corner(self.m_eq, self.b_eq)

    def corners(self, bounds: Bounds) -> tuple[Corner, ...]:
        """The corners of every operator within bounds on this workpiece: m_eq in {0, m_h_max},
        b_eq in {b_e, b_e + b_h_max} (widened to hold this operator)."""
        m_hi = max(bounds.m_h_max, self.m_h)
        b_hi = max(bounds.b_h_max, self.b_h)
        return tuple(Corner(m, self.b_e + b) for m in (0.0, m_hi) for b in (0.0, b_hi))

    def box(self, bounds: Bounds) -> UncertaintyBox:
        """The box of every operator within bounds on this workpiece (widened to hold this one)."""
        return UncertaintyBox(
            m_eq_max_kg=max(bounds.m_h_max, self.m_h),
            b_eq_max_N_s_per_m=self.b_e + max(bounds.b_h_max, self.b_h),
            k_eq_min_N_per_m=self.k_e,
            k_eq_max_N_per_m=self.k_e + max(bounds.k_h_max, self.k_h),
            b_eq_min_N_s_per_m=self.b_e,
        )

    def describe(self) -> str:
        """``k_eq = k_e + k_h = 40000 + 401 = 40401 N/m, m_eq = 4 kg, b_eq = 20 N·s/m``."""
        b = f"b_h + b_e = {self.b_h:g} + {self.b_e:g} = " if self.b_e else ""
        return (
            f"k_eq = k_e + k_h = {self.k_e:g} + {self.k_h:g} = {self.k_eq:g} N/m, "
            f"m_eq = m_h = {self.m_eq:g} kg, b_eq = {b}{self.b_eq:g} N·s/m"
        )

    def to_dict(self) -> dict[str, float]:
        return {
            "m_h_kg": self.m_h, "b_h_N_s_per_m": self.b_h, "k_h_N_per_m": self.k_h,
            "k_e_N_per_m": self.k_e, "b_e_N_s_per_m": self.b_e, "m_eq_kg": self.m_eq,
            "b_eq_N_s_per_m": self.b_eq, "k_eq_N_per_m": self.k_eq,
        }  # fmt: skip


@dataclasses.dataclass(frozen=True)
class Verdict:
    """One model's prediction: ``stable`` with this operator, its dominant pole (NaN: none in 0.5-20
    Hz), ``robust`` over the bounds' corners, the worst-case margin over the box (capped ±40 dB)."""

    label: str
    stable: bool
    sigma_per_s: float
    f_hz: float
    robust: bool
    b_min_robust: float | None
    worst_margin_db: float
    worst_point: BoxPoint

    def line(self) -> str:
        here = "stable" if self.stable else "UNSTABLE"
        pole = (
            "" if math.isnan(self.sigma_per_s)
            else f" (dominant pole σ = {self.sigma_per_s:+.2f} 1/s at {self.f_hz:.2f} Hz)"
        )  # fmt: skip
        rob = "robustly stable" if self.robust else "NOT robustly stable"
        bmin = "none ≤ 5000" if self.b_min_robust is None else f"{self.b_min_robust:.1f} N·s/m"
        p = self.worst_point
        return (
            f"{self.label}: this operator {here}{pole}; over the operator bounds {rob}, lowest "
            f"robust b {bmin}; worst-case gain margin {self.worst_margin_db:+.2f} dB at m_eq = "
            f"{p.m_eq_kg:g} kg, b_eq = {p.b_eq_N_s_per_m:g} N·s/m, k_eq = {p.k_eq_N_per_m:g} N/m"
        )

    def to_dict(self) -> dict:
        return {
            "model": self.label, "stable_with_this_operator": self.stable,
            "dominant_sigma_per_s": to_jsonable(self.sigma_per_s),
            "dominant_f_hz": to_jsonable(self.f_hz),
            "robust_over_operator_bounds": self.robust, "b_min_robust_N_s_per_m": self.b_min_robust,
            "worst_case_gain_margin_db": to_jsonable(self.worst_margin_db),
            "worst_case_point": self.worst_point.to_dict(),
        }  # fmt: skip


@dataclasses.dataclass(frozen=True)
class ScenarioPrediction:
    """Each model's verdict for (m, b) in a scenario; outside: how it exceeds bounds."""

    m: float
    b: float
    scenario: Scenario
    bounds: Bounds
    bounds_source: str
    outside: tuple[str, ...]
    verdicts: tuple[Verdict, ...]
    cost: float

    def lines(self) -> list[str]:
        """The console lines of the prediction."""
        out = [f"prediction for m = {self.m:g} kg, b = {self.b:g} N·s/m at the scenario's "
               f"{self.scenario.describe()}; cost C = {self.cost:.2f}"]  # fmt: skip
        out += [f"  {v.line()}" for v in self.verdicts]
        if self.outside:
            out.append(
                f"  warning: the scenario lies outside the analysis' bounds ({self.bounds_source}"
                f" [bounds]: {'; '.join(self.outside)}): the paper's robust-stability claim "
                "does not cover it; the verdicts above are for this scenario's own values"
            )
        return out

    def compare(self, oscillated: bool, observed: str) -> str:
        """One line: do the trials (``oscillated``: one was stopped for oscillation) contradict a
        model's verdict for this operator?"""
        wrong = [v for v in self.verdicts if v.stable == oscillated]
        right = [v for v in self.verdicts if v.stable != oscillated]
        if not wrong:
            said = "unstable" if oscillated else "stable"
            extra = ""
            if not oscillated and not all(v.robust for v in self.verdicts):
                extra = (
                    "; not robustly stable over the operator bounds: another operator may oscillate"
                )
            return (f"prediction vs trials: consistent: every model predicts this operator "
                    f"{said}, and {observed}{extra}")  # fmt: skip
        said = "stable" if oscillated else "unstable"
        names = ", ".join(v.label for v in wrong)
        agree = (
            f"; {', '.join(v.label for v in right)} predicted what was observed" if right else ""
        )
        return (f"prediction vs trials: CONTRADICTION: {names} predicted this operator {said}, "
                f"but {observed}{agree}")  # fmt: skip

    def to_dict(self) -> dict:
        return {
            "m_kg": self.m, "b_N_s_per_m": self.b, "scenario": self.scenario.to_dict(),
            "bounds": {"source": self.bounds_source, **dataclasses.asdict(self.bounds)},
            "outside_bounds": list(self.outside), "cost": to_jsonable(self.cost),
            "verdicts": [v.to_dict() for v in self.verdicts],
        }  # fmt: skip


def predict_scenario(
    m: float,
    b: float,
    scenario: Scenario,
    models: dict[str, LoopModel],
    config: AnalysisConfig | None = None,
    cost_plant: Plant | None = None,
    bounds_source: str = "analysis.toml",
) -> ScenarioPrediction:
    """Each model's verdict: this operator, the bounds at k_eq, the worst case over the box;
    ``models``: label -> loop model, ``cost_plant`` default the paper's G."""
    m, b = (float(x) for x in check_pair(m, b))
    config = config or AnalysisConfig()
    corners = scenario.corners(config.bounds)
    box = scenario.box(config.bounds)
    k_eq = scenario.k_eq
    verdicts = []
    for label, model in models.items():
        sigma, f = dominant(model, m, b, scenario.corner, k_eq)
        wc = worst_case(RayEngine(model), m, b, box, grid=WORST_CASE_GRID, n_starts=1)
        verdicts.append(Verdict(
            label=label, stable=bool(model.stable(m, b, scenario.corner, k_eq)),
            sigma_per_s=sigma, f_hz=f,
            robust=all(bool(model.stable(m, b, c, k_eq)) for c in corners),
            b_min_robust=model.lowest_stable_b(m, corners, k_eq),
            worst_margin_db=float(wc.value), worst_point=wc.point,
        ))  # fmt: skip
    outside = config.bounds.outside(scenario.m_h, scenario.b_h, k_eq, scenario.k_h)
    cost = float(parasitic_cost(cost_plant or paper_plant(), m, b, config.cost, config.filter))
    return ScenarioPrediction(m, b, scenario, config.bounds, bounds_source, outside,
                              tuple(verdicts), cost)  # fmt: skip
