"""The paper's comparison of sets I-III: normalised-time signals, A_V/ε bars and the checks of
its findings; a spread is drawn only with two or more trials per set (docs/report.md)."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes

from cobot_drill.experiments.session import SetResult
from cobot_drill.experiments.trial import TrialPhase
from cobot_drill.report import style
from cobot_drill.report.findings import FINDINGS, SETS
from cobot_drill.report.trial_figures import PANELS, given_or_new_axes

N_NORM = 200  # samples of normalised time per phase
_SIGNALS = tuple(p for p in PANELS if p[0] in ("F_int", "F_h", "v", "E_h"))

#: Where the robustness of the findings over operator variants and seeds is measured.
_ROBUSTNESS = (
    "scripts/findings_robustness.py (9 operator variants x 3 seeds) and the README section "
    "'What reproduces, and what does not'"
)
#: Findings of the paper this simulation is known not to reproduce robustly: finding -> the
#: explanation's pointer. Their check is reported as a known deviation, not as a failure.
KNOWN_DEVIATIONS: dict[str, str] = {
    "A_V larger for III (m = 50) than for II (m = 20)": (
        "not robust over the operator variants (the differences lie within the trial-to-trial "
        f"spread); in how many it holds is measured, not written here: {_ROBUSTNESS}"
    ),
    "ε larger for III than for I and II": (
        "not robust over the operator variants (differences of hundredths of a mm, within the "
        f"trial-to-trial spread); in how many it holds is measured, not written here: {_ROBUSTNESS}"
    ),
}


def normalised(result: SetResult, signal: str, phase: TrialPhase) -> np.ndarray:
    """(reps, N_NORM) of ``signal`` over ``phase`` resampled on normalised time [0, 1]."""
    rows = []
    for o in result.outcomes:
        sel = o.log["phase"] == phase
        y = o.log[signal][sel]
        if y.size < 2:
            continue
        u = np.linspace(0.0, 1.0, y.size)
        rows.append(np.interp(np.linspace(0.0, 1.0, N_NORM), u, y))
    return np.array(rows) if rows else np.zeros((0, N_NORM))


def _colors(results: Sequence[SetResult]) -> list[tuple[float, float, float]]:
    """Each set's colour: I-III their own, the others the extra colours in turn."""
    out, extra = [], 0
    for r in results:
        out.append(style.set_color(r.name, extra))
        extra += r.name not in style.SET_COLORS
    return out


def plot_normalised_signals(
    results: Sequence[SetResult], path: str | Path | None = None, axes: np.ndarray | None = None
) -> np.ndarray:
    """F_int, F_h, v, E_h vs normalised time per phase into (4, 2) ``axes``: mean ± std (n ≥ 2)."""
    phases = (TrialPhase.DRIVING, TrialPhase.PENETRATION)
    axes = given_or_new_axes(axes, len(_SIGNALS), 2, (11, 10), sharex=True)
    tn = np.linspace(0, 1, N_NORM)
    for r, color in zip(results, _colors(results), strict=True):
        for i, (sig, scale, label) in enumerate(_SIGNALS):
            for j, ph in enumerate(phases):
                Y = normalised(r, sig, ph) * scale
                if Y.size == 0:
                    continue
                a, ax, n = r.admittance, axes[i, j], Y.shape[0]
                spread = "mean ± std" if n > 1 else "single trial"
                what = f"{r.name}: m={a.m:g}, b={a.b:g} ({spread}, n = {n})"
                ax.plot(tn, Y.mean(0), lw=1.2, color=color, label=what)
                if n > 1:
                    sd = Y.std(0, ddof=1)
                    ax.fill_between(tn, Y.mean(0) - sd, Y.mean(0) + sd, color=color, alpha=0.2)
                ax.set_ylabel(label)
    for j, ph in enumerate(phases):
        axes[0, j].set_title(f"{ph.name.lower()} phase")
        axes[-1, j].set_xlabel("normalised time [-]")
    axes[0, 0].legend(fontsize=7)
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    if path is not None:
        axes.flat[0].figure.savefig(path, dpi=110)
    return axes


def mean_se(x: np.ndarray) -> tuple[float, float | None]:
    """Mean and standard error of ``x`` (None with fewer than two values)."""
    x = np.asarray(x, dtype=float)
    if x.size < 2:
        return float(np.mean(x)) if x.size else float("nan"), None
    return float(np.mean(x)), float(np.std(x, ddof=1) / np.sqrt(x.size))


def plot_bars(
    results: Sequence[SetResult], path: str | Path | None = None, axes: Sequence[Axes] | None = None
) -> tuple[Axes, Axes]:
    """A_V and ε per set into two ``axes``: mean, trials as dots, ± standard error (n ≥ 2)."""
    axes = given_or_new_axes(axes, 1, 2, (9, 3.8))
    names, colors, ns = [r.name for r in results], _colors(results), [r.n for r in results]
    for ax, key, scale, label in (
        (axes[0], "A_V", 1e3, "A_V [mm/s]"),
        (axes[1], "depth_error_mm", 1.0, "ε [mm]"),
    ):
        vals = [np.array([getattr(m, key) for m in r.metrics]) * scale for r in results]
        stats = [mean_se(v) for v in vals]
        x = np.arange(len(names))
        ax.bar(x, [s[0] for s in stats], color=colors, alpha=0.75)
        for i, (v, (mu, se)) in enumerate(zip(vals, stats, strict=True)):
            ax.plot(np.full(v.size, x[i]), v, "o", color="k", ms=3, alpha=0.7)
            if se is not None:
                ax.errorbar(x[i], mu, yerr=se, color="k", capsize=5, lw=1.2)
            at = {"textcoords": "offset points", "xytext": (0, 3), "ha": "center", "fontsize": 7}
            ax.annotate(f"n = {v.size}", (x[i], 0), **at)
        ax.set_xticks(x, names)
        ax.set_ylabel(label)
        ax.set_xlabel("parameter set")
        ax.grid(axis="y", alpha=0.3)
    if min(ns, default=0) > 1:
        how = "bars: mean ± standard error; dots: trials"
    elif max(ns, default=0) <= 1:
        how = "one trial per set: bars are single trials (no spread, no error bar)"
    else:
        how = "bars: mean (± standard error where n ≥ 2); dots: trials"
    axes[0].figure.suptitle(how, fontsize=8)
    if path is not None:
        axes[0].figure.savefig(path, dpi=110)
    return axes[0], axes[1]


@dataclasses.dataclass(frozen=True)
class FindingCheck:
    """One finding of the paper, whether these trials show it (``detail``: the numbers)."""

    finding: str
    holds: bool
    detail: str
    n_per_set: int = 0  # the fewest trials of a set it rests on
    known_deviation: str = ""  # the pointer of KNOWN_DEVIATIONS, else ""

    @property
    def verdict(self) -> str:
        """``"holds"``, ``"known deviation"`` or ``"DOES NOT HOLD"``."""
        if self.holds:
            return "holds"
        return "known deviation" if self.known_deviation else "DOES NOT HOLD"

    def line(self) -> str:
        """One console line: the verdict, the finding, the numbers and what they rest on."""
        note = "; one trial per set: no spread, a single sample" if self.n_per_set == 1 else ""
        known = f" (known: {self.known_deviation})" if self.verdict == "known deviation" else ""
        return f"[{self.verdict}] {self.finding}: {self.detail}{note}{known}"


def check_findings(results: dict[str, SetResult]) -> list[FindingCheck]:
    """The paper's findings for sets I (20, 1500), II (20, 900), III (50, 900)."""

    def mean(name: str, key: str) -> float:
        return float(np.mean([getattr(m, key) for m in results[name].metrics]))

    n = min((len(r.metrics) for r in results.values()), default=0)

    def check(finding: str, holds: bool, detail: str) -> FindingCheck:
        return FindingCheck(finding, bool(holds), detail, n, KNOWN_DEVIATIONS.get(finding, ""))

    out = []
    for f in FINDINGS:
        vals = {k: mean(k, f.metric) for k in SETS}
        scale, fmt = f.detail
        detail = ", ".join(f"{k}: {fmt.format(v * scale)}" for k, v in vals.items())
        out.append(check(f.statement, all(vals[hi] > vals[lo] for hi, lo in f.contrasts), detail))
    allm = [m for r in results.values() for m in r.metrics]
    done = sum(m.completed for m in allm)
    stops = sum(m.safety_stop is not None for m in allm)
    clean = all(m.completed and m.safety_stop is None for m in allm)
    detail = f"{done}/{len(allm)} completed, {stops} safety stops"
    out.append(check("every trial completes without a safety stop", clean, detail))
    lost = sum(m.contact_losses for m in allm)
    most = max(m.contact_losses for m in allm)
    detail = f"{lost} contact losses in {len(allm)} trials (at most {most} in one)"
    one_push = "every penetration is one continuous push (no contact loss)"
    out.append(check(one_push, lost == 0, detail))
    worst = max(m.depth_error_mm for m in allm)
    detail = f"largest |depth - 5 mm| = {worst:.3f} mm"
    out.append(check("every hole ends within 1 mm of 5 mm", worst <= 1.0, detail))
    return out


def results_record(results: Sequence[SetResult]) -> dict[str, dict[str, object]]:
    """Per set or pair, the bars' numbers: m, b, trials, A_V [m/s] and ε [m] (mean, se; se None
    with one trial), completed, stops."""
    out: dict[str, dict[str, object]] = {}
    for r in results:
        av, av_se = mean_se([m.A_V for m in r.metrics])
        eps, eps_se = mean_se([m.depth_error_mm * 1e-3 for m in r.metrics])
        out[r.name] = {
            "m_kg": r.admittance.m,
            "b_N_s_per_m": r.admittance.b,
            "trials": r.n,
            "A_V_mean_m_per_s": av,
            "A_V_se_m_per_s": av_se,
            "depth_error_mean_m": eps,
            "depth_error_se_m": eps_se,
            "completed": sum(m.completed for m in r.metrics),
            "safety_stops": [m.safety_stop for m in r.metrics if m.safety_stop],
        }
    return out


def format_results_table(results: Sequence[SetResult], title: str = "") -> str:
    """Console table of :func:`results_record`."""

    def pm(mean: float, se: float | None, scale: float) -> str:
        return f"{mean * scale:.3f}" + ("" if se is None else f" ± {se * scale:.3f}")

    head = f"{'set/pair':<12} {'m':>7} {'b':>8} {'n':>3} | {'A_V':>16} {'ε':>16} | done  stops"
    units = f"{'':<12} {'[kg]':>7} {'[N·s/m]':>8} {'':>3} | {'[mm/s]':>16} {'[mm]':>16} |"
    rows = ([title] if title else []) + [head, units]
    for name, e in results_record(results).items():
        stops = ", ".join(e["safety_stops"]) or "-"  # type: ignore[arg-type]
        rows.append(
            f"{name:<12} {e['m_kg']:7g} {e['b_N_s_per_m']:8g} {e['trials']:>3} | "
            f"{pm(e['A_V_mean_m_per_s'], e['A_V_se_m_per_s'], 1e3):>16} "  # type: ignore[arg-type]
            f"{pm(e['depth_error_mean_m'], e['depth_error_se_m'], 1e3):>16} | "  # type: ignore[arg-type]
            f"{e['completed']}/{e['trials']}  {stops}"
        )
    return "\n".join(rows)
