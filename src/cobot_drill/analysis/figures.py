"""Figures of the maps in the paper's form, each into a given matplotlib ``Axes`` (default a new
pyplot-free figure), written to ``path`` if given; the Axes returned."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from cobot_drill.analysis.stability import StabilityMap
from cobot_drill.analysis.transparency import TransparencyMap
from cobot_drill.control.parameter_sets import AdmittanceSet
from cobot_drill.errors import InputError

_STYLES = ("-", "--", "-.", ":")
#: A point's label goes below (left) when the point lies in this top (right) part of the axes.
LABEL_EDGE_FRACTION = 0.15
#: Marker of a researcher's own pair (the paper's sets: black stars).
PAIR_STYLE = {"marker": "D", "color": "crimson", "ms": 7, "mec": "white", "mew": 0.8}


@dataclasses.dataclass(frozen=True)
class BoundaryCurves:
    """Boundaries b_min(m) [N*s/m] per corner and robust, at masses ``m`` [kg], by bisection to
    ``tol_N_s_per_m`` (NaN: none on the grid); ``label`` for the legend."""

    m: np.ndarray
    corners: np.ndarray
    robust: np.ndarray
    label: str
    tol_N_s_per_m: float


def new_axes(figsize: tuple[float, float] = (6.4, 4.8)) -> Axes:
    """Axes on a new figure of their own (no pyplot: nothing global, no GUI backend)."""
    return Figure(figsize=figsize).add_subplot()


def check_axes(axes: Any, n: int | None = None, what: str = "ax") -> Any:
    """``axes``: an ``Axes`` (``n`` None), ``n`` of them, or None; InputError naming ``what``."""
    if axes is None:
        return None
    if n is None:
        ok = isinstance(axes, Axes)
    else:
        flat = [axes] if isinstance(axes, Axes) else np.asarray(axes, dtype=object).ravel()
        ok = len(flat) == n and all(isinstance(a, Axes) for a in flat)
    if not ok:
        raise InputError(
            f"{what} must be {'a' if n is None else n} matplotlib Axes (or None: a new figure), "
            f"got {type(axes).__name__} {axes!r}"[:200]
        )
    return axes


def axes_or_new(ax: Axes | None, figsize: tuple[float, float] = (6.4, 4.8)) -> Axes:
    """``ax`` (checked: :func:`check_axes`) or Axes on a new figure (:func:`new_axes`)."""
    return check_axes(ax) if ax is not None else new_axes(figsize)


def save(ax: Axes, path: str | Path | None, dpi: int = 120) -> Axes:
    """Write ``ax``'s figure to ``path`` (if given; laid out first); returns ``ax``."""
    if path is not None:
        ax.figure.tight_layout()
        ax.figure.savefig(path, dpi=dpi)
    return ax


def mark_sets(
    ax: Axes, sets: Mapping[str, AdmittanceSet], pairs: Mapping[str, AdmittanceSet] | None = None
) -> None:
    """The paper's sets (black stars) and pairs (PAIR_STYLE), labelled inside the axes."""
    for name, s in sets.items():
        ax.plot(s.m, s.b, "k*", ms=10)
        off, ha, va = _label_side(ax, s.m, s.b)
        ax.annotate(name, (s.m, s.b), textcoords="offset points", xytext=off, ha=ha, va=va)
    for i, (name, p) in enumerate((pairs or {}).items()):
        ax.plot(p.m, p.b, ls="none", label="own pair(s)" if i == 0 else None, **PAIR_STYLE)
        ax.annotate(name, (p.m, p.b), textcoords="offset points", xytext=(6, -11),
                    color=PAIR_STYLE["color"], fontsize=8)  # fmt: skip


def _label_side(ax: Axes, x: float, y: float) -> tuple[tuple[int, int], str, str]:
    """(offset [pt], ha, va) of a label: above right, else below/left near the top/right."""
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    right = x1 != x0 and (x - x0) / (x1 - x0) > 1.0 - LABEL_EDGE_FRACTION
    top = y1 != y0 and (y - y0) / (y1 - y0) > 1.0 - LABEL_EDGE_FRACTION
    offset = (-6 if right else 5, -6 if top else 5)
    return offset, "right" if right else "left", "top" if top else "bottom"


def label_pair_axes(ax: Axes) -> None:
    """The (m, b) plane's axis labels."""
    ax.set_xlabel("admittance mass m [kg]")
    ax.set_ylabel("admittance damping b [N·s/m]")


def _boundaries(smap: StabilityMap, curves: BoundaryCurves | None) -> tuple[np.ndarray, ...]:
    """(m, b_min per corner, robust b_min): the bisected ``curves``, else the grid's staircase."""
    if curves is not None:
        return curves.m, curves.corners, curves.robust
    return smap.m, np.array([cm.b_min for cm in smap.corners]), smap.robust_b_min


def plot_stability(
    smap: StabilityMap,
    sets: Mapping[str, AdmittanceSet],
    path: str | Path | None = None,
    discrete: StabilityMap | None = None,
    title_plant: str = "",
    *,
    ax: Axes | None = None,
    pairs: Mapping[str, AdmittanceSet] | None = None,
    curves: BoundaryCurves | None = None,
    discrete_curves: BoundaryCurves | None = None,
) -> Axes:
    """b_min(m) per corner, the robust region, the sets and pairs, the sampled loop's thin;
    ``curves``: bisected boundaries (else the grid's staircase); ``path`` None: not written."""
    ax = axes_or_new(ax)
    ax.contourf(smap.m, smap.b, smap.robust.T.astype(float), levels=[0.5, 1.5], colors=["0.85"])
    how = "lowest stable b by bisection" if curves is not None else "lowest stable grid b"
    m, b_corners, b_robust = _boundaries(smap, curves)
    for i, cm in enumerate(smap.corners):
        ax.plot(m, b_corners[i], _STYLES[i % 4], color=f"C{i}", label=cm.corner.label)
    if discrete is not None and discrete.sampling is not None:
        d = discrete.sampling
        d_m, d_corners, d_robust = _boundaries(discrete, discrete_curves)
        for i in range(len(discrete.corners)):
            ax.plot(d_m, d_corners[i], _STYLES[i % 4], color=f"C{i}", lw=0.8, alpha=0.6)
        label = f"robust boundary, sampled at {d.fs_hz:g} Hz (+{d.delay_samples} samples)"
        ax.plot(d_m, d_robust, "k-", lw=1.5, label=label)
        ax.plot(m, b_robust, "k--", lw=1.5, label="robust boundary, continuous")
    mark_sets(ax, sets, pairs)
    label_pair_axes(ax)
    title = f"Stability map, k_eq = {smap.k_eq:g} N/m (shaded: robustly stable grid points)"
    sub = "; ".join(x for x in (title_plant, f"boundaries: {how}") if x)
    ax.set_title(f"{title}\n{sub}", fontsize=8)
    ax.legend(fontsize=7, loc="lower right")
    ax.set_xlim(smap.m[0], smap.m[-1])
    ax.set_ylim(smap.b[0], smap.b[-1])
    return save(ax, path)


def plot_field(
    m: np.ndarray,
    b: np.ndarray,
    values: np.ndarray,
    sets: Mapping[str, AdmittanceSet],
    path: str | Path | None = None,
    title: str = "",
    colorbar: str = "",
    *,
    ax: Axes | None = None,
    pairs: Mapping[str, AdmittanceSet] | None = None,
) -> Axes:
    """A colour map of values[i_m, i_b] (NaN blank), the sets and pairs marked."""
    ax = axes_or_new(ax)
    mesh = ax.pcolormesh(m, b, np.ma.masked_invalid(values).T, shading="auto", cmap="viridis")
    ax.figure.colorbar(mesh, ax=ax, label=colorbar)
    mark_sets(ax, sets, pairs)
    if pairs:
        ax.legend(fontsize=7, loc="lower right")
    label_pair_axes(ax)
    ax.set_title(title, fontsize=9)
    return save(ax, path)


def plot_transparency(
    tmap: TransparencyMap,
    sets: Mapping[str, AdmittanceSet],
    out_dir: str | Path | None = None,
    *,
    axes: tuple[Axes, Axes] | None = None,
    pairs: Mapping[str, AdmittanceSet] | None = None,
) -> tuple[Axes, Axes]:
    """The cost map (paper Figure "Parasitic impedance cost map") and the allowable map into
    axes, written as cost_map.png and allowable_map.png into out_dir if given."""
    out = None if out_dir is None else Path(out_dir)
    a_cost, a_allow = check_axes(axes, 2, "axes") if axes is not None else (None, None)
    label = "C [log10(N·s/m)]"  # C = Σ W log10|ΔZ| / Σ W: the titles say so
    a_cost = plot_field(tmap.m, tmap.b, tmap.cost, sets,
                        None if out is None else out / "cost_map.png",
                        "Parasitic impedance cost C\n(Σ W log10|ΔZ| / Σ W)", label, ax=a_cost,
                        pairs=pairs)  # fmt: skip
    a_allow = plot_field(
        tmap.m, tmap.b, tmap.allowable, sets,
        None if out is None else out / "allowable_map.png",
        f"Allowable parameters, k_eq = {tmap.k_eq:g} N/m\n(blank: not robustly stable)", label,
        ax=a_allow, pairs=pairs,
    )  # fmt: skip
    return a_cost, a_allow
