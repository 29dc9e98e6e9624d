"""The re-planning pass (matec.heuristics.replan): every schedule it returns is judged by the
validator with its objectives recomputed, it is never worse than its input on its target, and it
removes waits that are provably removable."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from conftest import INSTANCES
from matec.heuristics.planner import plan
from matec.heuristics.promotion import plan_promoted
from matec.heuristics.replan import (
    ReplanResult,
    ReplanSettings,
    Route,
    lift_late,
    objective_key,
    replan,
)
from matec.instance import Instance, load_instance
from matec.relaxation.bounds import scenario_bound
from matec.scenario import Scenario
from matec.schedule import Event, Schedule, agv_energy, compute_objectives
from matec.validator import validate_schedule


def checked(instance: Instance, result: ReplanResult, start: Schedule, target: str) -> None:
    """The result is valid, carries its recomputed objectives, keeps every AGV's tasks and is
    not worse than ``start`` on (target, other)."""
    report = validate_schedule(result.schedule, instance)
    assert report.ok, report.summary()
    assert report.objectives == compute_objectives(result.schedule, instance) == result.after
    assert result.schedule.objectives == result.after
    assert [r.tasks for r in result.schedule.agvs] == [r.tasks for r in start.agvs]
    before = validate_schedule(start, instance)
    assert before.ok and before.objectives.as_tuple()[:2] == result.before.as_tuple()[:2]
    assert objective_key(result.after, target) <= objective_key(result.before, target)
    assert result.improved == (result.accepted > 0)


def delayed(schedule: Schedule, agv: str, seconds: int) -> Schedule:
    """``schedule`` with ``agv`` waiting ``seconds`` on its depot before it starts."""
    route = schedule.route(agv)
    late = replace(
        route,
        positions=[route.positions[0]] * seconds + route.positions,
        events=[replace(e, t=e.t + seconds) for e in route.events],
    )
    agvs = [late if r.id == agv else r for r in schedule.agvs]
    return replace(schedule, agvs=agvs, objectives=None)


def test_a_removable_wait_at_the_depot_is_removed(tiny) -> None:
    """A1 of ``A1:K1,K2|A2:K3`` held 7 s on its depot is valid (checked), and the undelayed
    plan proves those seconds removable: the pass re-plans A1 and gets G1 back to at most the
    plan's 106 s, with A1 leaving its depot at once."""
    scenario = Scenario.from_key(tiny, "A1:K1,K2|A2:K3")
    planned = plan(tiny, scenario).schedule
    assert planned is not None
    start = delayed(planned, "A1", 7)
    assert validate_schedule(start, tiny).ok
    result = replan(tiny, start, ReplanSettings(objective="G1", rounds=10))
    checked(tiny, result, start, "G1")
    assert result.before.G1 == 113
    assert result.after.G1 <= 106
    a1 = result.schedule.route("A1")
    assert a1.positions[1] != a1.positions[0]


def test_the_critical_agv_first_reaches_its_collision_free_time(tiny) -> None:
    """In the plain plan of ``A1:K1,K2|A2:K3`` A1 waits for the workstation (70 s against its
    collision-free 62 s); re-planned ahead of A2 on target G2 it finishes at 62 s, the
    scenario's G2 bound (so the optimum), and A2 waits instead."""
    scenario = Scenario.from_key(tiny, "A1:K1,K2|A2:K3")
    planned = plan(tiny, scenario).schedule
    assert planned is not None
    result = replan(tiny, planned, ReplanSettings(objective="G2", rounds=20))
    checked(tiny, result, planned, "G2")
    assert result.before.G2 == 70
    assert result.after.G2 == 62 == scenario_bound(tiny, scenario).objectives.G2
    assert result.schedule.route("A2").finish > planned.route("A2").finish
    assert result.schedule.meta["replanned"] == result.accepted >= 1


def test_no_gain_returns_the_input_unchanged(tiny) -> None:
    """Target G1 on the same plan: no re-plan beats 106 s in total, so the input comes back as
    it is (same routes, objectives recomputed)."""
    scenario = Scenario.from_key(tiny, "A1:K1,K2|A2:K3")
    planned = plan(tiny, scenario).schedule
    assert planned is not None
    result = replan(tiny, planned, ReplanSettings(objective="G1", rounds=30))
    checked(tiny, result, planned, "G1")
    assert not result.improved
    assert result.schedule.agvs == planned.agvs


def test_lift_late_keeps_the_cells_and_saves_loaded_seconds(tiny) -> None:
    """An AGV that lifts on arrival and then waits 4 s on its pod: the lift moves 4 s later,
    the cells stay, and 4 loaded seconds become unloaded (300 J less each)."""
    scenario = Scenario.from_key(tiny, "A1:K1,K2|A2:K3")
    planned = plan(tiny, scenario).schedule
    assert planned is not None
    route = planned.route("A2")
    lift = next(e for e in route.events if e.kind == "lift")
    hold = lift.t + tiny.parameters.lift_time
    cells = route.positions[: hold + 1] + [route.positions[hold]] * 4 + route.positions[hold + 1 :]
    events = [e if e.kind == "lift" else replace(e, t=e.t + 4) for e in route.events]
    waiting = replace(route, positions=cells, events=events)
    index = {c: i for i, c in enumerate(sorted(set(cells)))}
    moved = lift_late(Route(tuple(index[c] for c in cells), tuple(events)), 3)
    assert moved.cells == tuple(index[c] for c in cells)
    assert moved.events[0] == Event(lift.t + 4, "lift", lift.task)
    later = replace(waiting, events=list(moved.events))
    assert agv_energy(waiting, tiny) - agv_energy(later, tiny) == 4 * 300


def test_settings_are_checked() -> None:
    """A target other than G1/G2 and non-positive groups or orders are refused."""
    for bad in ({"objective": "G3"}, {"group": 0}, {"orders": 0}, {"seconds": -1.0}):
        with pytest.raises(ValueError):
            ReplanSettings(**bad)


def random_scenario(instance: Instance, rng: np.random.Generator) -> Scenario:
    """Every task to a random AGV (each AGV at least one), in random order."""
    n = len(instance.agvs)
    tasks = [k.id for k in instance.tasks]
    order = [tasks[i] for i in rng.permutation(len(tasks))]
    owner = list(range(n)) + [int(x) for x in rng.integers(0, n, len(tasks) - n)]
    lists: list[list[str]] = [[] for _ in range(n)]
    for task, agv in zip(order, owner, strict=True):
        lists[agv].append(task)
    return Scenario.from_lists(instance, lists)


@pytest.mark.parametrize(("name", "target"), [("36t-10a", "G1"), ("36t-8a", "G2")])
def test_random_scenarios_on_the_21x47_sets(name: str, target: str) -> None:
    """Two random scenarios, plain plans, a budget of 12 re-plans: valid, never worse."""
    instance = load_instance(INSTANCES / f"paper-21x47-{name}.json")
    rng = np.random.default_rng(5)
    for _ in range(2):
        start = plan(instance, random_scenario(instance, rng)).schedule
        assert start is not None
        result = replan(instance, start, ReplanSettings(objective=target, rounds=12))
        checked(instance, result, start, target)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["72t-10a", "100t-10a"])
def test_promoted_plans_on_the_largest_sets_get_shorter(name: str) -> None:
    """Random scenarios' promoted plans, 8 s per pass on target G2 and then G1: valid, never
    worse, and some pass strictly better on its target (random scenarios wait a lot in all)."""
    instance = load_instance(INSTANCES / f"paper-21x47-{name}.json")
    rng = np.random.default_rng(11)
    better = 0
    for _ in range(3):
        start = plan_promoted(instance, random_scenario(instance, rng)).schedule
        assert start is not None
        result = replan(instance, start, ReplanSettings(objective="G2", seconds=8.0))
        checked(instance, result, start, "G2")
        better += result.after.G2 < result.before.G2
        again = replan(instance, result.schedule, ReplanSettings(objective="G1", seconds=8.0))
        checked(instance, again, result.schedule, "G1")
        better += again.after.G1 < again.before.G1
    assert better >= 1
