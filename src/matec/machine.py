"""Facts about the machine that size the work before it starts."""

from __future__ import annotations

from pathlib import Path

MEMINFO = Path("/proc/meminfo")


def available_bytes() -> int | None:
    """Memory the kernel can give new work without swapping (``MemAvailable``), or None where
    the system does not say (then no size check refuses anything)."""
    try:
        lines = MEMINFO.read_text().splitlines()
    except OSError:
        return None
    for line in lines:
        name, _, value = line.partition(":")
        if name == "MemAvailable":
            kilobytes = value.split()
            return int(kilobytes[0]) * 1024 if kilobytes and kilobytes[0].isdigit() else None
    return None
