"""Timing helpers of the benchmark scripts (``scripts/bench_*.py``)."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from typing import Any


def timed(f: Callable[[], Any]) -> tuple[float, float]:
    """(wall, CPU) time of ``f()`` [s] (CPU time: this process's, immune to time-sharing)."""
    w0, c0 = time.perf_counter(), time.process_time()
    f()
    return time.perf_counter() - w0, time.process_time() - c0


def best(times: Iterable[tuple[float, float]]) -> tuple[float, float]:
    """Best wall and best CPU time of ``(wall, cpu)`` pairs."""
    walls, cpus = zip(*times, strict=True)
    return min(walls), min(cpus)
