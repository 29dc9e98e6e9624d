"""The ng-route memory of the covering LP's pricing (matec.bounds.ngroutes) and the bound it
lifts (matec.bounds.configuration with ``ng_routes``)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from conftest import INSTANCES
from matec.bounds.arcs import ArcCosts
from matec.bounds.configuration import configuration_bound, fleet_routes, route_costs
from matec.bounds.ngroutes import MAX_NEIGHBOURS, Neighbourhoods, plain_states
from matec.instance import load_instance
from matec.relaxation.enumerate import scenario_table


def test_ng_programme_equals_brute_force_over_2_cycle_free_ng_routes():
    """For random neighbourhoods, prices and limits on 7 tasks / 2 AGVs of the 36-task set:
    the programme over the memory states gives, within every limit, the best value of the
    enumerated walks that are ng-routes and have no ``l, q, l``; its walks are such walks."""
    instance = load_instance(INSTANCES / "paper-21x47-36t-5a.json")
    n = 7
    small = replace(instance, tasks=instance.tasks[:n], agvs=instance.agvs[:2])
    costs = route_costs(ArcCosts.from_instance(small), 1.0, 0.0, horizon=300)
    rng = np.random.default_rng(3)

    def brute(memory: Neighbourhoods, agv: int, prices: np.ndarray, limit: int) -> np.ndarray:
        best, stack = np.zeros(limit + 1), [[k] for k in range(n)]
        while stack:
            walk = stack.pop()
            if not memory.feasible(walk) or walk[-3:-2] == walk[-1:]:
                continue
            spent = costs.walk_cost(agv, walk) - int(costs.end[agv, walk[-1]])
            if spent > limit:
                continue
            total = costs.walk_cost(agv, walk)
            if total <= limit:
                best[total:] = np.maximum(best[total:], prices[walk].sum())
            stack += [walk + [k] for k in range(n) if k != walk[-1]]
        return best

    forbidden = 0
    for _ in range(8):
        memory = Neighbourhoods(n)
        for task in range(n):
            others = [j for j in range(n) if j != task]
            memory.sets[task] = {int(j) for j in rng.choice(others, rng.integers(0, 4), False)}
        prices = rng.random(n) ** 3  # skewed: repeating a dear task pays
        limit = int(rng.integers(150, 330))
        states = memory.states(np.arange(n))
        found = fleet_routes(costs, [0, 1], prices, limit, count=3, states=states)
        plain = fleet_routes(costs, [0, 1], prices, limit)
        for agv in range(2):
            expected = brute(memory, agv, prices, limit)
            assert found.values[agv] == pytest.approx(expected)
            forbidden += bool(np.any(plain.values[agv] > expected + 1e-9))
            for value, walk in found.routes[agv]:
                assert memory.feasible(walk) and costs.walk_cost(agv, walk) <= limit
                assert prices[walk].sum() == pytest.approx(value)
    assert forbidden  # the memory forbids walks the plain programme takes: the test sees it


def test_neighbourhoods_forbid_the_cycles_they_grow_on():
    """Growing on a walk with cycles makes it infeasible; a walk with every task once is
    always feasible; empty neighbourhoods give the plain states (one per task)."""
    memory = Neighbourhoods(6)
    assert memory.empty and memory.states(np.arange(6)).count == 6
    assert np.array_equal(plain_states(6).allowed, ~np.eye(6, dtype=bool))
    walk = [0, 1, 2, 0, 3, 4, 3]
    assert memory.feasible(walk)
    assert memory.grow(walk) and not memory.feasible(walk)
    assert memory.sets[1] == {0} and memory.sets[2] == {0} and memory.sets[4] == {3}
    assert memory.feasible([5, 4, 3, 2, 1, 0]) and memory.feasible([0, 1, 2, 3, 4, 5])
    assert not memory.grow(walk)  # nothing new to add
    assert memory.states(np.arange(6)).count == 6 + 3  # tasks 1, 2, 4 remember one task
    crowded = Neighbourhoods(MAX_NEIGHBOURS + 3)
    spokes = [0] + [x for k in range(1, MAX_NEIGHBOURS + 3) for x in (k, 0)]
    crowded.grow([0, *range(1, MAX_NEIGHBOURS + 3), 0])
    crowded.grow(spokes)
    assert max(len(s) for s in crowded.sets) <= MAX_NEIGHBOURS


@pytest.mark.parametrize(("first", "lifted"), [(2, 254), (18, 280)])
def test_ng_routes_lift_the_covering_lp_bound_within_the_least_relaxation(first, lifted):
    """Seven tasks of the 36-task / 10-AGV set from task ``first``, two AGVs: the LP over
    2-cycle-free q-routes closes below the ng-route one, which still stays at or below the
    least relaxation G2 over all scenarios (here equal to it: the plain LP stops at 248 and
    268)."""
    instance = load_instance(INSTANCES / "paper-21x47-36t-10a.json")
    small = replace(instance, tasks=instance.tasks[first : first + 7], agvs=instance.agvs[:2])
    arcs = ArcCosts.from_instance(small)
    plain = configuration_bound(arcs, 1.0, 0.0, lower=0.0, seconds=20)
    ng = configuration_bound(arcs, 1.0, 0.0, lower=0.0, seconds=20, ng_routes=True)
    assert plain.proven_optimal and ng.proven_optimal and ng.certified
    assert plain.value < ng.value == lifted <= scenario_table(small)["G2"].min()
