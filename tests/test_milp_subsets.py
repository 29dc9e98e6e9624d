"""Bounds from the scenario without one AGV: the argument, its numbers, and a front it proves."""

from __future__ import annotations

import numpy as np
import pytest

from matec.milp import solve as solve_module
from matec.milp import subsets
from matec.milp.deadlines import DeadlineSearch, quick_start
from matec.milp.formulation import SolverSettings
from matec.milp.horizon import HorizonBounds, containment_deadlines, late_rows, unit_weights
from matec.milp.solve import solve_scenario, solve_scenario_front
from matec.milp.subsets import add_others_bounds, others_bound, search_others, without_agv
from matec.milp.zones import ZoneRecord
from matec.objectives import Objectives
from matec.scenario import Scenario
from matec.schedule import Schedule
from matec.validator import validate_schedule

pytestmark = pytest.mark.solver

KEY = "A1:K3|A2:K1,K4|A3:K5,K2"
NAMES = ("G1", "G2", "G3", "G4")


def test_dropping_an_agv_leaves_a_valid_schedule_of_the_others(reference):
    """The argument behind the bounds: a valid schedule of the scenario without A1's route is a
    valid schedule of the instance without A1 and its task, with the others' objectives."""
    scenario = Scenario.from_key(reference, KEY)
    search = DeadlineSearch(
        reference, scenario, "staged", SolverSettings(), HorizonBounds.of(reference, scenario)
    )
    assert quick_start(search) is None and search.start is not None
    for agv in ("A1", "A2", "A3"):
        smaller, rest = without_agv(reference, scenario, agv)
        assert [a.id for a in smaller.agvs] == [a for a in ("A1", "A2", "A3") if a != agv]
        assert {k.id for k in smaller.tasks} == {k for _, ks in rest.items() for k in ks}
        kept = Schedule(smaller.name, [r for r in search.start.agvs if r.id != agv], None, {})
        report = validate_schedule(kept, smaller)
        assert report.ok, report.summary()
        full = validate_schedule(search.start, reference).objectives
        assert full.G1 - search.start.route(agv).finish == report.objectives.G1


def test_others_bound_is_the_smaller_optimum_and_raises_the_late_rows(reference):
    """Without A1, A2 and A3 alone need G4 >= 31600 J (their exact optimum; the relaxation
    says 31400): every late-A1 row now has G4 >= 31600, which closes the zone G4 <= 31500."""
    scenario = Scenario.from_key(reference, KEY)
    settings = SolverSettings()
    bound = others_bound(reference, scenario, "A1", ("G4",), settings)
    smaller, rest = without_agv(reference, scenario, "A1")
    relaxed = HorizonBounds.of(smaller, rest).objectives
    assert bound[3] == 31600 > relaxed.G4 == 31400
    assert list(bound[:3]) == [relaxed.G1, relaxed.G2, relaxed.G3]  # not asked: relaxation
    hb = HorizonBounds.of(reference, scenario)
    search = DeadlineSearch(reference, scenario, "staged", settings, hb)
    # a zone G4 <= 31500 found empty in a model where A1 finishes by 59
    empty = ZoneRecord((float("inf"), float("inf"), 31600.0), {"G4": 31500.0})
    deadlines = {"A1": 59, "A2": 83, "A3": 87}
    assert add_others_bounds(search, ["A1"], deadlines, [empty], [], NAMES)
    assert not add_others_bounds(search, ["A1"], deadlines, [empty], [], NAMES)  # once
    assert search.log[-1].startswith("bounds of the others without A1")
    assert np.array_equal(search.hb.others["A1"], bound)  # only G4 was asked for
    for delta in (10, 40, 80):
        before, after = late_rows(hb, "A1", delta), late_rows(search.hb, "A1", delta)
        assert (after >= before).all()
        assert after[:, 3].min() >= 31600
        if delta < 60:  # A1's own energy stays below 31400 J for about 60 s of lateness
            assert before[:, 3].min() < 31600
        assert (after[:, 0] >= hb.times["A1"] + delta + bound[0]).all()
    assert np.array_equal(late_rows(search.hb, "A2", 10), late_rows(hb, "A2", 10))


#: a scenario whose AGVs A2 and A3 delay each other (without A1: G1 = 140 s, relaxation 130 s)
SEARCHED = "A1:K5,K2|A2:K4|A3:K3,K1"


def test_the_others_g1_by_search_is_their_optimum_and_shortens_the_deadlines(reference):
    """Before any model, conflict-based search gives every AGV its others' G1 optimum (the
    smaller scenario's own MILP optimum) and a G3 bound at most the others' G3 optimum; A1's
    containment deadline at G1 <= 233 (the start's value) shrinks by 4 s, no other grows."""
    scenario = Scenario.from_key(reference, SEARCHED)
    settings = SolverSettings()
    hb = HorizonBounds.of(reference, scenario)
    search = DeadlineSearch(reference, scenario, "staged", settings, hb)
    search_others(search)
    assert set(search.others_g1) == {"A1", "A2", "A3"}
    assert search.log[-1].startswith("the others' G1 by conflict-based search")
    for agv, (g1, proven) in search.others_g1.items():
        smaller, rest = without_agv(reference, scenario, agv)
        exact = solve_scenario(smaller, rest, objective="G1", settings=settings)
        assert proven and exact.status == "optimal" and g1 == exact.objectives.G1
        assert search.hb.others[agv][0] == g1
        least_g3 = solve_scenario(smaller, rest, objective="G3", settings=settings)
        assert least_g3.status == "optimal"
        assert search.hb.others[agv][2] <= least_g3.objectives.G3 + 1e-6
    smaller, rest = without_agv(reference, scenario, "A1")
    relaxed = HorizonBounds.of(smaller, rest).objectives
    assert search.others_g1["A1"][0] == 140 > relaxed.G1
    assert search.hb.others["A1"][2] > relaxed.G3  # ten seconds more cost energy too
    weights = unit_weights("G1")
    before = containment_deadlines(hb, weights, 233)
    after = containment_deadlines(search.hb, weights, 233)
    assert after["A1"] == before["A1"] - 4
    assert all(after[a] <= before[a] for a in before)


def test_a_stopped_search_of_the_others_gives_a_bound_and_no_optimum(reference, monkeypatch):
    """With one node per search the others' G1 is only the search's proven bound (at most the
    optimum, marked unproven: :func:`add_others_bounds` passes only a proven one on); the
    others' bound solves G1 itself unless given an optimum, which it takes as given."""
    monkeypatch.setattr(subsets, "OTHERS_SEARCH_NODES", 1)
    scenario = Scenario.from_key(reference, SEARCHED)
    settings = SolverSettings()
    search = DeadlineSearch(
        reference, scenario, "staged", settings, HorizonBounds.of(reference, scenario)
    )
    search_others(search)
    g1, proven = search.others_g1["A1"]
    assert not proven and g1 <= 140
    solved = others_bound(reference, scenario, "A1", ("G1",), settings)
    assert solved[0] == 140
    # proven: the G1 optimum is taken as given (a wrong one shows up as given)
    assert others_bound(reference, scenario, "A1", ("G1",), settings, g1_optimum=150)[0] == 150


def test_the_front_of_a_scenario_is_proven_with_the_others_bounds(reference, monkeypatch):
    """`A1:K3|A2:K1,K4|A3:K5,K2`: one non-dominated point, proven at the first deadlines once
    the others' bounds without A1 close the zones a late A1 could otherwise reach; without them
    the widened model exceeds max_slack and the front stays unproven. Every zone by the MILP:
    the conflict-based search answers each of this front's zones without any model."""
    from matec.milp import cbs_zones

    monkeypatch.setattr(cbs_zones, "CBS_ZONES", False)
    scenario = Scenario.from_key(reference, KEY)
    results = solve_scenario_front(reference, scenario)
    assert [r.status for r in results] == ["optimal"]
    assert results[0].objectives.as_dict() == {"G1": 217, "G2": 82, "G3": 82700, "G4": 31600}
    assert validate_schedule(results[0].schedule, reference).ok
    monkeypatch.setattr(solve_module, "SUBSET_BOUNDS", False)
    monkeypatch.setattr(subsets, "OTHERS_BY_SEARCH", False)
    plain = solve_scenario_front(reference, scenario)
    assert plain[0].status == "time_limit"
    assert {tuple(r.objectives.as_dict().values()) for r in plain} <= {(217, 82, 82700, 31600)}


def test_unreachable_proves_only_values_below_the_smaller_optimum(reference, monkeypatch):
    """Without A1, A2 and A3 reach G4 = 31600 J at best: the feasibility check proves
    `G4 <= 31500` unreachable and finds `G4 <= 31600` reachable; the others' bound asked only
    above 31500 is then 31600 without solving the optimum (which a patched solve would break)."""
    from matec.milp import solve as solve_module
    from matec.milp.subsets import unreachable

    scenario = Scenario.from_key(reference, KEY)
    settings = SolverSettings()
    smaller, rest = without_agv(reference, scenario, "A1")
    hb = HorizonBounds.of(smaller, rest)
    assert unreachable(smaller, rest, hb, "G4", 31500.0, settings)
    assert not unreachable(smaller, rest, hb, "G4", 31600.0, settings)

    def no_optimum(*args, **kwargs):
        raise AssertionError("the optimum was solved")

    monkeypatch.setattr(solve_module, "solve_scenario", no_optimum)
    bound = others_bound(reference, scenario, "A1", ("G4",), settings, {"G4": 31500.0})
    assert bound[3] == 31600


def test_unreachable_proves_nothing_on_a_model_cut_at_max_slack(reference):
    """`G4 <= 31500` is unreachable without A1, but with `max_slack` below the containment
    deadlines of that bound the model would not hold every schedule: no proof."""
    from matec.milp.horizon import containment_deadlines
    from matec.milp.subsets import unreachable

    scenario = Scenario.from_key(reference, KEY)
    smaller, rest = without_agv(reference, scenario, "A1")
    hb = HorizonBounds.of(smaller, rest)
    needed = containment_deadlines(hb, {"G4": 1.0}, 31500.0)
    slack = max(needed[a] - hb.times[a] for a in hb.busy())
    assert slack > 0
    assert unreachable(smaller, rest, hb, "G4", 31500.0, SolverSettings(max_slack=slack, slack=0))
    assert not unreachable(
        smaller, rest, hb, "G4", 31500.0, SolverSettings(max_slack=slack - 1, slack=0)
    )


def test_the_others_planning_schedule_answers_before_any_solve(reference, monkeypatch):
    """Without A2 of `A1:K4,K5|A2:K3,K2|A3:K1`, A1 and A3's planning schedule attains their
    relaxation bound in all four objectives: those are their optima, nothing is solved. Without
    A3 of `A1:K5,K4|A2:K3|A3:K1,K2` it has G2 = 87 <= 90: the others reach `G2 <= 90`, so the
    reachability check is skipped and the optimum (86, the bound) is solved."""
    from matec.milp import subsets

    def no_solve(*args, **kwargs):
        raise AssertionError("solved")

    monkeypatch.setattr(subsets, "unreachable", no_solve)
    monkeypatch.setattr(solve_module, "solve_scenario", no_solve)
    scenario = Scenario.from_key(reference, "A1:K4,K5|A2:K3,K2|A3:K1")
    smaller, rest = without_agv(reference, scenario, "A2")
    relaxed = HorizonBounds.of(smaller, rest).objectives
    assert subsets.planned_objectives(smaller, rest) == relaxed.as_dict()
    bound = others_bound(reference, scenario, "A2", NAMES, SolverSettings(), {"G2": 90.0})
    assert list(bound) == list(relaxed.as_tuple())
    monkeypatch.undo()
    monkeypatch.setattr(subsets, "unreachable", no_solve)
    scenario = Scenario.from_key(reference, "A1:K5,K4|A2:K3|A3:K1,K2")
    smaller, rest = without_agv(reference, scenario, "A3")
    assert subsets.planned_objectives(smaller, rest)["G2"] == 87
    settings = SolverSettings(max_slack=10, slack=0)
    bound = others_bound(reference, scenario, "A3", ("G2",), settings, {"G2": 90.0})
    assert bound[1] == 86 == HorizonBounds.of(smaller, rest).objectives.G2


def test_a_reachable_bound_is_bisected_at_the_certificates_thresholds(reference, monkeypatch):
    """Without A1, A2 and A3 reach `G4 <= 31700` (their optimum is 31600): instead of that
    optimum, the largest threshold they cannot reach (31500 of 31400, 31500, 31650) is found by
    reachability checks; the bound 31600 compares with every threshold as the optimum does.
    The thresholds are the zones' limits and each point's value less one step."""
    from matec.milp import subsets

    def no_optimum(*args, **kwargs):
        raise AssertionError("the optimum was solved")

    monkeypatch.setattr(solve_module, "solve_scenario", no_optimum)
    scenario = Scenario.from_key(reference, KEY)
    below = {"G4": [31400.0, 31500.0, 31650.0]}
    bound = others_bound(
        reference, scenario, "A1", ("G4",), SolverSettings(), {"G4": 31700.0}, below
    )
    assert bound[3] == 31600
    zone = ZoneRecord((float("inf"), float("inf"), 31700.0), {"G4": 31600.0})
    point = Objectives(G1=217, G2=82, G3=82700.0, G4=31800.0)
    step = {"G1": 1.0, "G2": 1.0, "G3": 100.0, "G4": 100.0}
    assert subsets.thresholds([zone], [point], ("G2", "G4"), step) == {
        "G2": [81.0],
        "G4": [31600.0, 31700.0],
    }
