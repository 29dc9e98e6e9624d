"""Subset-row cuts on the covering LP of the G2 bound (matec.bounds.subsetrow, the pricing of
matec.bounds.configuration charging them)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from conftest import INSTANCES
from matec.bounds.arcs import ArcCosts
from matec.bounds.configuration import configuration_bound, fleet_routes, route_costs
from matec.bounds.ngroutes import Neighbourhoods
from matec.bounds.subsetrow import SubsetRow, cut_layout, separate
from matec.instance import load_instance
from matec.relaxation.enumerate import scenario_table


def test_cut_coefficient_counts_pairs_within_the_memory():
    """Two of the three tasks within the memory charge one, three charge one, a walk that
    leaves the memory between them starts again at 0; repeats within the memory count."""
    cut = SubsetRow((0, 1, 2), frozenset({0, 1, 2, 3}))
    assert cut.coefficient([0, 1]) == 1
    assert cut.coefficient([0, 3, 2]) == 1
    assert cut.coefficient([0, 1, 2]) == 1
    assert cut.coefficient([0, 4, 1]) == 0  # 4 is outside the memory
    assert cut.coefficient([5, 0, 6]) == 0
    assert cut.coefficient([0, 3, 0, 1, 2, 0]) == 2  # five visits: floor(5 / 2)
    with pytest.raises(ValueError, match="3 tasks"):
        SubsetRow((0, 1, 1), frozenset({0, 1}))


def _charges(walk, sigma, cuts) -> float:
    """The cuts' charges of ``walk`` at the cut prices ``sigma``."""
    return sum(s * c.coefficient(walk) for s, c in zip(sigma, cuts, strict=True))


def _brute(costs, memory, cuts, sigma, agv, prices, limit):
    """The best value within every limit over the enumerated 2-cycle-free ng walks."""
    n = costs.n_tasks
    best, stack = np.zeros(limit + 1), [[k] for k in range(n)]
    while stack:
        walk = stack.pop()
        if not memory.feasible(walk) or walk[-3:-2] == walk[-1:]:
            continue
        if costs.walk_cost(agv, walk) - int(costs.end[agv, walk[-1]]) > limit:
            continue
        total = costs.walk_cost(agv, walk)
        if total <= limit:
            value = prices[walk].sum() - _charges(walk, sigma, cuts)
            best[total:] = np.maximum(best[total:], value)
        stack += [walk + [k] for k in range(n) if k != walk[-1]]
    return best


def test_cut_programme_equals_brute_force_over_charged_walks():
    """For random cuts, cut prices, neighbourhoods, prices and limits on 7 tasks / 2 AGVs of
    the 36-task set: the programme over the parity states gives, within every limit, the best
    value less the cuts' charges of the enumerated 2-cycle-free ng walks, and its walks are
    worth what it says; the charges lower some value (the test sees the cuts)."""
    instance = load_instance(INSTANCES / "paper-21x47-36t-5a.json")
    n = 7
    small = replace(instance, tasks=instance.tasks[:n], agvs=instance.agvs[:2])
    costs = route_costs(ArcCosts.from_instance(small), 1.0, 0.0, horizon=300)
    rng = np.random.default_rng(5)
    lowered = 0
    for trial in range(6):
        memory = Neighbourhoods(n)
        if trial % 2:
            for task in range(n):
                others = [j for j in range(n) if j != task]
                memory.sets[task] = {int(j) for j in rng.choice(others, rng.integers(0, 3), False)}
        cuts = []
        for _ in range(int(rng.integers(1, 4))):
            triple = tuple(int(k) for k in rng.choice(n, 3, replace=False))
            extra = {int(k) for k in rng.choice(n, rng.integers(0, 3), replace=False)}
            cuts.append(SubsetRow(triple, frozenset(triple) | extra))
        sigma = rng.random(len(cuts)) * 0.6
        prices = rng.random(n) ** 2
        limit = int(rng.integers(150, 300))
        states = memory.states(np.arange(n))
        layout = cut_layout(states, n, cuts, None).priced(sigma)
        found = fleet_routes(costs, [0, 1], prices, limit, count=3, layout=layout)
        plain = fleet_routes(costs, [0, 1], prices, limit, states=states)
        for agv in range(2):
            expected = _brute(costs, memory, cuts, sigma, agv, prices, limit)
            assert found.values[agv] == pytest.approx(expected)
            lowered += bool(np.any(plain.values[agv] > expected + 1e-9))
            for value, walk in found.routes[agv]:
                assert memory.feasible(walk) and costs.walk_cost(agv, walk) <= limit
                assert prices[walk].sum() - _charges(walk, sigma, cuts) == pytest.approx(value)
    assert lowered


def test_separation_finds_the_cut_a_fractional_solution_violates():
    """Three routes serving two tasks each of {0, 1, 2} at one half each violate its cut
    (1.5 > 1), found with the memory their walks span; a solution of one route is not cut."""
    walks = [[0, 1], [1, 3, 2], [2, 0], [4]]
    x = np.array([0.5, 0.5, 0.5, 1.0])
    cuts = separate(walks, x, 5, [])
    assert cuts and cuts[0].tasks == (0, 1, 2) and cuts[0].memory == frozenset({0, 1, 2, 3})
    assert _charges(walks[0], [0.5], cuts) + _charges(walks[1], [0.5], cuts) == pytest.approx(1)
    assert sum(cuts[0].coefficient(w) * v for w, v in zip(walks, x, strict=True)) == 1.5
    assert not separate([[0, 1, 2], [3]], np.array([1.0, 1.0]), 4, [])
    assert not separate(walks, x, 5, cuts)  # known cuts are not found again


@pytest.mark.parametrize(("first", "lifted"), [(2, 254), (18, 280)])
def test_subset_row_cuts_lift_the_plain_lp_within_the_least_relaxation(first, lifted):
    """Seven tasks of the 36-task / 10-AGV set from task ``first``, two AGVs, without
    ng-routes: the LP over 2-cycle-free q-routes closes at 248 and 268; with the subset-row
    cuts it violates (the pricing charging them) the bound rises to the least relaxation G2 of
    all enumerated scenarios, and never above it."""
    instance = load_instance(INSTANCES / "paper-21x47-36t-10a.json")
    small = replace(instance, tasks=instance.tasks[first : first + 7], agvs=instance.agvs[:2])
    arcs = ArcCosts.from_instance(small)
    plain = configuration_bound(arcs, 1.0, 0.0, lower=0.0, seconds=20)
    cut = configuration_bound(arcs, 1.0, 0.0, lower=0.0, seconds=20, subset_rows=True)
    assert plain.proven_optimal and cut.proven_optimal and cut.certified
    assert plain.value < cut.value == lifted <= scenario_table(small)["G2"].min()


def test_a_cut_restricted_to_some_tasks_keeps_its_tasks_or_is_dropped():
    """In the indices of a subset of tasks: the memory loses the tasks outside, the cut is
    dropped when one of its three tasks is outside."""
    cut = SubsetRow((4, 7, 9), frozenset({4, 5, 7, 9}))
    index = {4: 0, 7: 1, 9: 2}
    assert cut.restricted(index) == SubsetRow((0, 1, 2), frozenset({0, 1, 2}))
    assert cut.restricted({4: 0, 7: 1}) is None


def test_a_priced_cut_keeps_every_task_in_the_exact_pricing():
    """Under the triangle inequality the exact pricing leaves out the tasks of price 0, but
    not while a cut has a price (removing a task can join two pieces within a memory)."""
    from matec.bounds.configuration import _Master

    instance = load_instance(INSTANCES / "paper-21x47-36t-5a.json")
    small = replace(instance, tasks=instance.tasks[:6], agvs=instance.agvs[:2])
    master = _Master(route_costs(ArcCosts.from_instance(small), 1.0, 0.0, horizon=300))
    prices = np.array([0.0, 0.5, 0.0, 1.0, 0.2, 0.0])
    assert master.shortcuts and list(master.exact_tasks(prices)) == [1, 3, 4]
    master.cuts, master.sigma = [SubsetRow((1, 3, 4), frozenset({1, 2, 3, 4}))], np.array([0.3])
    assert list(master.exact_tasks(prices)) == list(range(6))
    assert master.total(prices) == pytest.approx(1.7 - 0.3)
