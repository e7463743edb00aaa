"""Interruptions (Ctrl-C, SIGTERM) shared by the signal handler (:mod:`.exits`) and the run folders
(:mod:`.outputs`): the first signal recorded, checked at safe points, never cutting a critical
section (a rename and its bookkeeping) in two."""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from typing import Any

#: Set when the main thread starts handling an interruption (removing its partial folders).
handling_interrupt = threading.Event()


class Interrupted(KeyboardInterrupt):
    """The run was interrupted by the signal ``signum`` (SIGINT: Ctrl-C, or SIGTERM)."""

    def __init__(self, signum: int = signal.SIGINT):
        self.signum = int(signum)
        super().__init__(signal_name(signum))


def signal_name(signum: int) -> str:
    """``"SIGINT"`` for ``signal.SIGINT`` and so on."""
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


_state = threading.local()  # per thread: depth of critical sections
_interrupt: dict[str, Any] = {"signum": None, "deferred": False}


def request_interrupt(signum: int) -> None:
    """Record that the run was asked to stop (the signal handler's first step)."""
    if _interrupt["signum"] is None:
        _interrupt["signum"] = int(signum)


def interrupt_pending() -> int | None:
    """The signal that interrupted this run, or None."""
    return _interrupt["signum"]


def reset_interrupt() -> None:
    """Forget a recorded interruption (for tests and long-lived processes)."""
    _interrupt["signum"] = None
    _interrupt["deferred"] = False


def check_interrupt() -> None:
    """Raise :class:`Interrupted` if an interruption was requested (a safe point of the run)."""
    if _interrupt["signum"] is not None:
        raise Interrupted(_interrupt["signum"])


def in_critical_section() -> bool:
    """Whether this thread is inside :func:`critical_section` (a signal handler then defers)."""
    return getattr(_state, "depth", 0) > 0


def defer_interrupt() -> None:
    """Called by a signal handler inside a critical section: raise when the section ends."""
    _interrupt["deferred"] = True


@contextlib.contextmanager
def critical_section() -> Iterator[None]:
    """A section an interruption must not cut in two: a signal inside raises at its end."""
    _state.depth = getattr(_state, "depth", 0) + 1
    try:
        yield
    finally:
        _state.depth -= 1
    if _state.depth == 0 and _interrupt["deferred"]:
        _interrupt["deferred"] = False
        raise Interrupted(_interrupt["signum"] or signal.SIGINT)
