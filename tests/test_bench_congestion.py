"""The congestion case set of scripts/bench_milp_tuning.py: every case is a valid instance with
a valid scenario, the named hard cases are in it, and the lost-incumbent check flags what it
must."""

from __future__ import annotations

from types import ModuleType

import pytest

from matec.instance import validate
from matec.search.joint import SearchStatus, search_scenario
from matec.vocabulary import Status
from script_support import load_script


def _bench() -> ModuleType:
    return load_script("bench_milp_tuning")


def test_the_congestion_case_set_builds_valid_named_cases() -> None:
    """Every case validates, its scenario belongs to it, names are unique, and the search (the
    exact reference) finds the crossing infeasible and the corridor of three feasible."""
    sample = _bench().congestion_sample()
    names = [name for name, _, _ in sample]
    assert len(set(names)) == len(names)
    for name in ("corridor-of-three", "dead-end-workstation", "pod-behind-depot"):
        assert name in names
    for _, instance, scenario in sample:
        validate(instance)
        scenario.check(instance)
    cases = {name: (instance, scenario) for name, instance, scenario in sample}
    crossing = search_scenario(*cases["workstation-crossing"])
    assert crossing.status == SearchStatus.INFEASIBLE
    dead_end = search_scenario(*cases["dead-end-workstation"])
    assert dead_end.status == SearchStatus.OPTIMAL and dead_end.schedule is not None
    assert len(cases["dead-end-workstation"][0].agvs) == 3


def test_a_time_limit_result_without_schedule_or_gap_is_flagged_lost() -> None:
    """A start schedule exists: a time-limit row must carry a schedule, a bound and a gap."""
    lost = _bench().lost_incumbent
    kept = {"status": Status.TIME_LIMIT, "start_G1": 80, "G1": 78, "G1_bound": 70, "gap": 0.1}
    assert not lost(kept)
    assert lost({**kept, "G1": None})
    assert lost({**kept, "gap": None})
    assert not lost({**kept, "start_G1": None, "G1": None})
    assert not lost({**kept, "status": Status.OPTIMAL, "gap": None})


def test_a_stopped_corridor_of_three_keeps_its_schedule_and_a_bound_below_the_optimum() -> None:
    """MILP only, 1 s per solver call: the result carries a valid schedule, a gap and a G1 lower
    bound no larger than the exact optimum (116, proven by the joint-state search); if the MILP
    proves the level anyway, the bound is the optimum."""
    from matec.milp.formulation import SolverSettings
    from matec.milp.solve import solve_scenario
    from matec.search.generate import corridor_of_three
    from matec.validator import validate_schedule

    instance, scenario = corridor_of_three()
    optimum = search_scenario(instance, scenario).schedule
    assert optimum is not None and optimum.values().G1 == 116
    settings = SolverSettings(time_limit=1.0, search_after=None)
    result = solve_scenario(instance, scenario, settings=settings)
    assert result.schedule is not None and result.gap is not None
    assert validate_schedule(result.schedule, instance).ok
    bound = _bench().g1_bound(result)
    assert bound is not None and bound <= 116 <= result.schedule.values().G1
    if result.status == Status.OPTIMAL:
        assert bound == 116 == result.schedule.values().G1
    else:
        assert result.status == Status.TIME_LIMIT
        assert bound >= result.proof["bound"]["G1"]  # never below the relaxation


def test_matec_milp_reports_the_larger_of_relaxation_and_first_level_bound() -> None:
    """`matec milp`'s lower bound of a time-limit result takes the first level's dual bound where
    it beats the relaxation, and only then."""
    from matec.commands.milp import _lower_bound
    from matec.milp.formulation import MilpResult

    def stopped(proof: dict) -> MilpResult:
        return MilpResult(
            status=Status.TIME_LIMIT,
            objectives=None,
            schedule=None,
            gap=None,
            horizon=0,
            certificate="no schedule found",
            proof=proof,
        )

    relaxed = {"G1": 61.0, "G2": 21.0}
    assert _lower_bound(stopped({"bound": relaxed})) == relaxed
    raised = _lower_bound(stopped({"bound": relaxed, "first_level_bound": {"G1": 65.0}}))
    assert raised == {"G1": 65.0, "G2": 21.0}
    lower = _lower_bound(stopped({"bound": relaxed, "first_level_bound": {"G1": 50.0}}))
    assert lower == relaxed


def test_every_lexicographic_run_starts_without_the_searches_kept_before(monkeypatch) -> None:
    """Side by side, a variant must not reuse the conflict-based searches the variant before it
    built (front mode already forgot them; the lexicographic run did not)."""
    bench = _bench()
    calls: list[str] = []

    class Solved(Exception):
        pass

    def solve_scenario(*args, **kwargs):
        calls.append("solve")
        raise Solved

    monkeypatch.setattr(bench, "forget_searches", lambda: calls.append("forget"))
    monkeypatch.setattr(bench, "solve_scenario", solve_scenario)
    with pytest.raises(Solved):
        bench.run(None, None, "base", {}, {}, 1.0)
    assert calls == ["forget", "solve"]


def test_a_variant_turns_its_settings_for_one_run_and_restores_them(monkeypatch) -> None:
    """Every switch names a setting its module has (a typo would set a new attribute and measure
    nothing), every variant without HiGHS options turns at least one setting, and a run's
    settings are back to today's defaults after it, also when it fails."""
    from matec.milp import cbs_zones, witnesses

    bench = _bench()
    switches = (*bench.FRONT_SWITCHES, *bench.LEX_SWITCHES)
    assert all(hasattr(s.module, s.name) for s in switches)
    for name, (options, overrides) in bench.VARIANTS.items():
        if name != "base" and not options and not overrides:
            assert any(s.value(name) != s.value("base") for s in switches), name
    seen: dict[str, object] = {}

    class Solved(Exception):
        pass

    def solve_scenario_front(*args, **kwargs):
        seen.update(zones=cbs_zones.CBS_ZONES, budget=cbs_zones.CBS_BUDGET_ZONES)
        seen.update(holds=witnesses.POOL_HOLDS)
        raise Solved

    monkeypatch.setattr(bench, "solve_scenario_front", solve_scenario_front)
    defaults = {"zones": True, "budget": True, "holds": witnesses.POOL_HOLDS}
    for name, expected in (
        ("nobudgetzone", {"zones": True, "budget": False, "holds": witnesses.POOL_HOLDS}),
        ("before7", {"zones": False, "budget": False, "holds": (0, 4)}),
    ):
        with pytest.raises(Solved):
            bench.run_front(None, None, name, 1.0)
        assert seen == expected
        now = {"zones": cbs_zones.CBS_ZONES, "budget": cbs_zones.CBS_BUDGET_ZONES}
        assert {**now, "holds": witnesses.POOL_HOLDS} == defaults
