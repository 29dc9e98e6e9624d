"""How big an enumeration is, and the one guard every enumerating command runs before starting.

Enumerating commands (``matec relax``, ``solve``, ``validate``) build the table of *all*
scenarios with their lower bounds. Its size is known before any work: ``n! C(n-1, m-1)``
scenarios (:func:`~matec.relaxation.enumerate.scenario_count`), and for the workstation-capacity
bound ``n!`` scenarios per tasks-per-AGV composition ``c`` times
:func:`~matec.relaxation.capacity.combinations_per_scenario` combinations each.
:func:`check_enumerable` compares both with the limits below and refuses with one message that
says how big the work is and what to run instead.

The limits come from ``scripts/bench_limits.py`` (2-core machine, shared): the MDTSP table
evaluates about 530,000 scenarios per second (8 tasks / 3 AGVs of the 21x47 layout: 846,720 in
1.6 s), so :data:`ENUMERATION_LIMIT` costs about 10 s; the capacity bound about 390,000
combinations per second (5 tasks / 3 AGVs / 3 workstations of the 21x47 layout: 4,374,000 in
11 s), so :data:`CAPACITY_WORK_LIMIT` costs under a minute.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from matec.display import big_count
from matec.errors import MatecInputError
from matec.instance import Instance
from matec.relaxation.capacity import CAPACITY_WORK_LIMIT, combinations_per_scenario
from matec.relaxation.capacity import DEFAULT_MAX_COMBINATIONS as CAPACITY_PER_SCENARIO_LIMIT

#: Largest number of scenarios any command enumerates (``matec relax --limit`` can lower it).
ENUMERATION_LIMIT = 5_000_000


@dataclass(frozen=True)
class EnumerationWork:
    """The size of enumerating one instance: scenarios and, if asked for, capacity combinations.

    ``capacity_combinations`` and ``capacity_per_scenario`` are ``None`` when not computed (the
    scenario count alone is already over the limit, or the capacity bound was not asked for).
    """

    tasks: int
    agvs: int
    workstations: int
    scenarios: int
    capacity_combinations: int | None = None
    capacity_per_scenario: int | None = None

    def __post_init__(self) -> None:
        if min(self.tasks, self.agvs, self.workstations, self.scenarios) < 0:
            raise ValueError(f"negative size in {self}")

    def describe(self) -> str:
        """``36 tasks / 5 AGVs give 2.1e+45 scenarios`` (exact below a billion)."""
        return (
            f"{self.tasks} tasks / {self.agvs} AGVs give {big_count(self.scenarios)} "
            f"scenario{'s' if self.scenarios != 1 else ''}"
        )

    def capacity_affordable(self) -> bool:
        """True when the capacity bound fits both of its limits."""
        return (
            self.capacity_combinations is not None
            and self.capacity_combinations <= CAPACITY_WORK_LIMIT
            and self.capacity_per_scenario is not None
            and self.capacity_per_scenario <= CAPACITY_PER_SCENARIO_LIMIT
        )


def enumeration_work(
    instance: Instance,
    *,
    allow_idle: bool | None = None,
    capacity: bool = True,
    limit: float = ENUMERATION_LIMIT,
) -> EnumerationWork:
    """The size of the instance's enumeration (capacity combinations only when within ``limit``)."""
    from matec.relaxation.enumerate import compositions, count_for

    n, m, s = len(instance.tasks), len(instance.agvs), len(instance.workstations)
    idle = instance.parameters.allow_idle_agvs if allow_idle is None else allow_idle
    scenarios = count_for(instance, idle)
    if not capacity or scenarios > limit:
        return EnumerationWork(n, m, s, scenarios)
    per = [combinations_per_scenario(s, c) for c in compositions(n, m, idle)]
    total = math.factorial(n) * sum(per)
    return EnumerationWork(n, m, s, scenarios, total, max(per, default=0))


def check_enumerable(
    instance: Instance,
    *,
    command: str,
    instead: str,
    capacity: bool = False,
    allow_idle: bool | None = None,
    limit: float = ENUMERATION_LIMIT,
) -> EnumerationWork:
    """The work of enumerating ``instance``, or :class:`MatecInputError` when it is too big.

    ``command`` names the refusing command in the message, ``instead`` what to run instead (a
    sentence such as ``"use `matec plan FILE` or `matec heuristic FILE --seed 1`"``);
    ``capacity=True`` also requires the capacity bound to be affordable (``relax --capacity``,
    ``--relaxation capacity``).
    """
    work = enumeration_work(instance, allow_idle=allow_idle, capacity=True, limit=limit)
    if work.scenarios > limit:
        raise MatecInputError(
            command,
            f"{work.describe()}, more than the {limit:,.0f} that can be enumerated; {instead}",
        )
    if capacity and not work.capacity_affordable():
        raise MatecInputError(
            command,
            f"{work.describe()} whose workstation-capacity bounds need "
            f"{big_count(work.capacity_combinations or 0)} combinations (at most "
            f"{big_count(work.capacity_per_scenario or 0)} per scenario; limits "
            f"{CAPACITY_WORK_LIMIT:,} in all and {CAPACITY_PER_SCENARIO_LIMIT:,} per scenario); "
            f"use the MDTSP bounds instead ({_mdtsp_hint(command)})",
        )
    return work


def _mdtsp_hint(command: str) -> str:
    return "without --capacity" if command.startswith("relax") else "--relaxation mdtsp"
