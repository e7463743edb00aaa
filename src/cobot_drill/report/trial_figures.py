"""Figures of drilling trials: labelled axes with units; drawn into given Axes (or a new figure
of its own, without pyplot), written to ``path`` if given, the Axes returned."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from cobot_drill.analysis.figures import check_axes
from cobot_drill.experiments.session import SetResult

#: The signals' panels: (signal, display scale, axis label).
PANELS = (
    ("F_int", 1.0, "F_int [N]"),
    ("F_h", 1.0, "F_h [N]"),
    ("v", 1e3, "v [mm/s]"),
    ("tip_depth", 1e3, "tip travel [mm]"),
    ("display_depth", 1e3, "displayed depth [mm]"),
    ("depth", 1e3, "hole depth [mm]"),
    ("E_h", 1.0, "E_h [J]"),
)


def given_or_new_axes(axes, rows: int, cols: int, figsize: tuple, **kw) -> np.ndarray:
    """``axes`` (checked: ``rows`` x ``cols`` of them) or those of a new figure, as an array."""
    check_axes(axes, rows * cols, "axes")
    if axes is None:
        axes = Figure(figsize=figsize, layout="constrained").subplots(rows, cols, **kw)
    return np.asarray(axes)


def plot_set_signals(
    result: SetResult, path: str | Path | None = None, axes: Sequence[Axes] | None = None
) -> np.ndarray:
    """Signals of every trial of a set against time, one panel per signal (``axes``: seven
    Axes, default a new figure). Returns the Axes."""
    axes = given_or_new_axes(axes, len(PANELS), 1, (9, 12.5), sharex=True)
    for rep, outcome in enumerate(result.outcomes):
        log = outcome.log
        for ax, (name, scale, label) in zip(axes, PANELS, strict=True):
            ax.plot(log["t"], log[name] * scale, lw=0.8, label=f"trial {rep + 1}")
            ax.set_ylabel(label)
    axes[0].legend(loc="upper right", fontsize=7)
    axes[-1].set_xlabel("time [s]")
    a = result.admittance
    axes[0].figure.suptitle(
        f"set {result.name}: m = {a.m:g} kg, b = {a.b:g} N·s/m ({result.n} trial(s))"
    )
    for ax in axes:
        ax.grid(alpha=0.3)
    if path is not None:
        axes[0].figure.savefig(path, dpi=110)
    return axes
