"""Figure style of the report: the project's palette (:mod:`cobot_drill.recording.palette`) and
matplotlib defaults (``with style.figure_style(): ...``; docs/recording.md, "Colours")."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import matplotlib
from cycler import cycler

from cobot_drill.recording.palette import (
    EXTRA_SET_COLORS,
    JOINT_COLORS,
    PHASE_COLORS,
    SET_COLORS,
    SIGNAL_COLORS,
    lighter,
    to_mpl,
)
from cobot_drill.recording.palette import set_color as _set_rgb

__all__ = [
    "EXTRA_SET_COLORS",
    "FIGSIZE",
    "JOINT_COLORS",
    "PHASE_COLORS",
    "RC",
    "SET_COLORS",
    "SIGNAL_COLORS",
    "UNITS",
    "apply",
    "axis_label",
    "figure_style",
    "lighter",
    "set_color",
    "signal_color",
]

#: A one-column figure [in].
FIGSIZE = (6.4, 3.6)

#: Units of the quantities the figures plot (SI, or the scaled unit a figure shows).
UNITS: dict[str, str] = {
    "t": "s",
    "F_int": "N",
    "F_filt": "N",
    "F_h": "N",
    "F_contact": "N",
    "v": "mm/s",
    "v_ref": "mm/s",
    "depth": "mm",
    "tip_depth": "mm",
    "distance": "mm",
    "E_h": "J",
    "m": "kg",
    "b": "N·s/m",
    "k_eq": "N/m",
    "f": "Hz",
    "|H|": "dB",
    "arg H": "°",
    "q": "rad",
}

#: matplotlib rcParams of the report's figures.
RC: dict[str, object] = {
    "figure.figsize": FIGSIZE,
    "figure.dpi": 110,
    "savefig.dpi": 150,
    "savefig.bbox": "tight",
    "font.size": 10,
    "axes.titlesize": 11,
    "axes.labelsize": 10,
    "xtick.labelsize": 9,
    "ytick.labelsize": 9,
    "legend.fontsize": 8,
    "legend.framealpha": 0.85,
    "lines.linewidth": 1.3,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "figure.constrained_layout.use": True,
}


def set_color(name: str, order: int = 0) -> tuple[float, float, float]:
    """Parameter set ``name``'s colour (I, II, III fixed; others by ``order``), matplotlib RGB."""
    return to_mpl(_set_rgb(name, order))


def signal_color(name: str) -> tuple[float, float, float]:
    """A logged signal's matplotlib RGB colour; KeyError listing the known ones."""
    if name not in SIGNAL_COLORS:
        raise KeyError(f"no colour for signal {name!r}; known: {', '.join(SIGNAL_COLORS)}")
    return to_mpl(SIGNAL_COLORS[name])


def axis_label(name: str, unit: str | None = None) -> str:
    """``"name [unit]"`` (the unit from :data:`UNITS` when not given; none: the name alone)."""
    unit = UNITS.get(name) if unit is None else unit
    return f"{name} [{unit}]" if unit else name


def _rc() -> dict[str, object]:
    cycle = [set_color(n) for n in SET_COLORS] + [to_mpl(c) for c in EXTRA_SET_COLORS]
    return {**RC, "axes.prop_cycle": cycler(color=cycle)}


def apply() -> None:
    """Make :data:`RC` (and the set colours as colour cycle) matplotlib's defaults."""
    matplotlib.rcParams.update(_rc())


@contextlib.contextmanager
def figure_style() -> Iterator[None]:
    """The report's style for the figures made inside the ``with`` block only."""
    with matplotlib.rc_context(_rc()):
        yield
