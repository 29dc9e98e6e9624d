"""Witness schedules for the front's zones, and the smaller models they allow."""

from __future__ import annotations

import pytest

from matec.milp import solve as solve_module
from matec.milp.deadlines import DeadlineSearch, quick_start
from matec.milp.formulation import SolverSettings
from matec.milp.horizon import HorizonBounds
from matec.milp.solve import solve_scenario_front, zone_model
from matec.milp.witnesses import best_in_zone, witness_deadlines, witness_pool, witnessed
from matec.milp.zones import ZoneRecord
from matec.scenario import Scenario
from matec.validator import validate_schedule

pytestmark = pytest.mark.solver

KEY = "A1:K3,K4,K2|A2:K1|A3:K5"
NAMES = ("G1", "G2", "G3", "G4")


@pytest.fixture(scope="module")
def searched(reference):
    """The scenario's deadline search after its quick start, and its witness pool (built once)."""
    scenario = Scenario.from_key(reference, KEY)
    hb = HorizonBounds.of(reference, scenario)
    search = DeadlineSearch(reference, scenario, "staged", SolverSettings(), hb)
    assert quick_start(search) is None
    return search, witness_pool(search, NAMES)


def test_pool_holds_valid_non_dominated_schedules_beyond_the_first_model(reference, searched):
    """The start is (198, 118, 78900, 47300), whose G1 admits no lateness for A2 and A3 (their
    deadlines are their bounds, 40 s); the pool also has (208, 114, 80900, 46500), where A1 goes
    first and A2 or A3 waits: a witness of the zones G2 <= 117 and G4 <= 47200."""
    search, pool = searched
    vectors = {tuple(v.as_dict().values()) for v, _ in pool}
    assert vectors == {(198, 118, 78900, 47300), (208, 114, 80900, 46500)}
    for values, schedule in pool:
        report = validate_schedule(schedule, reference)
        assert report.ok and report.objectives == values
    weights = {"G1": 1.0}
    assert best_in_zone(pool, {"G2": 117.0}, weights=weights).values().G1 == 208
    assert best_in_zone(pool, {"G2": 113.0}, weights=weights) is None
    empty = ZoneRecord((117.0, float("inf"), float("inf")), {"G2": 117.0})
    found = ZoneRecord((float("inf"),) * 3, {}, *pool[0])
    seen = witnessed([found, empty], pool)
    assert list(seen) == [1] and seen[1][0].G1 == 208
    held = witness_deadlines(search, [seen[1]], "G1")
    assert all(held[a] >= seen[1][1].route(a).finish for a in held)
    assert all(held[a] > 40 for a in ("A2", "A3"))


def test_zone_model_shrinks_the_deadlines_its_bounds_imply(searched):
    """With G2 <= 117 every AGV finishes by 117 (A1's deadline 128 shrinks), and with the
    witness at G1 = 208 inside the model nobody needs more than G1 <= 208 allows."""
    search, pool = searched
    big = search.build({"A1": 128, "A2": 50, "A3": 54})
    small = zone_model(search, big, NAMES, pool, {"G2": 117.0})
    assert small is not None
    assert small.deadlines["A1"] == 117
    assert all(small.deadlines[a] <= big.deadlines[a] for a in ("A1", "A2", "A3"))
    assert small.size()["arcs"] < big.size()["arcs"]
    assert zone_model(search, big, NAMES, [], {"G3": 1e9}) is None  # nothing shrinks
    # the start (G1 = 198) lies in that zone: the minimiser needs only G1 <= 198's deadlines
    tight = zone_model(search, big, NAMES, pool, {"G3": 1e9})
    assert tight is not None and tight.deadlines["A2"] == tight.deadlines["A3"] == 40


def test_front_with_a_point_outside_the_first_model_is_proven(reference, monkeypatch):
    """`A1:K3,K4,K2|A2:K1|A3:K5` has two non-dominated points; the second needs A2 or A3 later
    than the first model allows. Proven with the witnesses (two zones empty in the first model
    hold their minimisers); without them by the other AGVs' bounds, which keep the widened
    model within max_slack: the same two points either way. Every zone by the MILP: the
    conflict-based search answers this front's zones without any model."""
    from matec.milp import cbs_zones

    monkeypatch.setattr(cbs_zones, "CBS_ZONES", False)
    scenario = Scenario.from_key(reference, KEY)
    results = solve_scenario_front(reference, scenario)
    assert [r.status for r in results] == ["optimal", "optimal"]
    assert [tuple(r.objectives.as_dict().values()) for r in results] == [
        (198, 118, 78900, 47300),
        (208, 114, 80900, 46500),
    ]
    assert all(validate_schedule(r.schedule, reference).ok for r in results)
    assert "witnesses in 2 zone(s) empty in the model" in results[0].proof["search"]
    monkeypatch.setattr(solve_module, "WITNESSES", False)
    plain = solve_scenario_front(reference, scenario, settings=SolverSettings(time_limit=60))
    assert [r.status for r in plain] == ["optimal", "optimal"]
    assert [r.objectives for r in plain] == [r.objectives for r in results]
    assert all(validate_schedule(r.schedule, reference).ok for r in plain)
    log = plain[0].proof["search"]
    assert not any("witness" in line for line in log)
    assert any(line.startswith("bounds of the others without") for line in log)
