"""Arcs a front's zone cannot use (per-AGV route caps): the route minima, the caps, the front."""

from __future__ import annotations

import numpy as np
import pytest

from matec.milp import cbs_zones, zone_pruning
from matec.milp.network import FINISH, AGVNetwork, build_network, route_minima
from matec.milp.solve import solve_scenario_front
from matec.milp.zone_pruning import excluded_columns, route_caps
from matec.scenario import Scenario
from matec.validator import validate_schedule
from milp_support import square

pytestmark = pytest.mark.solver


def all_routes(net: AGVNetwork) -> list[list[int]]:
    """Every source-to-finish route of ``net`` as its arc indices (depth-first)."""
    routes: list[list[int]] = []

    def walk(node: int, path: list[int]) -> None:
        for j in net.out_arcs[node]:
            arc = net.arcs[j]
            if arc.kind == FINISH:
                routes.append([*path, j])
            else:
                walk(arc.head, [*path, j])

    walk(net.source, [])
    return routes


def brute_minima(net: AGVNetwork) -> tuple[np.ndarray, np.ndarray]:
    """Per arc the least energy and finish time over the enumerated routes through it."""
    energy = np.full(len(net.arcs), np.inf)
    finish = np.full(len(net.arcs), np.inf)
    for route in all_routes(net):
        e = sum(net.arcs[j].energy for j in route)
        t = float(net.arcs[route[-1]].t)
        for j in route:
            energy[j] = min(energy[j], e)
            finish[j] = min(finish[j], t)
    return energy, finish


def test_route_minima_equal_the_enumerated_routes():
    """Least energy and finish time through every arc, against all routes enumerated (a slack of
    2 s gives thousands of routes with waits and detours, so the minima differ from arc to arc)."""
    instance = square()
    net = build_network(instance, "A1", ("K1",), 15)
    energy, finish = route_minima(net)
    expected_energy, expected_finish = brute_minima(net)
    assert len(all_routes(net)) > 10
    assert np.array_equal(energy, expected_energy)
    assert np.array_equal(finish, expected_finish)
    assert len(set(energy[np.isfinite(energy)])) > 2


def test_route_caps_split_sums_by_the_others_least_values():
    """G4/G2 cap each AGV at the bound; G3/G1 at the bound less the others' least values."""
    minima = {
        "A1": (np.array([0, 1]), np.array([100.0, 140.0]), np.array([10.0, 12.0])),
        "A2": (np.array([2, 3]), np.array([300.0, 320.0]), np.array([20.0, 25.0])),
    }
    energy, finish = route_caps(minima, {"G3": 450.0, "G4": 320.0})
    assert energy == {"A1": 150.0, "A2": 320.0}
    assert finish == {"A1": float("inf"), "A2": float("inf")}
    energy, finish = route_caps(minima, {"G1": 31.0, "G2": 21.0})
    assert finish == {"A1": 11.0, "A2": 21.0}
    assert set(excluded_columns(minima, {"G3": 450.0, "G4": 320.0})) == set()
    assert set(excluded_columns(minima, {"G3": 430.0})) == {1}
    assert set(excluded_columns(minima, {"G1": 31.0, "G2": 21.0})) == {1, 3}


def test_route_caps_take_the_others_bound_where_it_is_larger():
    """A bound on the other AGVs' part as a whole (A2 alone needs 22 s and 315 J, its routes'
    least values 20 s and 300 J) tightens A1's caps; a smaller one changes nothing."""
    minima = {
        "A1": (np.array([0, 1]), np.array([100.0, 140.0]), np.array([10.0, 12.0])),
        "A2": (np.array([2, 3]), np.array([300.0, 320.0]), np.array([20.0, 25.0])),
    }
    energy, finish = route_caps(minima, {"G1": 33.0, "G3": 450.0}, {"A1": (22.0, 315.0)})
    assert energy["A1"] == 135.0 and finish["A1"] == 11.0
    assert energy["A2"] == 350.0 and finish["A2"] == 23.0  # no bound of A1's part: its least
    assert route_caps(minima, {"G1": 33.0, "G3": 450.0}, {"A1": (5.0, 50.0)}) == route_caps(
        minima, {"G1": 33.0, "G3": 450.0}
    )
    assert set(excluded_columns(minima, {"G3": 450.0}, {"A1": (22.0, 315.0)})) == {1}
    assert set(excluded_columns(minima, {"G3": 450.0})) == set()
    assert set(excluded_columns(minima, {"G1": 32.0}, {"A1": (22.0, 315.0)})) == {1, 3}
    assert set(excluded_columns(minima, {"G1": 32.0})) == {3}


def test_excluded_arcs_are_those_on_no_route_within_the_cap():
    """For a range of caps the excluded columns of one AGV are exactly the arcs that no
    enumerated route of energy at most the cap uses."""
    instance = square()
    net = build_network(instance, "A1", ("K1",), 15)
    routes = [(sum(net.arcs[j].energy for j in r), r) for r in all_routes(net)]
    energy, finish = route_minima(net)
    minima = {"A1": (np.arange(len(net.arcs)), energy, finish)}
    caps = sorted({e for e, _ in routes})
    assert len(caps) > 3
    for cap in caps:
        used = {j for e, r in routes if e <= cap for j in r}
        expected = set(range(len(net.arcs))) - used
        assert set(excluded_columns(minima, {"G4": cap})) == expected


def test_front_with_pruned_zones_equals_the_front_without(monkeypatch):
    """The square's four-objective front: same proven points with and without the pruning,
    every schedule valid, and the pruning did fix arcs in some zone."""
    instance = square()
    scenario = Scenario.from_key(instance, "A1:K1|A2:K2")
    monkeypatch.setattr(cbs_zones, "CBS_ZONES", False)  # every zone by a (pruned) MILP solve
    pruned = solve_scenario_front(instance, scenario)
    monkeypatch.setattr(zone_pruning, "PRUNE_ZONES", False)
    plain = solve_scenario_front(instance, scenario)
    assert [r.objectives for r in pruned] == [r.objectives for r in plain]
    assert len(pruned) >= 2 and all(r.status == "optimal" for r in pruned + plain)
    for r in pruned:
        report = validate_schedule(r.schedule, instance)
        assert report.ok, report.summary()
        assert report.objectives == r.objectives
    assert any("arcs outside its route caps" in line for line in pruned[0].proof["search"])
    assert not any("arcs outside its route caps" in line for line in plain[0].proof["search"])
