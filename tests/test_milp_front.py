"""The exact non-dominated set of one scenario (epsilon constraints on the staged model)."""

from __future__ import annotations

import pytest

from matec.milp import cbs_zones
from matec.milp.solve import solve_scenario, solve_scenario_front
from matec.scenario import Scenario
from matec.validator import validate_schedule
from milp_support import square

pytestmark = pytest.mark.solver


def test_four_objective_front_is_non_dominated_validated_and_complete():
    """At least two points, none dominating another, every schedule valid with the validator's
    objectives; each single-objective optimum is the best value on the front; proven complete."""
    instance = square()
    scenario = Scenario.from_key(instance, "A1:K1|A2:K2")
    front = solve_scenario_front(instance, scenario)
    assert len(front) >= 2
    points = [r.objectives for r in front]
    for i, p in enumerate(points):
        assert all(not q.dominates(p) for j, q in enumerate(points) if j != i)
    assert len({p.as_tuple() for p in points}) == len(points)
    for r in front:
        assert r.status == "optimal", r.certificate
        report = validate_schedule(r.schedule, instance)
        assert report.ok, report.summary()
        assert report.objectives == r.objectives
    for name in ("G1", "G4"):
        best = solve_scenario(instance, scenario, objective=name).objectives
        assert getattr(best, name) == min(getattr(p, name) for p in points)
    lex = solve_scenario(instance, scenario).objectives
    assert lex in points


def test_two_objective_front_projects_the_four_objective_one():
    """The (G1, G2) front has exactly the non-dominated (G1, G2) projections of the full front."""
    instance = square()
    scenario = Scenario.from_key(instance, "A1:K1|A2:K2")
    full = [(r.objectives.G1, r.objectives.G2) for r in solve_scenario_front(instance, scenario)]
    pair = [
        (r.objectives.G1, r.objectives.G2)
        for r in solve_scenario_front(instance, scenario, objectives=("G1", "G2"))
    ]
    projected = {p for p in full if not any(q != p and q[0] <= p[0] and q[1] <= p[1] for q in full)}
    assert set(pair) == projected


def test_bad_objective_subset_is_refused():
    """Unknown names are input errors."""
    instance = square()
    with pytest.raises(ValueError, match="objectives"):
        solve_scenario_front(
            instance, Scenario.from_key(instance, "A1:K1|A2:K2"), objectives=("G7",)
        )


def test_front_through_pyomo_equals_direct():
    """The Pyomo backend (mutable search-zone bounds) finds the same front as direct highspy."""
    from matec.milp.formulation import SolverSettings

    instance = square()
    scenario = Scenario.from_key(instance, "A1:K1|A2:K2")
    direct = solve_scenario_front(instance, scenario)
    pyomo = solve_scenario_front(instance, scenario, settings=SolverSettings(backend="pyomo"))
    assert [r.objectives for r in pyomo] == [r.objectives for r in direct]
    assert all(r.status == "optimal" and validate_schedule(r.schedule, instance).ok for r in pyomo)


def test_zones_closed_by_the_capacity_replays_leave_the_front_unchanged():
    """The queue at W1 gives replays that close empty zones without a solve; the front is the
    same as with the MDTSP row alone (which closes fewer)."""
    from matec.milp.formulation import SolverSettings

    instance = square()
    scenario = Scenario.from_key(instance, "A1:K1|A2:K2")
    capacity = solve_scenario_front(instance, scenario)
    mdtsp = solve_scenario_front(instance, scenario, settings=SolverSettings(relaxation="mdtsp"))
    assert {r.objectives for r in capacity} == {r.objectives for r in mdtsp}
    assert all(r.status == "optimal" for r in capacity + mdtsp)
    closed = sum("empty by the relaxation bounds" in line for line in capacity[0].proof["search"])
    closed_mdtsp = sum("empty by the relaxation" in line for line in mdtsp[0].proof["search"])
    assert closed > closed_mdtsp


def test_zone_certificate_and_reuse_give_the_point_certificate_front(monkeypatch):
    """The certificate per zone (with the widened model reusing proven zones) proves the same
    front as the certificate per point, and every point's schedule is valid."""
    from matec.milp import solve as solve_module

    instance = square()
    scenario = Scenario.from_key(instance, "A1:K1|A2:K2")
    per_zone = solve_scenario_front(instance, scenario)
    monkeypatch.setattr(solve_module, "ZONE_CERTIFICATE", False)
    monkeypatch.setattr(solve_module, "REUSE_ZONES", False)
    per_point = solve_scenario_front(instance, scenario)
    assert {r.objectives for r in per_zone} == {r.objectives for r in per_point}
    assert len(per_zone) >= 2 and all(r.status == "optimal" for r in per_zone + per_point)
    for r in per_zone:
        assert validate_schedule(r.schedule, instance).ok


def test_late_rows_harmless_needs_one_reason_per_row():
    """A late row is harmless for a zone when it leaves the zone, is worse than the zone's
    minimiser in the first objective, or is weakly dominated by a found point — else not."""
    import numpy as np

    from matec.milp.zones import ZoneRecord, late_rows_harmless
    from matec.objectives import Objectives

    names = ("G1", "G2", "G3", "G4")
    point = Objectives(G1=10, G2=6, G3=100.0, G4=60.0)
    empty = ZoneRecord((5.0, float("inf"), float("inf")), {"G2": 4.0})
    found = ZoneRecord((float("inf"),) * 3, {}, point, object())  # type: ignore[arg-type]
    leaves = np.array([[9, 5, 90.0, 50.0]])  # G2 = 5 > 4: outside the G2 zone
    inside = np.array([[9, 3, 90.0, 50.0]])
    assert late_rows_harmless(leaves, empty, [], names)
    assert not late_rows_harmless(inside, empty, [], names)
    assert not late_rows_harmless(inside, found, [], names)  # G1 9 < 10: could precede it
    assert late_rows_harmless(np.array([[11, 3, 90.0, 50.0]]), found, [], names)
    g3_zone = ZoneRecord((float("inf"), 150.0, float("inf")), {"G3": 150.0})
    dominated = np.array([[10, 6, 100.0, 60.0]])  # inside the G3 zone, at least the point
    assert not late_rows_harmless(dominated, g3_zone, [], names)
    assert late_rows_harmless(dominated, g3_zone, [point], names)
    assert not late_rows_harmless(np.array([[10, 5, 100.0, 60.0]]), g3_zone, [point], names)


def _stop_at_call(monkeypatch, stop_at: int) -> None:
    """Make the zone search's solve number ``stop_at`` (1-based) end at a limit without a
    schedule, as a solver time limit would."""
    from matec.milp.deadlines import DeadlineSearch
    from matec.milp.solvers import SolveOutcome
    from matec.vocabulary import SolverStatus

    real = DeadlineSearch.solve
    calls = {"n": 0}

    def solve(self, handle, weights):
        calls["n"] += 1
        if calls["n"] == stop_at:
            return SolveOutcome(SolverStatus.LIMIT, None, 10.0, 0.0, "time limit (test)")
        return real(self, handle, weights)

    monkeypatch.setattr(DeadlineSearch, "solve", solve)


@pytest.mark.parametrize("stop_at", [1, 2])
def test_a_stopped_front_keeps_schedules_with_a_bound_and_a_gap(monkeypatch, stop_at):
    """A front whose first (or second) zone solve stops at a limit is time_limit, never
    optimal; it still lists validated schedules (the start schedule when no zone finished),
    none dominating another, each with the same gap in [0, 1) and a G1 lower bound that no
    schedule of the scenario beats (at most the exact front's least G1)."""
    instance = square()
    scenario = Scenario.from_key(instance, "A1:K1|A2:K2")
    exact = solve_scenario_front(instance, scenario)
    best_g1 = min(r.objectives.G1 for r in exact)
    monkeypatch.setattr(cbs_zones, "CBS_ZONES", False)  # every zone by a MILP solve
    _stop_at_call(monkeypatch, stop_at)
    front = solve_scenario_front(instance, scenario)
    assert front and all(r.status == "time_limit" for r in front)
    for r in front:
        assert r.schedule is not None
        report = validate_schedule(r.schedule, instance)
        assert report.ok and report.objectives == r.objectives
        assert r.gap is not None and 0.0 <= r.gap < 1.0 and r.gap == front[0].gap
        assert r.proof["bound"]["G1"] <= best_g1
        assert r.proof["first_level_bound"]["G1"] == r.proof["bound"]["G1"]
    points = [r.objectives for r in front]
    for i, p in enumerate(points):
        assert all(not q.dominates(p) for j, q in enumerate(points) if j != i)
    if stop_at == 2:  # the first zone was solved: its minimiser is the front's least G1
        assert min(p.G1 for p in points) == best_g1
        assert front[0].proof["bound"]["G1"] == best_g1


def test_the_first_zone_from_the_lexicographic_optimum_gives_the_same_front(monkeypatch):
    """With a start 4 s above the G1 bound (the planning schedule with A1 held 4 s), the first
    zone is taken from the proven lexicographic optimum (a proven record: its point is
    non-dominated at every horizon) instead of a zone solve; the front is the one found with
    the first zone solved."""
    from matec.milp import horizon as hz
    from matec.milp import solve as solve_module
    from matec.milp.network import build_network, idle_blocks
    from matec.milp.upper import _plan_order

    instance = square()
    scenario = Scenario.from_key(instance, "A1:K1|A2:K2")
    blocked = idle_blocks(instance, dict(scenario.items()))
    hb = hz.HorizonBounds.of(instance, scenario)
    nets = {
        a: build_network(instance, a, t, hb.times[a] + 14, blocked) for a, t in scenario.items()
    }
    planned = _plan_order(instance, scenario, nets, ("A1", "A2"), blocked, 4)
    report = validate_schedule(planned, instance)
    assert report.ok and report.objectives.G1 > hb.objectives.G1
    held = planned.with_values(report.objectives)
    plain = solve_module.quick_start

    def held_start(search, levels=None):  # noqa: ANN001, ANN202
        reason = plain(search, levels)
        search.start = held
        return reason

    monkeypatch.setattr(solve_module, "quick_start", held_start)
    monkeypatch.setattr(cbs_zones, "CBS_ZONES", False)  # the MILP's lexicographic solve
    front = solve_scenario_front(instance, scenario)
    log = front[0].proof["search"]
    assert any(line.startswith("first zone from the lexicographic optimum") for line in log)
    lex = solve_scenario(instance, scenario).objectives
    assert lex in {r.objectives for r in front}
    monkeypatch.setattr(solve_module, "LEX_FIRST_ZONE", False)
    solved = solve_scenario_front(instance, scenario)
    assert not any("lexicographic optimum" in line for line in solved[0].proof["search"])
    assert {r.objectives for r in front} == {r.objectives for r in solved}
    assert all(r.status == "optimal" for r in front + solved)
    for r in front:
        assert validate_schedule(r.schedule, instance).ok
