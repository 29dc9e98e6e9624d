"""The task-move search: never worse than its start, every schedule it hands out valid, and it
moves tasks where the re-planning pass alone cannot get below the start's relaxation."""

from __future__ import annotations

import itertools

import pytest

from matec.assign.repair import route_time
from matec.heuristics.planner import plan
from matec.heuristics.reassign import Links, MoveSettings, move_search, rank
from matec.relaxation.bounds import scenario_bound
from matec.relaxation.vectorised import RelaxationCosts
from matec.scenario import Scenario
from matec.schedule import Schedule
from matec.validator import validate_schedule

WORST = "A1:K2|A2:K3,K1"  # the tiny case's scenario of largest relaxation G2 (66; planned 74)


def start(tiny) -> Schedule:
    schedule = plan(tiny, Scenario.from_key(tiny, WORST)).schedule
    assert schedule is not None
    return schedule


@pytest.mark.parametrize("target", ["G1", "G2"])
def test_the_search_beats_the_start_scenario_and_every_schedule_is_valid(tiny, target):
    """From the worst scenario the search ends below that scenario's own collision-free value
    (so it changed the assignment); on G2 at 58, the least relaxation G2 of all 12 scenarios
    (a lower bound, so optimal). Every schedule handed to ``on_improve`` is valid."""
    seen: list[Schedule] = []
    result = move_search(
        tiny,
        start(tiny),
        MoveSettings(objective=target, seconds=2.0, replan_seconds=0.1, moves=20),
        on_improve=seen.append,
    )
    report = validate_schedule(result.schedule, tiny)
    assert report.ok and report.objectives == result.after == result.schedule.objectives
    assert seen and all(validate_schedule(s, tiny).ok for s in seen)
    relaxed = scenario_bound(tiny, Scenario.from_key(tiny, WORST)).objectives
    value = {"G1": result.after.G1, "G2": result.after.G2}[target]
    assert value < {"G1": relaxed.G1, "G2": relaxed.G2}[target]
    assert sorted(t for r in result.schedule.agvs for t in r.tasks) == ["K1", "K2", "K3"]
    if target == "G2":
        assert result.after.G2 == 58
    else:
        assert result.after.G1 <= 96


def test_a_start_that_cannot_improve_comes_back_unchanged(tiny):
    """The search's G2 result, 58, is optimal (the least relaxation G2 of every scenario): a
    second search from it keeps it."""
    first = move_search(tiny, start(tiny), MoveSettings(seconds=1.0, replan_seconds=0.1))
    again = move_search(tiny, first.schedule, MoveSettings(seconds=0.5, replan_seconds=0.1))
    assert again.after.G2 == first.after.G2 == 58 and again.kept == 0
    assert validate_schedule(again.schedule, tiny).ok


def test_links_add_up_like_the_relaxation_and_insert_where_least(tiny):
    costs = RelaxationCosts.from_instance(tiny)
    links = Links(costs)
    tasks = range(len(costs.task_ids))
    for agv, size in itertools.product(range(costs.n_agvs), range(3)):
        for route in itertools.permutations(tasks, size):
            assert links.time(agv, route) == route_time(costs, agv, route)
            for task in set(tasks) - set(route):
                cost, best = links.best_insertion(agv, route, task)
                options = [(*route[:i], task, *route[i:]) for i in range(len(route) + 1)]
                assert (
                    cost
                    == route_time(costs, agv, best)
                    == min(route_time(costs, agv, r) for r in options)
                )


def test_rank_orders_g2_by_the_longest_running_times_first():
    from matec.objectives import Objectives

    a, b = Objectives(100, 50, 0, 0), Objectives(90, 50, 0, 0)
    assert rank([50, 40], b, "G2") < rank([50, 50], a, "G2")
    assert rank([50, 40], b, "G1") < rank([50, 50], a, "G1")


def test_settings_are_checked():
    with pytest.raises(ValueError, match="G1 or G2"):
        MoveSettings(objective="G3")
    with pytest.raises(ValueError):
        MoveSettings(moves=0)


def test_every_candidate_move_serves_every_task_once(reference):
    """On the reference case (5 tasks, 3 AGVs), every move of every kind from every source
    leaves each task on exactly one AGV and no AGV without a task (idle AGVs not allowed)."""
    from matec.heuristics.reassign import MOVE_KINDS, _MoveSearch

    scenario = Scenario.from_key(reference, "A1:K1,K2|A2:K3|A3:K4,K5")
    schedule = plan(reference, scenario).schedule
    assert schedule is not None
    for target in ("G1", "G2"):
        search = _MoveSearch(reference, schedule, MoveSettings(objective=target))
        routes = {a: search.route_of(a) for a in range(3)}
        seen = 0
        for kind, src in itertools.product(MOVE_KINDS, range(3)):
            for _, changes in search.candidates(kind, src):
                seen += 1
                after = {**routes, **changes}
                assert sorted(k for r in after.values() for k in r) == list(range(5))
                assert all(after.values()) and changes != {a: routes[a] for a in changes}
        assert seen > 0
