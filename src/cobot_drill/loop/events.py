"""Typed events of a run: a kind (:class:`EventKind`), a time [s] since taring and a small
mapping of data, never free text to search; :attr:`Event.text` renders one for people."""

from __future__ import annotations

import dataclasses
import enum
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any


class EventKind(enum.StrEnum):
    """What can happen in a trial or an episode."""

    STAGE_MOVED = "stage_moved"  # data: hole, distance_mm, duration_s
    DRIVING = "driving"
    CONTACT = "contact"  # first contact of the bit: penetration phase
    OPERATOR_PHASE = "operator_phase"  # data: phase (the operator's human.Phase name)
    TARGET_REACHED = "target_reached"  # the operator judged the displayed depth reached
    RELEASE = "release"  # the operator let go of the handle
    SAFETY_STOP = "safety_stop"  # data: reason, detail
    BREAK_THROUGH = "break_through"  # data: hole
    ADMITTANCE_MODE = "admittance_mode"  # data: mode, m, b (a scheduled admittance switched)
    COMPLETE = "complete"


_TEXT = {
    EventKind.STAGE_MOVED: "stage moved the board to hole {hole} ({distance_mm:.0f} mm in "
    "{duration_s:.2f} s)",
    EventKind.DRIVING: "driving phase",
    EventKind.CONTACT: "contact: penetration phase",
    EventKind.OPERATOR_PHASE: "operator: {phase}",
    EventKind.TARGET_REACHED: "target depth reached (display)",
    EventKind.RELEASE: "human released the handle",
    EventKind.SAFETY_STOP: "safety stop: {reason} ({detail})",
    EventKind.BREAK_THROUGH: "break-through at hole {hole}",
    EventKind.ADMITTANCE_MODE: "admittance mode {mode} (m = {m:g} kg, b = {b:g} N·s/m)",
    EventKind.COMPLETE: "trial complete",
}


@dataclasses.dataclass(frozen=True)
class Event:
    """One event: ``t`` since taring [s], its ``kind``, read-only ``data`` (:class:`EventKind`)."""

    t: float
    kind: EventKind
    data: Mapping[str, Any] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "kind", EventKind(self.kind))
        object.__setattr__(self, "data", MappingProxyType(dict(self.data)))

    @property
    def text(self) -> str:
        """A sentence for people."""
        return _TEXT[self.kind].format(**self.data)

    def as_dict(self) -> dict[str, Any]:
        return {"t_s": self.t, "kind": self.kind.value, **dict(self.data)}
