"""The MDTSP relaxation bounds: hand-checked values, the lower-bound property, the G1/G3 link."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from conftest import straight_route
from matec.instance import Instance
from matec.relaxation.bounds import agv_bound, scenario_bound
from matec.relaxation.enumerate import enumerate_scenarios, scenario_table
from matec.scenario import Scenario
from matec.schedule import Schedule
from matec.travel import TravelGraph
from matec.validator import validate_schedule

# Tiny instance (x right, y down), movement over free cells plus the two leg ends:
#   y0 ......      A1 depot (0,4), A2 depot (5,4), W1 (3,5)
#   y1 .PP.P.      K1 pod (2,1): entered from (2,0) or (3,1)
#   y2 .PP.P.      K2 pod (4,2): entered from (3,2), (5,2) or (4,3)
#   y3 ......      K3 pod (1,2): entered from (0,2) or (1,3)
#   y4 ......
#   y5 ...W..
# Distances read off the grid by hand:
#   A1->K3 3 ((0,3),(0,2),K3)          K3->A1 3         K3<->W1 5 ((1,3),(1,4),(2,4),(3,4),W1)
#   A1->K1 7 ((0,3),(1,3),(2,3),(3,3),(3,2),(3,1),K1)   K1<->W1 5 ((3,1)..(3,4),W1)
#   A2->K1 6 ((4,4),(3,4),(3,3),(3,2),(3,1),K1)         K2<->W1 4 ((4,3),(4,4),(3,4),W1)
#   A2->K2 3 ((5,3),(4,3),K2)          K2->A2 3
#   K1->K2 3 ((3,1),(3,2),K2)          K1->K3 6 ((3,1),(3,2),(3,3),(2,3),(1,3),K3)
# Dwells: lift 3, station 8, release 3; rates 500 J/s loaded, 200 J/s unloaded.


def test_hand_checked_bounds_per_second(tiny):
    """A1:K3|A2:K1,K2 and A1:K1,K3|A2:K2 match the arithmetic done by hand from the grid."""
    # A1:K3 = 3 to pod + 3 lift + 5 + 8 + 5 + 3 release + 3 home = 30 s; unloaded 3+3+3 = 9 s,
    # loaded 5+8+5+3 = 21 s -> 9*200 + 21*500 = 12300 J.
    # A2:K1,K2 = 6+3 + (5+8+5+3) + 3+3 + (4+8+4+3) + 3 = 58 s; unloaded 6+3+3+3+3 = 18 s,
    # loaded 21+19 = 40 s -> 18*200 + 40*500 = 23600 J.
    bound = scenario_bound(tiny, Scenario.from_key(tiny, "A1:K3|A2:K1,K2"))
    assert [a.time for a in bound.agvs] == [30, 58]
    assert [a.energy for a in bound.agvs] == [12300, 23600]
    assert bound.objectives.as_tuple() == (88, 58, 35900, 23600)
    # A1:K1,K3 = 7+3+21 + 6+3+(5+8+5+3) + 3 = 64 s, unloaded 7+3+6+3+3 = 22 s, loaded 42 s
    # -> 4400 + 21000 = 25400 J; A2:K2 = 3+3+19+3 = 28 s, unloaded 9 s -> 1800 + 9500 = 11300 J.
    bound = scenario_bound(tiny, Scenario.from_key(tiny, "A1:K1,K3|A2:K2"))
    assert bound.objectives.as_tuple() == (92, 64, 36700, 25400)


def test_hand_checked_bounds_per_metre_and_no_return(tiny):
    """per_metre charges moves only; without return_to_depot the home leg disappears."""
    metre = tiny.with_parameters(energy_model="per_metre")
    bound = scenario_bound(metre, Scenario.from_key(metre, "A1:K3|A2:K1,K2"))
    # A1: 6 m unloaded (3 out, 3 home), 10 m loaded -> 1200 + 5000; A2: 12 m unloaded
    # (6 + 3 + 3), 18 m loaded (10 + 8) -> 2400 + 9000. Times do not change.
    assert [a.energy for a in bound.agvs] == [6200, 11400]
    assert bound.objectives.as_tuple() == (88, 58, 17600, 11400)
    assert [(a.loaded_metres, a.unloaded_metres) for a in bound.agvs] == [(10, 6), (18, 12)]
    away = tiny.with_parameters(return_to_depot=False)
    bound = scenario_bound(away, Scenario.from_key(away, "A1:K3|A2:K1,K2"))
    # the last 3 unloaded seconds (3 m home) go: 27 s and 55 s
    assert [a.time for a in bound.agvs] == [27, 55]
    assert bound.objectives.G3 == 12300 - 600 + 23600 - 600


def test_idle_agv_costs_nothing(tiny):
    """An AGV without tasks has time and energy 0 in the relaxation."""
    bound = agv_bound(TravelGraph(tiny), "A1", ())
    assert (bound.time, bound.energy) == (0, 0)


def _sequential_schedule(instance: Instance, scenario: Scenario, order: list[int]) -> Schedule:
    """Straight routes run one after the other (in ``order``), each waiting for the previous."""
    routes, delay = {}, 0
    for i in order:
        agv, tasks = scenario.agv_ids[i], scenario.sequences[i]
        route = straight_route(instance, agv, tasks, delay=delay)
        routes[agv] = route
        delay = route.finish + 1
    return Schedule(instance.name, [routes[a] for a in scenario.agv_ids])


def _meets_a_parked_agv(schedule: Schedule) -> bool:
    """Quick pre-check: does any AGV ever share a cell with another (parked ones included)?"""
    horizon = max(r.finish for r in schedule.agvs)
    cells = np.array(
        [[r.positions[min(t, r.finish)] for r in schedule.agvs] for t in range(horizon + 1)]
    )
    codes = cells[:, :, 0] * 10_000 + cells[:, :, 1]
    return any(len(set(row)) < len(row) for row in codes.tolist())


@pytest.mark.parametrize(("name", "sample", "needed"), [("tiny", 12, 20), ("reference", 24, 20)])
def test_valid_straight_schedules_never_beat_the_bound(name, sample, needed, request):
    """For random scenarios, every valid hand-made schedule is >= the bound (per AGV, G1..G4),
    under both energy models, with and without the return to the depot."""
    base = request.getfixturevalue(name)
    rng = np.random.default_rng(20261213)
    scenarios = list(enumerate_scenarios(base, method="direct"))
    checked = 0
    for back in (True, False):
        models = [
            base.with_parameters(energy_model=model, return_to_depot=back)
            for model in ("per_second", "per_metre")
        ]
        for index in rng.choice(len(scenarios), size=min(sample, len(scenarios)), replace=False):
            scenario = scenarios[index]
            # waiting/finished AGVs sit on their depots: some orders make an AGV cross one
            schedule = next(
                (
                    sched
                    for order in itertools.permutations(range(len(scenario.agv_ids)))
                    if not _meets_a_parked_agv(
                        sched := _sequential_schedule(models[0], scenario, list(order))
                    )
                ),
                None,
            )
            if schedule is None:
                continue
            checked += 1
            for instance in models:
                report = validate_schedule(schedule, instance)
                assert report.ok, report.summary()
                bound = scenario_bound(instance, scenario)
                for agv in bound.agvs:
                    assert agv.time <= report.agv_times[agv.agv]
                    assert agv.energy <= report.agv_energies[agv.agv] + 1e-9
                truth, low = report.objectives.as_tuple(), bound.objectives.as_tuple()
                assert all(lo <= hi + 1e-9 for lo, hi in zip(low, truth, strict=True)), scenario.key
    assert checked >= needed, f"only {checked} valid schedules were built: the test lost its teeth"


def test_bound_is_tight_for_an_agv_alone(tiny):
    """A single AGV with a straight route via its nearest station meets its bound exactly."""
    # tiny has one workstation, so straight_route's W1 is the nearest one
    scenario = Scenario.from_key(tiny, "A1:K3|A2:K1,K2")
    route = straight_route(tiny, "A1", ("K3",))
    report = validate_schedule(
        Schedule(tiny.name, [route, straight_route(tiny, "A2", ("K1", "K2"), delay=40)]), tiny
    )
    assert report.ok, report.summary()
    a1 = scenario_bound(tiny, scenario).agvs[0]
    assert (a1.time, a1.energy) == (report.agv_times["A1"], report.agv_energies["A1"])


def _loaded_seconds_by_hand(instance: Instance) -> int:
    """Sum over tasks of the loaded round trip to the nearest station plus station and release."""
    p = instance.parameters
    total = 0
    for task in instance.tasks:
        trips = [
            len(instance.grid.shortest_path(task.pod, w.cell))
            - 1
            + len(instance.grid.shortest_path(w.cell, task.pod))
            - 1
            for w in instance.workstations
        ]
        total += min(trips) + p.station_time + p.release_time
    return total


@pytest.mark.parametrize("name", ["tiny", "reference"])
def test_per_second_energy_is_affine_in_total_time(name, request):
    """Under per_second, relaxation G3 == 200*G1 + 300*const for every scenario (PROBLEM.md)."""
    instance = request.getfixturevalue(name)
    const = _loaded_seconds_by_hand(instance)
    table = scenario_table(instance)
    assert len(table) > 1
    assert (200 * table.G1 + 300 * const == table.G3).all()
    for key in table.key[:25]:
        obj = scenario_bound(instance, Scenario.from_key(instance, key)).objectives
        assert 200 * obj.G1 + 300 * const == obj.G3
    # per_metre breaks the link: energy no longer follows the total time one to one
    metre = scenario_table(instance.with_parameters(energy_model="per_metre"))
    assert (metre.G3 - 200 * metre.G1).nunique() >= 1
    assert not (200 * metre.G1 + 300 * const == metre.G3).all()
