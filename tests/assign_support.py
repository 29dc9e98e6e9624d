"""Helpers shared by the task-assignment tests: exact fronts by enumerating every scenario."""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator

import numpy as np

from matec.instance import Instance
from matec.objectives import Objectives
from matec.pareto import nondominated_mask
from matec.relaxation.bounds import scenario_bound
from matec.scenario import Scenario
from matec.travel import TravelGraph


def all_scenarios(instance: Instance) -> Iterator[Scenario]:
    """Every ordered assignment (each AGV at least one task unless idle AGVs are allowed)."""
    tasks = [k.id for k in instance.tasks]
    n_agvs = len(instance.agvs)
    low = 0 if instance.parameters.allow_idle_agvs else 1
    agv_ids = tuple(a.id for a in instance.agvs)
    for counts in itertools.product(range(low, len(tasks) + 1), repeat=n_agvs):
        if sum(counts) != len(tasks):
            continue
        for order in itertools.permutations(tasks):
            cuts = np.cumsum((0, *counts))
            yield Scenario(agv_ids, tuple(order[cuts[i] : cuts[i + 1]] for i in range(n_agvs)))


def exact_front(
    instance: Instance, evaluate: Callable[[Scenario], Objectives | None]
) -> set[tuple[float, ...]]:
    """The non-dominated objective vectors over all scenarios (as a set of tuples)."""
    points = [o.as_tuple() for s in all_scenarios(instance) if (o := evaluate(s)) is not None]
    array = np.array(points, dtype=float)
    return {tuple(p) for p in array[nondominated_mask(array)]}


def front_of(points: np.ndarray) -> set[tuple[float, ...]]:
    """A result's front as a set of tuples."""
    return {tuple(float(v) for v in p) for p in points}


_FRONTS: dict[str, frozenset[tuple[float, ...]]] = {}


def relaxation_front(instance: Instance) -> frozenset[tuple[float, ...]]:
    """The exact relaxation front over all scenarios (computed once per instance content)."""
    key = instance.content_hash
    if key not in _FRONTS:
        travel = TravelGraph(instance)
        _FRONTS[key] = frozenset(
            exact_front(instance, lambda s: scenario_bound(instance, s, travel).objectives)
        )
    return _FRONTS[key]
