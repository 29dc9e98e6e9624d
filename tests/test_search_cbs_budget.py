"""Conflict-based search under a total-energy budget (:mod:`matec.search.cbs_budget`) and the
front's ``G3 <= u`` zones it answers (:mod:`matec.milp.cbs_zones`), against the MILP front.

The lexicographic ``(G1, G3)`` optimum under ``G3 <= u`` is the least ``(G1, G3)`` of the
front's points with ``G3 <= u`` (the zone is a down-set: its minimiser is non-dominated), so a
front proven by the MILP alone gives every budget's answer.
"""

from __future__ import annotations

import pytest

from matec.instance import load_instance
from matec.milp import cbs_zones
from matec.milp import horizon as hz
from matec.milp.deadlines import DeadlineSearch
from matec.milp.formulation import SolverSettings
from matec.milp.solve import solve_scenario_front
from matec.milp.zones import granularity
from matec.scenario import Scenario
from matec.search.cbs import CBSStatus, cbs_scenario
from matec.search.cbs_budget import cbs_budget
from matec.search.generate import Profile, generate_case
from matec.search.joint import search_scenario
from matec.validator import validate_schedule
from milp_support import square

pytestmark = pytest.mark.solver

TINY = "instances/tiny-6x6-3t-2a.json"
CASES = [
    (None, "A1:K1|A2:K2"),
    (TINY, "A1:K3,K2|A2:K1"),
    (TINY, "A1:K2|A2:K3,K1"),
    (98, ""),
    (121, ""),
]
#: generated hard cases (per_second energy) whose least-G3 schedule is not the least-G1 one
TRADING = (98, 121, 204, 250)


def _case(path: str | int | None, key: str):  # noqa: ANN202
    """Instance and scenario: the square, a file's scenario, or a generated hard case."""
    if isinstance(path, int):
        case = generate_case(path, profile=Profile.HARD)
        return case.instance, case.scenario
    instance = square() if path is None else load_instance(path)
    return instance, Scenario.from_key(instance, key)


def _search(instance, scenario: Scenario) -> DeadlineSearch:  # noqa: ANN001
    settings = SolverSettings()
    bounds = hz.HorizonBounds.of(instance, scenario, settings.relaxation)
    return DeadlineSearch(instance, scenario, "staged", settings, bounds)


def _milp_front(instance, scenario, monkeypatch) -> list:  # noqa: ANN001
    """The scenario's front with every zone solved by the MILP (proven)."""
    monkeypatch.setattr(cbs_zones, "CBS_ZONES", False)
    results = solve_scenario_front(instance, scenario)
    monkeypatch.setattr(cbs_zones, "CBS_ZONES", True)
    assert all(r.status == "optimal" for r in results)
    return [r.objectives for r in results]


def _budget_optimum(search: DeadlineSearch, u: float):  # noqa: ANN202
    """``cbs_budget``'s result under ``G3 <= u`` with the caps ``budget_caps`` proves."""
    each = cbs_zones.budget_caps(search, cbs_zones.Caps(None, None, total_energy_by=u))
    if each == cbs_zones.EMPTY:
        return None
    assert isinstance(each, tuple)
    return cbs_budget(search.instance, search.scenario, u, *each)


@pytest.mark.parametrize(("path", "key"), CASES)
def test_budget_optima_are_the_fronts_least_points_within_the_budget(monkeypatch, path, key):
    """For every budget at and just below each front point's G3: the search's (G1, G3) optimum
    is the least (G1, G3) of the MILP front's points within the budget, or it proves that none
    exists; every schedule passes the validator. Some budget lies below the unbudgeted
    (G1, G3) optimum's G3 with a point within it (what the search is for)."""
    instance, scenario = _case(path, key)
    front = _milp_front(instance, scenario, monkeypatch)
    search = _search(instance, scenario)
    step = granularity(instance)["G3"]
    free = cbs_scenario(instance, scenario, with_g3=True)
    assert free.status == CBSStatus.OPTIMAL and free.objectives is not None
    budgets = sorted({q.G3 for q in front} | {q.G3 - step for q in front})
    below_free = 0
    for u in budgets:
        within = [(q.G1, q.G3) for q in front if u + 1e-6 >= q.G3]
        found = _budget_optimum(search, u)
        if not within:
            assert found is None or found.status == CBSStatus.INFEASIBLE, u
            continue
        assert found is not None and found.status == CBSStatus.OPTIMAL, (u, found)
        report = validate_schedule(found.schedule, instance)
        assert report.ok and report.objectives == found.objectives
        assert min(within) == (found.objectives.G1, found.objectives.G3), u
        below_free += u < free.objectives.G3
    assert below_free > 0 or not isinstance(path, int)


@pytest.mark.parametrize(("path", "key"), CASES)
def test_g3_zones_by_the_budget_search_give_the_milp_front(monkeypatch, path, key):
    """With the budget search (first, the default, or after the caps' search) the front is the
    all-MILP front, and on some case it answered a ``G3`` zone (first) or one above the caps'
    optimum (after; the logs say so); without it (``CBS_BUDGET_ZONES`` off) the same front."""
    instance, scenario = _case(path, key)
    milp = {q.as_tuple() for q in _milp_front(instance, scenario, monkeypatch)}
    for first in (True, False):
        monkeypatch.setattr(cbs_zones, "CBS_BUDGET_FIRST", first)
        results = solve_scenario_front(instance, scenario)
        assert all(r.status == "optimal" for r in results)
        for r in results:
            report = validate_schedule(r.schedule, instance)
            assert report.ok and report.objectives == r.objectives
        assert {r.objectives.as_tuple() for r in results} == milp
        log = results[0].proof["search"]
        if isinstance(path, int) and first:  # a G3 zone answered by the budget's search
            assert any("'G3'" in line and "by conflict-based search" in line for line in log)
            assert not any("above its G3 bound" in line for line in log)  # no caps' search
        elif isinstance(path, int):  # a G3 zone above the caps' optimum, answered by it
            i = next(i for i, line in enumerate(log) if "above its G3 bound" in line)
            assert "by conflict-based search" in log[i + 1] or "energy budget" in log[i + 1]
    monkeypatch.setattr(cbs_zones, "CBS_BUDGET_ZONES", False)
    without = solve_scenario_front(instance, scenario)
    assert {r.objectives.as_tuple() for r in without} == milp


@pytest.mark.parametrize("seed", TRADING)
def test_budget_at_the_least_g3_is_the_exhaustive_search(seed):
    """At the budget of the least G3 (the joint-state search's G3-first optimum, below the
    lexicographic optimum's G3) the search finds that optimum's (G1, G3); one energy step
    below it proves that nothing meets the budget; at the lexicographic optimum's G3 it finds
    that (G1, G3)."""
    case = generate_case(seed, profile=Profile.HARD)
    instance, scenario = case.instance, case.scenario
    lex = search_scenario(instance, scenario, objective="lex").objectives
    least = search_scenario(instance, scenario, objective="G3").objectives
    assert lex is not None and least is not None and least.G3 < lex.G3
    search = _search(instance, scenario)
    step = granularity(instance)["G3"]
    for u, expected in ((least.G3, least), (lex.G3, lex), (least.G3 - step, None)):
        found = _budget_optimum(search, u)
        if expected is None:
            assert found is None or found.status == CBSStatus.INFEASIBLE
            continue
        assert found is not None and found.status == CBSStatus.OPTIMAL, found
        report = validate_schedule(found.schedule, instance)
        assert report.ok and report.objectives == found.objectives
        assert (found.objectives.G1, found.objectives.G3) == (expected.G1, expected.G3)
