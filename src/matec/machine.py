"""Facts about the machine that size the work before it starts."""

from __future__ import annotations

import os
from pathlib import Path

MEMINFO = Path("/proc/meminfo")

#: how many solves of this machine may run at once (set in each pool worker by
#: :func:`share_machine`): each gets that share of the available memory and of the cores
_solves = 1


def share_machine(solves: int) -> None:
    """Give each solve of this process ``1 / solves`` of the available memory and of the cores
    (a pool of ``solves`` workers solving side by side)."""
    global _solves
    _solves = max(1, int(solves))


def solves_side_by_side() -> int:
    """How many solves this process's share assumes run at once (:func:`share_machine`)."""
    return _solves


def cores() -> int:
    """The cores this process may run on (its CPU affinity where the system says)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def spare_core() -> bool:
    """True when this process's share of the cores (:func:`share_machine`) leaves one free
    beside a single-threaded solver: work may then run beside it without slowing it."""
    return cores() // _solves >= 2


def available_bytes() -> int | None:
    """This process's share (:func:`share_machine`) of the memory the kernel can give new work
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
            return int(kilobytes[0]) * 1024 // _solves
    return None
