"""Certified lower bounds over all assignments and schedules, and the certified gap of a front.

``lower_bound_set(instance)`` -> :class:`BoundSet` (ideal-point bounds G1..G4 and weighted-sum
bounds over a grid, each with how it was obtained); ``certified_gap(front, bound_set)`` ->
:class:`CertifiedGap`. Proofs: docs/bounds.md.

``arcs``      the routing relaxation's arc costs (time, energy)
``routing``   the least routing cost over all scenarios: assignment MILP with route cuts (HiGHS)
``makespan``  G2/G4: average, single-task and workstation-capacity bounds
``configuration``  G2/G4: the covering LP of the AGVs' routes within a limit (bisection)
``partition`` G2: the set-partitioning MIP of the AGVs' elementary task sets within a limit
``boundset``  the set, its grid, JSON and CSV
``gap``       certified gaps of fronts
"""

from matec.bounds.boundset import (
    Bound,
    BoundMethod,
    BoundSet,
    BoundStatus,
    TradeOff,
    WeightedBound,
    lower_bound_set,
)
from matec.bounds.gap import CertifiedGap, certified_gap

__all__ = [
    "Bound",
    "BoundMethod",
    "BoundSet",
    "BoundStatus",
    "CertifiedGap",
    "TradeOff",
    "WeightedBound",
    "certified_gap",
    "lower_bound_set",
]
