"""Facts about the machine that size the work before it starts."""

from __future__ import annotations

from pathlib import Path

MEMINFO = Path("/proc/meminfo")

#: how many solves of this machine may be building models at once (set in each pool worker by
#: :func:`share_memory`): each gets that share of the available memory
_memory_share = 1


def share_memory(solves: int) -> None:
    """Give each model of this process ``1 / solves`` of the available memory (a pool of
    ``solves`` workers building models side by side)."""
    global _memory_share
    _memory_share = max(1, int(solves))


def available_bytes() -> int | None:
    """This process's share (:func:`share_memory`) of the memory the kernel can give new work
    without swapping (``MemAvailable``), or None where the system does not say (then no size
    check refuses anything)."""
    try:
        lines = MEMINFO.read_text().splitlines()
    except OSError:
        return None
    for line in lines:
        name, _, value = line.partition(":")
        if name == "MemAvailable":
            kilobytes = value.split()
            if not (kilobytes and kilobytes[0].isdigit()):
                return None
            return int(kilobytes[0]) * 1024 // _memory_share
    return None
