"""Compiling the searches' inner loops (numba), the machine code cached beside the module.

numba keeps the compiled code in the module's ``__pycache__``, as Python keeps the bytecode.
Where that folder cannot be written, nothing is cached (numba would fall back to a folder in
the user's home): each process compiles anew, about a second per function.
"""

from __future__ import annotations

import inspect
import tempfile
from collections.abc import Callable
from pathlib import Path

from numba import njit


def cache_beside(function: Callable) -> bool:
    """Can ``function``'s compiled code be cached in its module's ``__pycache__`` (the folder
    made where missing, a file written and removed there to find out)?"""
    folder = Path(inspect.getfile(function)).parent / "__pycache__"
    try:
        folder.mkdir(exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return False
    return True


def compiled(function: Callable) -> Callable:
    """``function`` compiled to machine code (no Python objects inside, the GIL released)."""
    return njit(cache=cache_beside(function), nogil=True)(function)
