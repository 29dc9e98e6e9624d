"""A front's zones answered by conflict-based search with per-AGV caps (matec.milp.cbs_zones)."""

from __future__ import annotations

import pytest

from matec.instance import load_instance
from matec.milp import cbs_zones
from matec.milp import horizon as hz
from matec.milp.deadlines import DeadlineSearch
from matec.milp.formulation import SolverSettings
from matec.milp.levels import least_excess_energy
from matec.milp.solve import solve_scenario_front
from matec.scenario import Scenario
from matec.validator import validate_schedule
from milp_support import square

pytestmark = pytest.mark.solver

TINY = "instances/tiny-6x6-3t-2a.json"


def _search(instance, scenario: Scenario) -> DeadlineSearch:  # noqa: ANN001
    settings = SolverSettings()
    bounds = hz.HorizonBounds.of(instance, scenario, settings.relaxation)
    return DeadlineSearch(instance, scenario, "staged", settings, bounds)


def _proven(instance, results) -> set[tuple]:  # noqa: ANN001
    """The points of a proven front, each schedule validated with the validator's objectives."""
    assert all(r.status == "optimal" for r in results), results[0].certificate
    for r in results:
        report = validate_schedule(r.schedule, instance)
        assert report.ok and report.objectives == r.objectives
    return {r.objectives.as_tuple() for r in results}


@pytest.mark.parametrize(
    ("path", "key"),
    [(None, "A1:K1|A2:K2"), (TINY, "A1:K3,K2|A2:K1"), (TINY, "A1:K2|A2:K3,K1")],
)
def test_the_front_with_zones_by_search_is_the_milp_front(monkeypatch, path, key):
    """Zones answered by the capped conflict-based search give the same proven front as every
    zone solved by the MILP, and the search answered some zone (its log says so)."""
    instance = square() if path is None else load_instance(path)
    scenario = Scenario.from_key(instance, key)
    with_search = solve_scenario_front(instance, scenario)
    assert any("by conflict-based search" in line for line in with_search[0].proof["search"])
    monkeypatch.setattr(cbs_zones, "CBS_ZONES", False)
    milp = solve_scenario_front(instance, scenario)
    assert not any("conflict-based search" in line for line in milp[0].proof["search"])
    assert _proven(instance, with_search) == _proven(instance, milp)


def test_zone_answers_are_the_lexicographic_minima_of_the_zones():
    """On the square: the unbounded zone's record is the lexicographic optimum; a G2 zone
    below every front point's G2 is empty; a G4 zone holds a point within its bound whose G1
    is the least of the front's points inside it; a G3 zone below the least G3 is empty by the
    G1 cap (G3 >= E_UL G1 + the least excess energy, which every point meets)."""
    from matec.milp.solve import solve_scenario

    instance = square()
    scenario = Scenario.from_key(instance, "A1:K1|A2:K2")
    front = [r.objectives for r in solve_scenario_front(instance, scenario)]
    search = _search(instance, scenario)
    inf = float("inf")
    first = cbs_zones.zone_by_cbs(search, (inf, inf, inf), {})
    assert first is not None and first.proven
    assert first.point == solve_scenario(instance, scenario).objectives
    least_g2 = min(p.G2 for p in front)
    empty = cbs_zones.zone_by_cbs(search, (least_g2, inf, inf), {"G2": least_g2 - 1})
    assert empty is not None and empty.point is None and empty.proven
    worst_g4 = max(p.G4 for p in front)
    bound = worst_g4 - 100
    inside = [p for p in front if bound >= p.G4]
    g4 = cbs_zones.zone_by_cbs(search, (inf, inf, worst_g4), {"G4": bound})
    assert g4 is not None and g4.point is not None and bound >= g4.point.G4
    assert g4.point in front and min(p.G1 for p in inside) == g4.point.G1
    excess = least_excess_energy(search)
    assert excess is not None and excess > 0
    p = instance.parameters
    assert all(p.energy_unloaded * q.G1 + excess <= q.G3 for q in front)
    least_g3 = min(q.G3 for q in front)
    g3 = cbs_zones.zone_by_cbs(search, (inf, least_g3, inf), {"G3": least_g3 - 100})
    assert g3 is not None and g3.point is None
    assert cbs_zones.g1_cap(search, least_g3 - 100) < min(q.G1 for q in front)


def test_per_metre_energy_leaves_a_g4_zone_to_the_milp():
    """Without a finish cap (per_metre energy: waiting is free) a G4 zone is not searched."""
    from dataclasses import replace

    instance = square()
    instance = replace(instance, parameters=replace(instance.parameters, energy_model="per_metre"))
    scenario = Scenario.from_key(instance, "A1:K1|A2:K2")
    assert cbs_zones.zone_by_cbs(_search(instance, scenario), (1.0,), {"G4": 5000.0}) is None


@pytest.mark.parametrize("in_child", [True, False])
@pytest.mark.parametrize("race", [False, True])
def test_zones_answered_beside_their_milp_give_the_milp_front(monkeypatch, race, in_child):
    """With the zones' searches before any model cut to nothing (every zone reaches the MILP),
    the capped search beside each zone's solve (a spare core) gives the same proven front as the
    MILP alone. ``race``: the real race (whoever finishes first); else a search beside the
    solve that ignores the solve's end, so that it answers every zone it can and the solve is
    cancelled: the log says so. ``in_child``: the solve in a forked child process, ended at
    once (:mod:`matec.milp.child_solve`); else in HiGHS's thread, cancelled."""
    from matec import machine
    from matec.milp import child_solve
    from matec.milp import solve as solve_module

    monkeypatch.setattr(child_solve, "SOLVE_IN_CHILD", in_child)
    from matec.search.cbs import Budget

    instance = load_instance(TINY)
    scenario = Scenario.from_key(instance, "A1:K3,K2|A2:K1")
    monkeypatch.setattr(cbs_zones, "CBS_ZONES", False)
    milp = _proven(instance, solve_scenario_front(instance, scenario))
    monkeypatch.setattr(cbs_zones, "CBS_ZONES", True)
    monkeypatch.setattr(cbs_zones, "CBS_ZONE_NODES", 0)
    monkeypatch.setattr(machine, "cores", lambda: 2)
    monkeypatch.setattr(machine, "_solves", 1)
    calls: list[Budget] = []
    real = cbs_zones.zone_by_cbs

    def spy(search, zone, limits, budget=None):  # noqa: ANN001, ANN202
        if budget is not None:
            calls.append(budget)
            if not race:
                budget = Budget(budget.nodes)
        return real(search, zone, limits, budget)

    monkeypatch.setattr(solve_module, "zone_by_cbs", spy)
    results = solve_scenario_front(instance, scenario)
    assert _proven(instance, results) == milp
    assert calls and all(b.stop is not None for b in calls)  # beside a solve, no time budget
    answered = sum(
        "answered by the search beside its solve" in line for line in results[0].proof["search"]
    )
    assert race or answered > 0
