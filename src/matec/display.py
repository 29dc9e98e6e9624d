"""How values are shown to people: names safe for a terminal, numbers, counted nouns.

Every name read from a file (instance, ids, schedule fields) goes through :func:`safe` before it
is printed, so control characters and terminal escape sequences never reach the terminal; numbers
go through :func:`number`, so an integral value prints as an integer (``2950700``, never
``2.9507e+06`` or ``79100.0``).
"""

from __future__ import annotations

import math
import unicodedata


def safe(text: object) -> str:
    """The text with every control or invisible-format character escaped (``\\x1b``, ``\\n``).

    Printable characters (any script) stay as they are; the result is one line.
    """
    out = []
    for char in str(text):
        if unicodedata.category(char) in ("Cc", "Cf", "Cs", "Co", "Cn", "Zl", "Zp"):
            code = ord(char)
            out.append(
                f"\\x{code:02x}"
                if code < 0x100
                else f"\\u{code:04x}"
                if code < 0x10000
                else f"\\U{code:08x}"
            )
        else:
            out.append(char)
    return "".join(out)


def number(value: float | int) -> str:
    """An integral value as an integer, any other as up to 6 significant digits (``12.5``)."""
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, int):
        return str(value)
    value = float(value)
    if math.isfinite(value) and value == int(value) and abs(value) < 1e16:
        return str(int(value))
    return f"{value:.6g}"


def count(n: int, noun: str, plural: str | None = None) -> str:
    """``1 workstation``, ``3 workstations`` (``plural`` for irregular nouns)."""
    return f"{n:,} {noun if n == 1 else plural or noun + 's'}"
