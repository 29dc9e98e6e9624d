"""The route-partition bound on G2: its task sets, a hand-computed case, exactness on subsets."""

from __future__ import annotations

import itertools
from dataclasses import replace

import pytest

from conftest import INSTANCES
from matec.bounds.arcs import ArcCosts
from matec.bounds.configuration import configuration_bound, route_costs
from matec.bounds.partition import (
    Partition,
    least_units,
    partition_bound,
    partition_exists,
    task_sets,
)
from matec.bounds.routing import routing_bound
from matec.instance import Instance, load_instance
from matec.relaxation.bounds import scenario_bound
from matec.scenario import Scenario
from test_bounds import two_agvs_one_station


def tasks_and_agvs(name: str, first: int, last: int, agvs: int) -> Instance:
    """Tasks ``first..last-1`` and the first AGVs of a 21x47 set."""
    instance = load_instance(INSTANCES / f"paper-21x47-{name}.json")
    return replace(instance, tasks=instance.tasks[first:last], agvs=instance.agvs[:agvs])


def brute_sets(costs, agv: int, limit: int) -> dict[int, int]:
    """Every task set of ``agv`` within ``limit`` and its least cost, over all orders."""
    out: dict[int, int] = {}
    for size in range(1, costs.n_tasks + 1):
        for order in itertools.permutations(range(costs.n_tasks), size):
            cost = costs.walk_cost(agv, order)
            mask = sum(1 << k for k in order)
            if cost <= limit and cost < out.get(mask, limit + 1):
                out[mask] = cost
    return out


def best_order(costs, agv: int, tasks: tuple[int, ...]) -> tuple[int, ...]:
    """The cheapest order of a few tasks for one AGV (all permutations)."""
    return min(itertools.permutations(tasks), key=lambda order: costs.walk_cost(agv, order))


def test_task_sets_are_every_set_within_the_limit_at_its_least_cost():
    """6 tasks / 2 AGVs of the 36-task set against all orders of all subsets, at limits from
    where single tasks barely fit to where 4-5 tasks do."""
    instance = tasks_and_agvs("36t-10a", 0, 6, 2)
    costs = route_costs(ArcCosts.from_instance(instance), 1.0, 0.0, horizon=400)
    for limit in (90, 150, 230, 330):
        sets = task_sets(costs, limit)
        assert sets is not None
        for agv in range(2):
            mine = sets.agv == agv
            found = dict(zip(sets.mask[mine].tolist(), sets.cost[mine].tolist(), strict=True))
            assert found == brute_sets(costs, agv, limit)
    assert task_sets(costs, 330, max_columns=10) is None  # over the cap: not attempted


def test_partition_bound_by_hand():
    """Two tasks, two AGVs, each AGV 22 s for its own task (test_bounds' two_agvs_one_station):
    no scenario keeps both AGVs within 21 s, and one at 22 s; the bisection from 0 closes at
    22 with that scenario as its witness."""
    arcs = ArcCosts.from_instance(two_agvs_one_station())
    found = partition_bound(arcs, 1.0, 0.0, lower=0.0, seconds=10)
    assert found is not None and found.proven_optimal and found.value == 22
    assert sorted(found.witness) == [(0, (0,)), (1, (1,))]


def test_an_uncovered_task_needs_no_mip():
    """A limit below some task's cheapest route: infeasible without HiGHS."""
    costs = route_costs(ArcCosts.from_instance(two_agvs_one_station()), 1.0, 0.0, horizon=40)
    sets = task_sets(costs, 21)
    assert sets is not None and len(sets) == 0
    assert partition_exists(sets, 2, 2, 21, 1.0).verdict is Partition.NONE


@pytest.mark.parametrize(("first", "last", "agvs"), [(0, 7, 3), (3, 8, 2), (8, 15, 3)])
def test_partition_bound_is_the_least_relaxation_g2_over_all_scenarios(first, last, agvs):
    """5-7 tasks of the 36-task set: the bound equals the least relaxation G2 of every
    scenario (enumerated), and is proven optimal."""
    from matec.relaxation.enumerate import scenario_table

    instance = tasks_and_agvs("36t-10a", first, last, agvs)
    arcs = ArcCosts.from_instance(instance)
    least = scenario_table(instance)["G2"].min()
    g1 = routing_bound(arcs).value  # the row on the sets' total cost must not cut a scenario
    for total in (0.0, g1):
        found = partition_bound(arcs, 1.0, 0.0, lower=0.0, seconds=20, total=total)
        assert found is not None and found.proven_optimal
        assert found.value == least


def test_the_total_row_in_floored_units_keeps_a_unit_per_arc():
    """Exact units: the G1 bound in units. Floored units (the cheapest step, 32 s, for a long
    horizon): every one of the at most n + m arcs of a scenario may lose a unit, so 8 come off
    ceil(1000 / 32) = 32."""
    arcs = ArcCosts.from_instance(tasks_and_agvs("36t-10a", 0, 6, 2))
    exact = route_costs(arcs, 1.0, 0.0, horizon=400)
    assert exact.unit == 1 and least_units(arcs, exact, 1.0, 0.0, 1000.5) == 1001
    coarse = route_costs(arcs, 1.0, 0.0, horizon=100_000)
    assert coarse.unit == 32 and least_units(arcs, coarse, 1.0, 0.0, 1000.0) == 32 - 8


def test_partition_bound_sees_integrality_the_covering_lp_misses():
    """Tasks K7..K18 of the 36-task set, 4 AGVs: the covering LP of q-routes fits within 239 s
    (its bound 240), while no scenario has every AGV within 241 s; the witness is a scenario
    with relaxation G2 exactly 242 (its routes re-ordered by brute force, valued by the
    relaxation's own code)."""
    instance = tasks_and_agvs("36t-10a", 6, 18, 4)
    arcs = ArcCosts.from_instance(instance)
    covering = configuration_bound(arcs, 1.0, 0.0, lower=0.0, seconds=20)
    found = partition_bound(arcs, 1.0, 0.0, lower=0.0, seconds=20)
    assert covering.proven_optimal and covering.value == 240
    assert found is not None and found.proven_optimal and found.value == 242
    costs = route_costs(arcs, 1.0, 0.0, horizon=400)
    routes = {agv: best_order(costs, agv, tasks) for agv, tasks in found.witness}
    assert sorted(k for r in routes.values() for k in r) == list(range(12))
    ids = [t.id for t in instance.tasks]
    scenario = Scenario(
        tuple(a.id for a in instance.agvs),
        tuple(tuple(ids[k] for k in routes.get(agv, ())) for agv in range(4)),
    )
    assert scenario_bound(instance, scenario).objectives.G2 == 242


@pytest.mark.slow
def test_partition_lifts_the_36_task_10_agv_bound_above_the_covering_lp():
    """About 20-40 s on a busy machine: the covering LP's threshold on the whole 36-task /
    10-AGV set is 226; the partition MIP proves 228 infeasible (G2 >= 229), and its value is
    a bound: at most the relaxation G2 of a balanced scenario OR-Tools finds."""
    from matec.relaxation.routing import solve_relaxation

    instance = load_instance(INSTANCES / "paper-21x47-36t-10a.json")
    arcs = ArcCosts.from_instance(instance)
    costs = route_costs(arcs, 1.0, 0.0, horizon=400)
    sets = task_sets(costs, 228)
    assert sets is not None and len(sets) > 10_000
    assert partition_exists(sets, 36, 10, 228, 300).verdict is Partition.NONE
    balanced = solve_relaxation(instance, weights={"G1": 1.0, "G2": 30.0}, time_limit=2)
    assert balanced.objectives.G2 >= 229
