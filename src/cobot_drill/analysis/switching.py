"""Variable admittance (beyond the paper): modes (m, b) switched by the contact force or the trial's
phase, and the argument that switching is stable (docs/analysis.md, "Switching")."""

from __future__ import annotations

import dataclasses
import itertools
import math
from pathlib import Path

import numpy as np
import scipy.linalg

from cobot_drill.analysis.box import BOX_GRID, BoxPoint, UncertaintyBox
from cobot_drill.analysis.errors import AnalysisError
from cobot_drill.analysis.rays import RayEngine
from cobot_drill.analysis.robustness import Metric, WorstCase, worst_case
from cobot_drill.config import check_params, load_sectioned, param
from cobot_drill.run.outputs import to_jsonable

#: The trial's phases a ``"phase"`` schedule assigns a mode to, in order
#: (:class:`cobot_drill.experiments.trial.TrialPhase` names, lower case).
PHASES = ("driving", "penetration", "withdrawal")
RULES = ("force", "phase")
#: Dwell bounds above this [s] count as none (a schedule cannot ask for more).
MAX_DWELL_S = 600.0


class ScheduleError(AnalysisError):
    """A schedule that is malformed, or whose switching the stability argument rejects."""


@dataclasses.dataclass(frozen=True)
class Mode:
    """One admittance of a schedule, with the worst-case margin [dB] it must keep (0: stable)."""

    name: str = param("")
    m_kg: float = param(1.0, lo=0.0, lo_open=True, unit="kg")
    b_N_s_per_m: float = param(900.0, lo=0.0, lo_open=True, unit="N*s/m")
    min_margin_db: float = param(0.0, lo=0.0, hi=40.0, unit="dB")

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ScheduleError(f"mode name {self.name!r} must be a non-empty string")
        check_params(self)


@dataclasses.dataclass(frozen=True)
class Schedule:
    """Modes and their rule (docs/analysis.md): ``"force"`` (up at ``force_up_N[i]``, down below
    ``force_down_N[i]``: hysteresis) or ``"phase"`` (``phase_modes`` per :data:`PHASES`); at most
    one switch per ``min_dwell_s``."""

    modes: tuple[Mode, ...] = ()
    rule: str = param("force", choices=RULES)
    force_up_N: tuple[float, ...] = param([], lo=0.0, unit="N")
    force_down_N: tuple[float, ...] = param([], lo=0.0, unit="N")
    phase_modes: tuple[str, ...] = param([])
    min_dwell_s: float = param(0.0, lo=0.0, hi=MAX_DWELL_S, unit="s")

    def __post_init__(self) -> None:
        for name in ("modes", "force_up_N", "force_down_N", "phase_modes"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        check_params(self)
        if not self.modes or not all(isinstance(m, Mode) for m in self.modes):
            raise ScheduleError("a schedule needs at least one Mode")
        names = [m.name for m in self.modes]
        if len(set(names)) != len(names):
            raise ScheduleError(f"mode names must be unique, got {names}")
        n = len(self.modes)
        if self.rule == "force":
            up, down = self.force_up_N, self.force_down_N
            if len(up) != n - 1 or len(down) != n - 1:
                raise ScheduleError(
                    f"a force schedule of {n} modes needs {n - 1} force_up_N and force_down_N "
                    f"thresholds, got {len(up)} and {len(down)}"
                )
            if any(b <= a for a, b in itertools.pairwise(up)):
                raise ScheduleError(f"force_up_N {list(up)} must increase")
            for i, (u, d) in enumerate(zip(up, down, strict=True)):
                if not d < u:
                    raise ScheduleError(
                        f"force_down_N[{i}] = {d:g} N must be below force_up_N[{i}] = {u:g} N "
                        "(hysteresis)"
                    )
            if self.phase_modes:
                raise ScheduleError("phase_modes belongs to a phase schedule (rule = 'phase')")
        else:
            if len(self.phase_modes) != len(PHASES):
                raise ScheduleError(
                    f"a phase schedule names one mode per phase {', '.join(PHASES)}; got "
                    f"{list(self.phase_modes)}"
                )
            unknown = [p for p in self.phase_modes if p not in names]
            if unknown:
                raise ScheduleError(
                    f"phase_modes {unknown} are not modes; valid: {', '.join(names)}"
                )
            if self.force_up_N or self.force_down_N:
                raise ScheduleError("force thresholds belong to a force schedule (rule = 'force')")

    def index(self, name: str) -> int:
        for i, m in enumerate(self.modes):
            if m.name == name:
                return i
        raise ScheduleError(f"no mode {name!r}; valid: {', '.join(m.name for m in self.modes)}")

    def next_mode(self, current: int, force_N: float, phase: str, since_switch_s: float) -> int:
        """The mode index after one sample; force_N the filtered force's magnitude, phase lower
        case."""
        if since_switch_s < self.min_dwell_s:
            return current
        if self.rule == "force":
            f = abs(float(force_N))
            if current < len(self.modes) - 1 and f > self.force_up_N[current]:
                return current + 1
            if current > 0 and f < self.force_down_N[current - 1]:
                return current - 1
            return current
        if phase in PHASES:
            return self.index(self.phase_modes[PHASES.index(phase)])
        return current

    def to_dict(self) -> dict:
        return {**dataclasses.asdict(self), "modes": [dataclasses.asdict(m) for m in self.modes]}


def load_schedule(path: str | Path) -> Schedule:
    """The [schedule] table of a TOML file; ConfigError (file, table, key, range) or
    ScheduleError (inconsistent thresholds, phases, names)."""
    return load_sectioned(Schedule, path, "schedule")


# --- the argument ---------------------------------------------------------------------------
def _cayley(A: np.ndarray) -> np.ndarray:
    """C = (A + I)⁻¹(A − I): Schur A ⇔ Hurwitz C; AᵀPA − P ≺ 0 ⇔ CᵀP + PC ≺ 0."""
    eye = np.eye(A.shape[0])
    return np.linalg.solve(A + eye, A - eye)


def _stable(A: np.ndarray, discrete: bool) -> bool:
    """Every eigenvalue of A inside the unit circle (``discrete``) or the open left half plane."""
    ev = np.linalg.eigvals(A)
    return bool(np.max(np.abs(ev)) < 1.0 if discrete else np.max(ev.real) < 0.0)


def rank_one(D: np.ndarray, rtol: float = 1e-8) -> bool:
    """Whether D has rank one (to ``rtol`` of its largest singular value)."""
    s = np.linalg.svd(D, compute_uv=False)
    return bool(s[0] > 0 and s[1] <= rtol * s[0])


def common_lyapunov_rank_one(A1: np.ndarray, A2: np.ndarray, discrete: bool) -> tuple[bool, float]:
    """(exists, most negative real eigenvalue of C1 C2 relative to its spectrum, 0 if none): the
    exact test for stable A1, A2 differing by rank one (docs "Switching", 2); ScheduleError else."""
    if not (_stable(A1, discrete) and _stable(A2, discrete)):
        raise ScheduleError("the common-Lyapunov test needs two stable modes")
    if not rank_one(A1 - A2):
        raise ScheduleError("the modes' matrices differ by more than rank one")
    C1, C2 = (_cayley(A1), _cayley(A2)) if discrete else (A1, A2)
    lam = np.linalg.eigvals(C1 @ C2)
    scale = float(np.max(np.abs(lam)))
    real = np.abs(lam.imag) <= 1e-9 * np.maximum(np.abs(lam), 1e-300)
    neg = lam.real[real & (lam.real < -1e-12 * scale)]
    return (neg.size == 0), (float(neg.min() / scale) if neg.size else 0.0)


def _balance(mats: list[np.ndarray]) -> list[np.ndarray]:
    """One diagonal similarity for all modes, balancing the first (better conditioned P_i)."""
    _, (scale, _) = scipy.linalg.matrix_balance(mats[0], permute=False, separate=True)
    return [(A * scale[None, :]) / scale[:, None] for A in mats]


def dwell_time_s(mats: list[np.ndarray], discrete: bool, dt_s: float = 0.0) -> float:
    """A stabilising dwell time [s] (docs "Switching", 3): N·dt_s with N > ln μ/(−2 ln r), or
    ln μ/(2σ); inf if a mode is unstable or above MAX_DWELL_S."""
    mats = _balance([np.asarray(A, dtype=float) for A in mats])
    n = mats[0].shape[0]
    Ps, rates = [], []
    for A in mats:
        ev = np.linalg.eigvals(A)
        try:
            if discrete:
                rho = float(np.max(np.abs(ev)))
                if rho >= 1.0 - 1e-9:
                    return math.inf
                r = 0.5 * (1.0 + rho)
                P = scipy.linalg.solve_discrete_lyapunov((A / r).T, np.eye(n))
                rates.append(r)
            else:
                sigma = -float(np.max(ev.real))
                if sigma <= 1e-12:
                    return math.inf
                shifted = (A + 0.5 * sigma * np.eye(n)).T
                P = scipy.linalg.solve_continuous_lyapunov(shifted, -np.eye(n))
                rates.append(0.5 * sigma)
        except (np.linalg.LinAlgError, ValueError):
            return math.inf
        P = 0.5 * (P + P.T)
        if not np.all(np.isfinite(P)) or np.linalg.eigvalsh(P)[0] <= 0.0:
            return math.inf  # numerically not a Lyapunov function: no bound
        Ps.append(P)
    mu = 1.0  # V_j <= mu V_i at a switch: the largest generalised eigenvalue of (P_j, P_i)
    try:
        for Pi, Pj in itertools.permutations(Ps, 2):
            mu = max(mu, float(np.max(scipy.linalg.eigh(Pj, Pi, eigvals_only=True))))
    except np.linalg.LinAlgError:
        return math.inf
    if discrete:
        r = max(rates)
        steps = math.floor(math.log(mu) / (-2.0 * math.log(r))) + 1
        out = steps * dt_s
    else:
        out = math.log(mu) / (2.0 * min(rates))
    return out if out <= MAX_DWELL_S else math.inf


@dataclasses.dataclass(frozen=True)
class ModeCheck:
    """Item 1 for one mode: its worst case over the box against its ``min_margin_db``."""

    mode: Mode
    worst: WorstCase
    ok: bool

    def to_dict(self) -> dict:
        return {"mode": dataclasses.asdict(self.mode), "worst": self.worst.to_dict(), "ok": self.ok}


@dataclasses.dataclass(frozen=True)
class PointCheck:
    """Items 2 and 3 at one box point; ``common_lyapunov`` None: not tested, ``dwell_required_s`` 0
    with a common Lyapunov function, inf: none within :data:`MAX_DWELL_S`."""

    point: BoxPoint
    common_lyapunov: bool | None
    dwell_required_s: float

    def to_dict(self) -> dict:
        return {"point": self.point.to_dict(), "common_lyapunov": self.common_lyapunov,
                "dwell_required_s": to_jsonable(self.dwell_required_s)}  # fmt: skip


@dataclasses.dataclass(frozen=True)
class SwitchingVerdict:
    """The stability argument's outcome for a schedule (docs/analysis.md): item 1 per mode, items 2
    and 3 per box point; ``dwell_required_s`` 0: arbitrary switching is stable."""

    accepted: bool
    reasons: tuple[str, ...]
    modes: tuple[ModeCheck, ...]
    points: tuple[PointCheck, ...]
    dwell_required_s: float
    discrete: bool

    def to_dict(self) -> dict:
        return {"accepted": self.accepted, "reasons": list(self.reasons),
                "modes": [m.to_dict() for m in self.modes],
                "points": [p.to_dict() for p in self.points],
                "dwell_required_s": to_jsonable(self.dwell_required_s),
                "discrete": self.discrete}  # fmt: skip


def mode_matrices(engine: RayEngine, schedule: Schedule, p: BoxPoint) -> list[np.ndarray]:
    """The closed-loop state matrix of every mode at box point ``p`` (one shared state)."""
    return [engine.matrices(p, np.array(m.m_kg), np.array(m.b_N_s_per_m)) for m in schedule.modes]


def check_schedule(
    schedule: Schedule,
    engine: RayEngine,
    box: UncertaintyBox | None = None,
    box_grid: tuple[int, int, int] = BOX_GRID,
    refine: bool = True,
) -> SwitchingVerdict:
    """The stability argument (docs/analysis.md) for schedule over the box's grid points."""
    box = box or UncertaintyBox.from_bounds()
    discrete = engine.sampling is not None
    dt = engine.sampling.dt_s if discrete else 0.0
    reasons = []
    checks = []
    for mode in schedule.modes:
        wc = worst_case(engine, mode.m_kg, mode.b_N_s_per_m, box, Metric.GAIN_MARGIN, refine=refine)
        ok = wc.value >= mode.min_margin_db
        checks.append(ModeCheck(mode, wc, ok))
        if not ok:
            reasons.append(
                f"mode {mode.name!r} (m = {mode.m_kg:g} kg, b = {mode.b_N_s_per_m:g} N*s/m) "
                f"keeps {wc.value:.2f} dB < its {mode.min_margin_db:g} dB at "
                f"m_eq = {wc.point.m_eq_kg:g} kg, b_eq = {wc.point.b_eq_N_s_per_m:g} N*s/m, "
                f"k_eq = {wc.point.k_eq_N_per_m:.0f} N/m"
            )
    points = []
    if len(schedule.modes) > 1:
        for p in box.grid(box_grid):
            mats = mode_matrices(engine, schedule, p)
            cql = None
            stable = all(_stable(A, discrete) for A in mats)
            if stable and len(mats) == 2:
                cql, _ = common_lyapunov_rank_one(mats[0], mats[1], discrete)
            dwell = 0.0 if cql else (dwell_time_s(mats, discrete, dt) if stable else math.inf)
            points.append(PointCheck(p, cql, dwell))
    dwell_req = max((pc.dwell_required_s for pc in points), default=0.0)
    if dwell_req > schedule.min_dwell_s:
        worst_pt = max(points, key=lambda pc: pc.dwell_required_s)
        need = "no dwell bound" if math.isinf(dwell_req) else f"a dwell of {dwell_req:.3g} s"
        reasons.append(
            f"switching is not shown stable: no common Lyapunov function at "
            f"k_eq = {worst_pt.point.k_eq_N_per_m:.0f} N/m, m_eq = {worst_pt.point.m_eq_kg:g} kg, "
            f"b_eq = {worst_pt.point.b_eq_N_s_per_m:g} N*s/m, and the argument needs {need} "
            f"(min_dwell_s = {schedule.min_dwell_s:g} s)"
        )
    return SwitchingVerdict(not reasons, tuple(reasons), tuple(checks), tuple(points), dwell_req,
                            discrete)  # fmt: skip


def require_stable(
    schedule: Schedule, engine: RayEngine, box: UncertaintyBox | None = None
) -> SwitchingVerdict:
    """:func:`check_schedule`, raising :class:`ScheduleError` (the first reason) if rejected."""
    verdict = check_schedule(schedule, engine, box)
    if not verdict.accepted:
        raise ScheduleError(verdict.reasons[0])
    return verdict
