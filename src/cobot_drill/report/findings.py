"""How robust each of the paper's findings is over operator variants and seeds: Welch's 95 %
intervals, a status per variant and a verdict per finding (docs/report.md)."""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy import stats

from cobot_drill.config import DEFAULT_ROBOT
from cobot_drill.control.admittance import AdmittancePair
from cobot_drill.control.parameter_sets import load_sets
from cobot_drill.control.spec import ControllerSpec
from cobot_drill.experiments.metrics import TrialMetrics
from cobot_drill.experiments.session import SetPlan, run_sets
from cobot_drill.experiments.trial import TrialConfig
from cobot_drill.experiments.variants import OperatorVariant
from cobot_drill.model.robot import RobotModel
from cobot_drill.model.robots import load_named_robot
from cobot_drill.run.backends import Backend, LocalBackend
from cobot_drill.run.outputs import to_jsonable, write_json
from cobot_drill.run.provenance import with_provenance
from cobot_drill.world.human import HumanParams
from cobot_drill.world.workpiece import Material

#: The paper's sets, in its order.
SETS = ("I", "II", "III")


@dataclasses.dataclass(frozen=True)
class Finding:
    """A finding of the paper: ``mean(metric, high) > mean(metric, low)`` for every contrast."""

    key: str
    statement: str
    metric: str  # a TrialMetrics field
    scale: float  # display scale of the metric (e.g. 1e3: m/s -> mm/s)
    unit: str
    contrasts: tuple[tuple[str, str], ...]  # (high, low) set names
    mechanism: str
    detail: tuple[float, str] = (1.0, "{:.4g}")  # (scale, format) of a mean in check_findings


FINDINGS: tuple[Finding, ...] = (
    Finding(
        "F_h_drive",
        "mean |F_h| in driving lower with b = 900 (II, III) than with b = 1500 (I)",
        "mean_F_h_drive",
        1.0,
        "N",
        (("I", "II"), ("I", "III")),
        "in driving v ≈ F/b: the same approach needs less force from the operator at lower b",
    ),
    Finding(
        "E_h_drive",
        "E_h in driving lower with b = 900 (II, III) than with b = 1500 (I)",
        "E_h_drive",
        1.0,
        "J",
        (("I", "II"), ("I", "III")),
        "the work ∫F_h v dt over the same distance falls with the force: lower b, less effort",
    ),
    Finding(
        "v_drive",
        "mean v in driving higher with b = 900 (II, III) than with b = 1500 (I)",
        "mean_v_drive",
        1e3,
        "mm/s",
        (("II", "I"), ("III", "I")),
        "at the force the operator is willing to apply, v ≈ F/b is higher at lower b",
    ),
    Finding(
        "A_V",
        "A_V larger for III (m = 50) than for II (m = 20)",
        "A_V",
        1e3,
        "mm/s",
        (("III", "II"),),
        "larger m at the same b moves the loop towards the stability boundary: its dominant "
        "pole is less damped, so oscillations in penetration are damped less",
        (1e3, "{:.3f} mm/s"),
    ),
    Finding(
        "epsilon",
        "ε larger for III than for I and II",
        "depth_error_mm",
        1.0,
        "mm",
        (("III", "I"), ("III", "II")),
        "with a larger admittance mass the drill is harder to decelerate when the operator stops",
        (1.0, "{:.3f} mm"),
    ),
)


@dataclasses.dataclass(frozen=True)
class SetTask:
    """One task of the runner: the trials of one set for one variant and seed (picklable)."""

    variant: str
    set_name: str
    m: float
    b: float
    seed: int
    reps: int
    human: HumanParams
    trial: TrialConfig
    material: Material
    robot: str = DEFAULT_ROBOT
    controller: ControllerSpec | None = None  # None: scenarios/controller.toml


@functools.lru_cache(maxsize=2)
def cached_robot(name: str) -> RobotModel:
    """The robot ``name``, loaded once per process (runner tasks)."""
    return load_named_robot(name)


#: Sets run side by side in one process (one batched loop per repetition, :func:`run_sets`).
SET_BATCH = 16


def run_set_batch(tasks: tuple[SetTask, ...], threads: int) -> list[tuple[TrialMetrics, ...]]:
    """A runner task: sets that share :func:`_shared` side by side (each as it is alone)."""
    t = tasks[0]
    plans = [SetPlan(k.set_name, AdmittancePair(m=k.m, b=k.b), k.human, k.seed) for k in tasks]
    results = run_sets(
        cached_robot(t.robot), plans, t.material, t.trial, t.reps, controller=t.controller
    )
    return [r.metrics for r in results]


def map_set_tasks(
    backend: Backend,
    tasks: Sequence[SetTask],
    progress: Callable[[int, int], None] | None = None,
    batch: int = SET_BATCH,
) -> list[tuple[TrialMetrics, ...]]:
    """Every task's metrics, in order: neighbours sharing :func:`_shared` in batches of up to
    ``batch`` sets over ``backend``'s workers; ``progress(sets done, sets)``."""
    groups: list[tuple[SetTask, ...]] = []
    for _, same in itertools.groupby(tasks, _shared):
        same = tuple(same)
        groups += [same[i : i + batch] for i in range(0, len(same), batch)]
    sizes, n = np.cumsum([len(g) for g in groups]), len(tasks)
    each = None if progress is None else (lambda i, _: progress(int(sizes[i - 1]), n))
    out = backend.map(run_set_batch, groups, each)
    return [ms for part in out for ms in part]


def _shared(t: SetTask) -> tuple:
    """What the sets of one batch share."""
    return (t.reps, t.trial, t.material, t.robot, t.controller)


@dataclasses.dataclass(frozen=True, eq=False)
class RobustnessRun:
    """The trials' metrics per (variant, set), all seeds together, and how long they took."""

    variants: tuple[OperatorVariant, ...]
    seeds: tuple[int, ...]
    reps: int
    metrics: dict[tuple[str, str], tuple[TrialMetrics, ...]]
    wall_s: float
    backend: str


@dataclasses.dataclass(frozen=True, eq=False)
class RobustnessStudy:
    """Sets I-III for every operator variant and seed, ``reps`` trials each."""

    variants: Sequence[OperatorVariant]
    human: HumanParams
    trial: TrialConfig
    material: Material
    seeds: Sequence[int] = (0, 1, 2)
    reps: int = 4
    robot: str = DEFAULT_ROBOT
    controller: ControllerSpec | None = None  # None: scenarios/controller.toml

    def tasks(self) -> list[SetTask]:
        """One task per variant, set and seed, in that order."""
        sets, out = load_sets(), []
        for v in self.variants:
            h, t = v.apply(self.human, self.trial)
            for name in SETS:
                s = sets[name]
                for seed in self.seeds:
                    task = (v.name, name, s.m, s.b, int(seed), self.reps, h, t, self.material)
                    out.append(SetTask(*task, self.robot, self.controller))
        return out


def run_robustness(
    study: RobustnessStudy,
    backend: Backend | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> RobustnessRun:
    """Run every variant x set x seed of ``study`` on ``backend`` (default: local)."""
    backend = backend or LocalBackend()
    tasks = study.tasks()
    t0 = time.perf_counter()
    results = map_set_tasks(backend, tasks, progress)
    wall = time.perf_counter() - t0
    metrics: dict[tuple[str, str], list[TrialMetrics]] = {}
    for task, ms in zip(tasks, results, strict=True):
        metrics.setdefault((task.variant, task.set_name), []).extend(ms)
    return RobustnessRun(
        tuple(study.variants),
        tuple(int(s) for s in study.seeds),
        study.reps,
        {k: tuple(v) for k, v in metrics.items()},
        wall,
        backend.name,
    )


@dataclasses.dataclass(frozen=True)
class Contrast:
    """``mean(high) - mean(low)`` of a metric, with its 95 % Welch interval and Hedges' g."""

    high: str
    low: str
    mean_high: float
    mean_low: float
    diff: float
    ci_low: float
    ci_high: float
    hedges_g: float
    n_high: int
    n_low: int

    @property
    def relative(self) -> float:
        """The difference relative to ``|mean(low)|`` (nan if it is 0)."""
        return self.diff / abs(self.mean_low) if self.mean_low else math.nan


def contrast(high: str, low: str, x_high: np.ndarray, x_low: np.ndarray) -> Contrast:
    """Welch's 95 % interval of ``mean(x_high) - mean(x_low)`` and Hedges' g (bias-corrected
    standardised difference; 0 when both samples are constant and equal); ValueError with fewer
    than two trials per set."""
    a, b = np.asarray(x_high, dtype=float), np.asarray(x_low, dtype=float)
    na, nb = a.size, b.size
    if na < 2 or nb < 2:
        raise ValueError("a contrast needs at least two trials per set")
    ma, mb = float(a.mean()), float(b.mean())
    va, vb = float(a.var(ddof=1)), float(b.var(ddof=1))
    d = ma - mb
    se2 = va / na + vb / nb
    if se2 == 0.0:
        lo = hi = d
        g = 0.0 if d == 0.0 else math.copysign(math.inf, d)
    else:
        dof = se2**2 / ((va / na) ** 2 / (na - 1) + (vb / nb) ** 2 / (nb - 1))
        half = float(stats.t.ppf(0.975, dof)) * math.sqrt(se2)
        lo, hi = d - half, d + half
        sp = math.sqrt(((na - 1) * va + (nb - 1) * vb) / (na + nb - 2))
        J = 1.0 - 3.0 / (4.0 * (na + nb) - 9.0)
        g = J * d / sp if sp > 0 else math.copysign(math.inf, d) if d else 0.0
    return Contrast(high, low, ma, mb, d, lo, hi, g, na, nb)


def status(contrasts: Sequence[Contrast]) -> str:
    """contradicted if an interval lies below 0, holds if all lie above, else inconclusive."""
    if any(c.ci_high < 0.0 for c in contrasts):
        return "contradicted"
    if all(c.ci_low > 0.0 for c in contrasts):
        return "holds"
    return "inconclusive"


@dataclasses.dataclass(frozen=True)
class RobustnessRow:
    """One finding under one variant."""

    finding: str
    variant: str
    status: str
    contrasts: tuple[Contrast, ...]
    incomplete_trials: int  # trials of the three sets that did not complete (safety stop, ...)


@dataclasses.dataclass(frozen=True)
class Verdict:
    """One finding over all variants."""

    finding: str
    statement: str
    mechanism: str
    verdict: str  # "holds in all", "holds in some (k of n)", "holds in none"
    n_holds: int
    n_variants: int
    contradicted_in: tuple[str, ...]


def robustness_table(
    run: RobustnessRun, findings: Sequence[Finding] = FINDINGS
) -> tuple[tuple[RobustnessRow, ...], tuple[Verdict, ...]]:
    """Effect sizes and statuses per (finding, variant), and the verdict per finding."""
    rows, verdicts = [], []
    for f in findings:
        statuses = []
        for v in run.variants:
            cs = []
            for hi, lo in f.contrasts:
                xs = [
                    np.array([getattr(m, f.metric) for m in run.metrics[(v.name, s)]]) * f.scale
                    for s in (hi, lo)
                ]
                cs.append(contrast(hi, lo, xs[0], xs[1]))
            incomplete = sum(
                not m.completed for s in SETS for m in run.metrics.get((v.name, s), ())
            )
            st = status(cs)
            statuses.append((v.name, st))
            rows.append(RobustnessRow(f.key, v.name, st, tuple(cs), incomplete))
        k, n = sum(st == "holds" for _, st in statuses), len(statuses)
        word = {0: "holds in none", n: "holds in all"}.get(k, f"holds in some ({k} of {n})")
        contra = tuple(name for name, st in statuses if st == "contradicted")
        verdicts.append(Verdict(f.key, f.statement, f.mechanism, word, k, n, contra))
    return tuple(rows), tuple(verdicts)


def format_table(rows: Sequence[RobustnessRow], findings: Sequence[Finding] = FINDINGS) -> str:
    """Markdown, a row per finding and variant: each contrast's Δ [95 % CI], relative and g."""
    by_key = {f.key: f for f in findings}
    out = [
        "| finding | variant | status | contrasts: Δ [95 % CI] (relative, g) | incomplete |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        f = by_key[r.finding]
        parts = [
            f"{c.high}−{c.low}: {c.diff:+.3g} [{c.ci_low:+.3g}, {c.ci_high:+.3g}] {f.unit} "
            f"({100 * c.relative:+.0f} %, g = {c.hedges_g:+.2f})"
            for c in r.contrasts
        ]
        out.append(
            f"| {f.key} | {r.variant} | {r.status} | {'; '.join(parts)} | {r.incomplete_trials} |"
        )
    return "\n".join(out)


def format_verdicts(verdicts: Sequence[Verdict]) -> str:
    """One line per finding: its verdict and where it is contradicted."""
    lines = []
    for v in verdicts:
        where = f"; contradicted in: {', '.join(v.contradicted_in)}" if v.contradicted_in else ""
        lines.append(f"{v.statement}: {v.verdict}{where}")
    return "\n".join(lines)


def plot_robustness(
    rows: Sequence[RobustnessRow], path: Path, findings: Sequence[Finding] = FINDINGS
) -> None:
    """A forest plot per finding: each contrast's Δ and 95 % interval per variant (right of the
    dashed line: the paper's direction)."""
    fs = [f for f in findings if any(r.finding == f.key for r in rows)]
    fig, axes = plt.subplots(1, len(fs), figsize=(3.4 * len(fs), 0.45 * 12 + 1.5), sharey=True)
    axes = np.atleast_1d(axes)
    variants = list(dict.fromkeys(r.variant for r in rows))
    colors = {"holds": "tab:green", "inconclusive": "tab:gray", "contradicted": "tab:red"}
    for ax, f in zip(axes, fs, strict=True):
        for i, name in enumerate(variants):
            (r,) = [r for r in rows if r.finding == f.key and r.variant == name]
            n = len(r.contrasts)
            for j, c in enumerate(r.contrasts):
                y = i + (j - (n - 1) / 2) * 0.25
                err = [[c.diff - c.ci_low], [c.ci_high - c.diff]]
                ax.errorbar(c.diff, y, xerr=err, fmt="o", ms=4, capsize=2, color=colors[r.status])
                if i == 0:
                    where = {"xytext": (3, 3), "textcoords": "offset points"}
                    ax.annotate(f"{c.high}−{c.low}", (c.diff, y), fontsize=6, **where)
        ax.axvline(0.0, color="k", ls="--", lw=0.8)
        ax.set_title(f.key, fontsize=9)
        ax.set_xlabel(f"Δ [{f.unit}]")
        ax.grid(alpha=0.3)
    axes[0].set_yticks(range(len(variants)), variants, fontsize=8)
    axes[0].invert_yaxis()
    fig.suptitle(
        "the paper's findings over operator variants (95 % CI; green: holds, "
        "grey: inconclusive, red: contradicted)",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def robustness_dict(
    run: RobustnessRun, rows: Sequence[RobustnessRow], verdicts: Sequence[Verdict]
) -> dict:
    """The JSON content: settings, variants, per-set means, rows and verdicts."""
    keys = (*(f.metric for f in FINDINGS), "A_V_rms", "depth_overshoot_mm", "contact_losses")
    means = {
        f"{v}/{s}": {k: float(np.mean([getattr(m, k) for m in ms])) for k in keys}
        for (v, s), ms in run.metrics.items()
    }
    return to_jsonable(
        {
            "seeds": list(run.seeds),
            "reps_per_seed": run.reps,
            "wall_time_s": run.wall_s,
            "backend": run.backend,
            "variants": [dataclasses.asdict(v) for v in run.variants],
            "set_means": means,
            "rows": [dataclasses.asdict(r) for r in rows],
            "verdicts": [dataclasses.asdict(v) for v in verdicts],
        }
    )


def write_robustness(
    run: RobustnessRun, folder: Path, configuration: Mapping[str, Any] | None = None
) -> tuple[tuple[Verdict, ...], Path]:
    """(verdicts, figure): ``robustness.json``, ``.md`` and ``.png`` written into ``folder``."""
    rows, verdicts = robustness_table(run)
    doc = robustness_dict(run, rows, verdicts)
    fig = write_study(folder, "robustness", doc, configuration, lambda p: plot_robustness(rows, p))
    (folder / "robustness.md").write_text(
        f"# Robustness of the paper's findings\n\n{len(run.variants)} operator variants x "
        f"{len(run.seeds)} seeds x 3 sets x {run.reps} trials ({run.wall_s:.0f} s on the "
        f"{run.backend} backend).\n\n## Verdicts\n\n{format_verdicts(verdicts)}\n\n"
        f"## Effect sizes\n\n{format_table(rows)}\n"
    )
    return verdicts, fig


def write_study(folder: Path, name: str, doc: dict, configuration, plot: Callable) -> Path:
    """``name.json`` (``doc``, ``configuration``, provenance), ``plot(name.png)`` in ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    write_json(folder / f"{name}.json", with_provenance(doc, configuration))
    plot(folder / f"{name}.png")
    return folder / f"{name}.png"
