"""Priority rules (the paper's Algorithm 4): who goes first when routes conflict.

A rule gets the :class:`Conflict` (the AGVs involved, when each reaches the conflict) and an
``evaluate(order)`` callback that routes the involved legs in that priority order and returns
their :class:`OrderCost` (wasted energy and time against the collision-free shortest legs). It
returns the chosen order, highest priority first.

Adding a rule: write a small class with a ``name`` and ``__call__(conflict, evaluate)`` and add it
to :data:`RULES`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from itertools import permutations
from typing import Protocol

from matec.errors import MatecInputError


@dataclass(frozen=True)
class Conflict:
    """AGVs whose legs meet, the first one being the AGV being planned.

    ``arrival[agv]``: second the AGV reaches the conflict cell; ``rank[agv]``: its position in the
    instance (ties in AGV order); ``remaining[agv]``: the collision-free seconds of the AGV's
    legs after the one in conflict (shortest paths plus dwells); ``horizon``: the latest
    projected finish (last committed second plus collision-free rest) of the AGVs *not*
    involved, so ``max(horizon, projected finishes of the involved)`` estimates the makespan.
    """

    agvs: tuple[str, ...]
    arrival: dict[str, int]
    rank: dict[str, int]
    remaining: dict[str, int] = field(default_factory=dict)
    horizon: int = 0


@dataclass(frozen=True)
class OrderCost:
    """Cost of routing the involved legs in one priority order."""

    wasted_energy: float
    wasted_time: int
    ends: dict[str, int] = field(default_factory=dict)  # last second of each routed leg

    @classmethod
    def infeasible(cls) -> OrderCost:
        """An order for which some leg found no route."""
        return cls(math.inf, 2**62)


Evaluate = Callable[[tuple[str, ...]], OrderCost]


class PriorityRule(Protocol):
    """Chooses a priority order for the AGVs of a conflict."""

    name: str

    def __call__(self, conflict: Conflict, evaluate: Evaluate) -> tuple[str, ...]:
        """The chosen order, highest priority first."""
        ...


class EnergyRule:
    """The paper's rule: try every order; least wasted energy wins, ties by wasted time."""

    name = "energy"

    def __call__(self, conflict: Conflict, evaluate: Evaluate) -> tuple[str, ...]:
        """Every permutation of the involved AGVs, evaluated; the cheapest one."""
        costs = {order: evaluate(order) for order in permutations(conflict.agvs)}
        return min(costs, key=lambda o: (costs[o].wasted_energy, costs[o].wasted_time))


class ArrivalRule:
    """The benchmark rule: the AGV that reaches the conflict first goes first (ties: AGV order)."""

    name = "arrival"

    def __call__(self, conflict: Conflict, evaluate: Evaluate) -> tuple[str, ...]:
        """Sorted by arrival at the conflict."""
        return tuple(sorted(conflict.agvs, key=lambda a: (conflict.arrival[a], conflict.rank[a])))


class MakespanRule:
    """Ours (not the paper's): the energy rule with the makespan first. Every order is
    evaluated; the least projected makespan wins (``max`` of the conflict's horizon and every
    involved AGV's leg end plus its collision-free rest), ties by wasted energy, then time. So
    the AGV with the longest remaining route goes first when it is the critical one, and the
    energy rule's choice stands when no order changes the projected makespan."""

    name = "makespan"

    def __call__(self, conflict: Conflict, evaluate: Evaluate) -> tuple[str, ...]:
        """Every permutation of the involved AGVs, evaluated; the least projected makespan."""
        costs = {order: evaluate(order) for order in permutations(conflict.agvs)}
        return min(
            costs, key=lambda o: (projected_makespan(conflict, costs[o]), *_energy(costs[o]))
        )


def projected_makespan(conflict: Conflict, cost: OrderCost) -> float:
    """The latest projected finish after routing one order (inf for an infeasible order)."""
    if not cost.ends:
        return math.inf
    ends = (cost.ends[a] + conflict.remaining.get(a, 0) for a in conflict.agvs)
    return float(max(conflict.horizon, *ends))


def _energy(cost: OrderCost) -> tuple[float, int]:
    return cost.wasted_energy, cost.wasted_time


class FixedRule:
    """No reordering: AGVs keep the instance order (plain prioritized planning, a baseline)."""

    name = "fixed"

    def __call__(self, conflict: Conflict, evaluate: Evaluate) -> tuple[str, ...]:
        """Sorted by instance position."""
        return tuple(sorted(conflict.agvs, key=conflict.rank.__getitem__))


RULES: dict[str, PriorityRule] = {
    rule.name: rule for rule in (EnergyRule(), ArrivalRule(), FixedRule(), MakespanRule())
}


def get_rule(name: str) -> PriorityRule:
    """The rule registered under ``name``."""
    try:
        return RULES[name]
    except KeyError:
        raise MatecInputError(
            "rule", f"unknown priority rule {name!r}; choose from {', '.join(RULES)}"
        ) from None
