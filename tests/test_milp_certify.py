"""A stalled MILP closed by the joint-state search's proof (matec.milp.certify)."""

from __future__ import annotations

import json
import math

import pytest

from matec.cli import main
from matec.errors import MatecInputError
from matec.heuristics.planner import plan
from matec.instance import load_instance, save_instance
from matec.milp.certify import ClosedBy, certifiable, close_by_search
from matec.milp.formulation import MilpResult, SolverSettings
from matec.milp.solve import solve_scenario
from matec.scenario import Scenario
from matec.search.generate import Profile, corridor_of_three, generate_case, workstation_crossing
from matec.search.joint import search_scenario
from matec.validator import validate_schedule
from matec.vocabulary import Status

LEX = ("G1", "G3", "G2", "G4")


def _lex(objectives) -> tuple[float, ...]:
    return tuple(getattr(objectives, n) for n in LEX)


def _stalled(schedule, scenario) -> MilpResult:
    """A MILP result stopped at its time limit holding ``schedule`` (or none)."""
    return MilpResult(
        status=Status.TIME_LIMIT,
        objectives=schedule.objectives if schedule is not None else None,
        schedule=schedule,
        gap=0.5 if schedule is not None else None,
        horizon=40,
        certificate="best schedule found, optimality not proven: a solver limit stopped a level",
        scenario=scenario.key,
    )


def test_certifiable_only_where_the_search_is_sure_to_prove():
    instance, scenario = corridor_of_three()
    settings = SolverSettings()
    assert certifiable(instance, scenario, "lex", settings)
    assert certifiable(instance, scenario, "G4", settings)
    assert not certifiable(instance, scenario, "weighted", settings)
    assert not certifiable(instance, scenario, "lex", SolverSettings(search_after=None))
    big = load_instance("instances/paper-10x10-5t-3a.json")
    assert not certifiable(big, Scenario.round_robin(big), "lex", settings)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan])
def test_search_after_must_be_positive(bad):
    with pytest.raises(MatecInputError, match="search_after"):
        SolverSettings(search_after=bad)


def test_a_worse_incumbent_is_replaced_by_the_search_schedule():
    """The planner's schedule is worse than the optimum: the closed result carries the
    search's valid optimal schedule, says so, and keeps the MILP's values."""
    case = generate_case(3, profile=Profile.SMALL)
    instance, scenario = case.instance, case.scenario
    planned = plan(instance, scenario).schedule
    exact = search_scenario(instance, scenario)
    assert _lex(planned.objectives) > _lex(exact.objectives)
    closed = close_by_search(instance, scenario, "lex", _stalled(planned, scenario), 0.0)
    assert closed.status == Status.OPTIMAL and closed.gap == 0.0
    assert closed.proof["closed_by"] == ClosedBy.SEARCH_SCHEDULE
    assert closed.proof["milp_values"] == planned.objectives.as_dict()
    assert "schedule and proof by the joint-state search" in closed.certificate
    report = validate_schedule(closed.schedule, instance)
    assert report.ok and _lex(report.objectives) == _lex(exact.objectives)


def test_an_optimal_incumbent_keeps_its_schedule():
    case = generate_case(3, profile=Profile.SMALL)
    instance, scenario = case.instance, case.scenario
    exact = search_scenario(instance, scenario)
    mine = exact.schedule.with_values(exact.objectives, solver="highs")
    closed = close_by_search(instance, scenario, "lex", _stalled(mine, scenario), 0.0)
    assert closed.status == Status.OPTIMAL
    assert closed.proof["closed_by"] == ClosedBy.SEARCH_BOUND
    assert closed.schedule.meta["solver"] == "highs"  # the MILP's own schedule, not a copy


def test_no_incumbent_on_an_infeasible_scenario_becomes_a_proof():
    instance, scenario = workstation_crossing()
    closed = close_by_search(instance, scenario, "lex", _stalled(None, scenario), 0.0)
    assert closed.status == Status.INFEASIBLE and closed.schedule is None
    assert "exhausted" in closed.certificate


@pytest.mark.solver
def test_corridor_of_three_is_proven_within_seconds():
    """Three AGVs in one corridor: the MILP alone stops at its limit (the CLI test below); with
    the certificate the answer is the search's lexicographic optimum, a few seconds later."""
    instance, scenario = corridor_of_three()
    exact = search_scenario(instance, scenario)
    closed = solve_scenario(instance, scenario, settings=SolverSettings(search_after=1.0))
    assert closed.status == Status.OPTIMAL, closed.certificate
    assert closed.proof["closed_by"] in (ClosedBy.SEARCH_BOUND, ClosedBy.SEARCH_SCHEDULE)
    assert _lex(closed.objectives) == _lex(exact.objectives)
    assert validate_schedule(closed.schedule, instance).ok
    assert closed.stats["total_seconds"] < 30


@pytest.mark.solver
def test_cli_milp_only_reports_the_time_limit(tmp_path, capsys):
    instance, scenario = corridor_of_three()
    path = tmp_path / "corridor.json"
    save_instance(instance, path)
    args = ["milp", str(path), "--scenario", scenario.key, "--time-limit", "1", "--milp-only"]
    assert main([*args, "--objective", "G1", "--json", "--out", str(tmp_path / "a.json")]) == 3
    shown = json.loads(capsys.readouterr().out)
    assert shown["status"] == "time_limit" and shown["closed_by"] is None
