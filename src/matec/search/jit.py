"""Compiling the searches' inner loops (numba), the machine code cached.

numba keeps the compiled code beside the module, as Python keeps the bytecode; where no cache
folder can be written, a process compiles anew (about a second per function) instead of
failing at import.
"""

from __future__ import annotations

from collections.abc import Callable

from numba import njit


def compiled(function: Callable) -> Callable:
    """``function`` compiled to machine code (no Python objects inside, the GIL released)."""
    try:
        return njit(cache=True, nogil=True)(function)
    except RuntimeError:  # numba: "cannot cache function ...: no locator available"
        return njit(nogil=True)(function)
