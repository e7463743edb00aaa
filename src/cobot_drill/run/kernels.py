"""The per-tick numba kernels' decorator (issue 25): compiled once and cached beside the source.

A kernel reads constants of its own module only, others as arguments: numba freezes a global's
value at compilation and its cache watches only the kernel's own file."""

from __future__ import annotations

from collections.abc import Callable

from numba import njit


def kernel(fn: Callable) -> Callable:
    """``numba.njit(cache=True)``, or without the cache where numba finds no writable place for
    it (the package's folder and the user's cache directory read-only): then compiled in every
    process (numba raises RuntimeError 'no locator available' at the decoration)."""
    try:
        return njit(cache=True)(fn)
    except RuntimeError as e:
        if "no locator available" not in str(e):
            raise
        return njit(fn)
