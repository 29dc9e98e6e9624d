"""How values are shown to people: names safe for a terminal, numbers, counted nouns.

Every name read from a file (instance, ids, schedule fields) goes through :func:`safe` before it
is printed, so control characters and terminal escape sequences never reach the terminal; numbers
go through :func:`number`, so an integral value prints as an integer (``2950700``, never
``2.9507e+06`` or ``79100.0``).
"""

from __future__ import annotations

import math
import re
import sys
import unicodedata
from collections.abc import Sequence
from pathlib import Path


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


def big_count(value: int) -> str:
    """Exact with thousands separators below 10^9, else scientific (``2.1e+45``), also beyond
    the largest float (500 tasks give 1e+1100 scenarios: ``float()`` was an OverflowError
    traceback) and beyond the digits ``str()`` converts."""
    if value < 10**9:
        return f"{value:,}"
    if value <= sys.float_info.max:
        return f"{float(value):.2g}"
    exponent = int(math.log10(value)) - 1  # log10 of an int needs neither float() nor str()
    leading = round(value / 10**exponent)  # 2 or 3 digits: 10..100
    if leading >= 100:
        exponent, leading = exponent + 1, round(value / 10 ** (exponent + 1))
    mantissa = f"{leading / 10:.2g}"
    if mantissa == "10":  # rounded up to the next power of ten
        exponent, mantissa = exponent + 1, "1"
    return f"{mantissa}e+{exponent + 1}"


def file_names(paths: Sequence[Path]) -> str:
    """The names of files written into one folder, numbered ones in their order and a long run
    of them shortened (``front-1.json .. front-40.json``)."""

    def order(name: str) -> tuple[str, int, str]:
        match = re.fullmatch(r"(.*?)-(\d+)(\.\w+)?", name)
        return (match[1], int(match[2]), match[3] or "") if match else (name, -1, "")

    names = sorted((p.name for p in paths), key=order)
    numbered = [n for n in names if order(n)[1] >= 0]
    if len(numbered) > 6:
        names = [n for n in names if n not in numbered[1:-1]]
        names[names.index(numbered[0])] = f"{numbered[0]} .. {numbered[-1]}"
        names.remove(numbered[-1])
    return ", ".join(names)


def count(n: int, noun: str, plural: str | None = None) -> str:
    """``1 workstation``, ``3 workstations`` (``plural`` for irregular nouns)."""
    return f"{n:,} {noun if n == 1 else plural or noun + 's'}"
