"""The per-tick numba kernels' decorator, cached beside the source: a kernel reads constants of its
own module only (numba freezes a global at compilation, its cache watches only that file)."""

from __future__ import annotations

from collections.abc import Callable

from numba import njit


def kernel(fn: Callable) -> Callable:
    """``numba.njit(cache=True)``; where numba has no writable place for the cache, uncached
    (compiled in every process)."""
    try:
        return njit(cache=True)(fn)
    except RuntimeError as e:
        if "no locator available" not in str(e):
            raise
        return njit(fn)
