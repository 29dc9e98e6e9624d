"""The joint-state search: against the independent search of test_milp_exhaustive, its own
levels, the named hard cases, the size guard, the planner's fallbacks and the CLI."""

from __future__ import annotations

import random

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from matec.cli import main
from matec.errors import MatecInputError
from matec.heuristics.fallback import plan_with_fallbacks
from matec.heuristics.planner import plan
from matec.instance import save_instance
from matec.scenario import Scenario
from matec.schedule import load_schedule
from matec.search.generate import (
    Family,
    GeneratedCase,
    Profile,
    corridor_of_three,
    generate_case,
    make_instance,
    workstation_crossing,
)
from matec.search.joint import SearchStatus, probe_scenario, search_scenario, state_bound
from matec.validator import validate_schedule
from test_milp_exhaustive import exhaustive_optimum, legs_of, local_options

cases = st.randoms(use_true_random=False).map(generate_case)
small_cases = st.randoms(use_true_random=False).map(
    lambda rng: generate_case(rng, profile=Profile.SMALL)
)


def _valid(result, instance):
    report = validate_schedule(result.schedule, instance)
    assert report.ok, report.summary()
    assert report.objectives == result.objectives
    return report.objectives


def min_makespan(instance, scenario) -> int | None:
    """G2 alone by breadth-first search over the independent test's joint states (its own
    movement code, single workstation): the fewest seconds until every AGV has finished."""
    grid, p = instance.grid, instance.parameters
    agvs = [a.id for a in instance.agvs]
    legs = {a: legs_of(instance, a, scenario.tasks_of(a)) for a in agvs}
    start = tuple((instance.agv(a).start, 0, 0, not legs[a]) for a in agvs)
    frontier, seen, depth = [start], {start}, 0
    import itertools

    while frontier:
        nxt = []
        for state in frontier:
            if all(local[3] for local in state):
                return depth
            options = [
                local_options(grid, legs[a], s, p.return_to_depot)
                for a, s in zip(agvs, state, strict=True)
            ]
            for combo in itertools.product(*options):
                cells = [c[0][0] for c in combo]
                if len(set(cells)) < len(cells):
                    continue
                moves = {
                    (s[0], c[0][0]) for s, c in zip(state, combo, strict=True) if s[0] != c[0][0]
                }
                if any((v, u) in moves for u, v in moves):
                    continue
                child = tuple(c[0] for c in combo)
                if child not in seen:
                    seen.add(child)
                    nxt.append(child)
        frontier, depth = nxt, depth + 1
    return None


# ----- the search against the independent one ------------------------------------------------
def _oracle_cases(n: int) -> list[GeneratedCase]:
    """Generated cases the independent search can judge (one workstation), small enough."""
    out = []
    seed = 0
    while len(out) < n:
        case = generate_case(seed, profile=Profile.SMALL)
        seed += 1
        if (
            len(case.instance.workstations) == 1
            and state_bound(case.instance, case.scenario) < 20_000
        ):
            out.append(case)
    return out


@pytest.mark.parametrize("case", _oracle_cases(30), ids=lambda c: f"seed{c.seed}-{c.family}")
def test_search_equals_independent_search(case):
    """Lex G1 and G3 alone (per_second) and G2 alone equal the independent search's optimum;
    infeasible exactly when the independent search finds nothing."""
    instance, scenario = case.instance, case.scenario
    result = search_scenario(instance, scenario)
    makespan = min_makespan(instance, scenario)
    if result.status == SearchStatus.INFEASIBLE:
        assert makespan is None
        with pytest.raises(AssertionError, match="no schedule"):
            exhaustive_optimum(instance, scenario, "G1")
        return
    assert result.status == SearchStatus.OPTIMAL
    objectives = _valid(result, instance)
    assert exhaustive_optimum(instance, scenario, "G1")[0] == objectives.G1
    assert makespan == search_scenario(instance, scenario, objective="G2").objectives.G2
    if instance.parameters.energy_model == "per_second":
        g3 = search_scenario(instance, scenario, objective="G3").objectives.G3
        assert g3 == exhaustive_optimum(instance, scenario, "G3")[0]


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=cases)
def test_levels_are_consistent(case):
    """Each single-objective optimum is at most the lex schedule's value (G1 equal to it), the
    lex levels are the schedule's values; all schedules valid."""
    instance, scenario = case.instance, case.scenario
    if state_bound(instance, scenario) > 300_000:
        return
    lex = search_scenario(instance, scenario)
    if lex.status == SearchStatus.INFEASIBLE:
        assert search_scenario(instance, scenario, objective="G4").status == lex.status
        return
    values = _valid(lex, instance)
    assert lex.level_values == values.as_dict()
    for name in ("G1", "G2", "G3", "G4"):
        alone = search_scenario(instance, scenario, objective=name)
        best = getattr(_valid(alone, instance), name)
        assert best <= getattr(values, name)
        if name == "G1":
            assert best == values.G1


# ----- the named cases ---------------------------------------------------------------------------
def test_workstation_crossing_is_proven_infeasible():
    """6x3: no schedule for the crossing assignment; the search proves it by exhausting a few
    dozen joint states, yet each AGV alone has a route (so no structural proof exists)."""
    instance, scenario = workstation_crossing()
    result = search_scenario(instance, scenario)
    assert result.status == SearchStatus.INFEASIBLE and result.schedule is None
    assert "exhausted" in result.certificate and result.states < 1_000
    for agv, tasks in scenario.items():
        alone = make_instance(
            "alone",
            list(instance.grid.rows),
            {"W1": (1, 1)},
            {agv: instance.agv(agv).start},
            {k: instance.task(k).pod for k in tasks},
        )
        single = Scenario.from_lists(alone, [tasks])
        assert search_scenario(alone, single).status == SearchStatus.OPTIMAL
    other = Scenario.from_key(instance, "A1:K2|A2:K1")  # no crossing: feasible
    assert search_scenario(instance, other).status == SearchStatus.OPTIMAL


@pytest.mark.solver
def test_milp_layer_proves_the_crossing_infeasible_without_solving():
    """Both formulations report infeasible with the search's proof (no 300 s time limit)."""
    from matec.milp.solve import solve_scenario

    instance, scenario = workstation_crossing()
    for formulation in ("staged", "paper"):
        result = solve_scenario(instance, scenario, formulation=formulation)
        assert result.status == "infeasible", result.certificate
        assert "joint-state search exhausted" in result.certificate
        assert result.stats["total_seconds"] < 5


def test_planner_fails_clearly_and_fallback_proves_infeasibility():
    instance, scenario = workstation_crossing()
    raw = plan(instance, scenario)
    assert not raw.ok and not raw.proven_infeasible
    assert "infeasible" not in raw.message
    result = plan_with_fallbacks(instance, scenario)
    assert not result.ok and result.proven_infeasible
    assert result.message.startswith("no schedule exists at any horizon")


def test_corridor_of_three():
    """The search proves the optimum; conflicts cost (the optimum exceeds every AGV alone);
    the planner falls back to a valid schedule no better than the optimum."""
    instance, scenario = corridor_of_three()
    result = search_scenario(instance, scenario)
    values = _valid(result, instance)
    alone = 0
    for agv, tasks in scenario.items():
        single = make_instance(
            "alone",
            list(instance.grid.rows),
            {"W1": (3, 2)},
            {agv: instance.agv(agv).start},
            {k: instance.task(k).pod for k in tasks},
        )
        alone += search_scenario(single, Scenario.from_lists(single, [tasks])).objectives.G1
    assert alone < values.G1
    planned = plan_with_fallbacks(instance, scenario)
    assert planned.ok
    check = validate_schedule(planned.schedule, instance)
    assert check.ok and check.objectives.G1 >= values.G1


# ----- guard, probe, generator ----------------------------------------------------------------
def test_size_guard_refuses_before_starting():
    instance, scenario = corridor_of_three()
    bound = state_bound(instance, scenario)
    with pytest.raises(MatecInputError, match=f"{bound:,} states"):
        search_scenario(instance, scenario, max_states=bound - 1)
    stopped = search_scenario(instance, scenario, max_states=100, budgeted=True)
    assert stopped.status == SearchStatus.LIMIT and stopped.schedule is None


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=cases)
def test_probe_agrees_with_the_search(case):
    """The quick probe finds a valid schedule exactly when the exact search does."""
    instance, scenario = case.instance, case.scenario
    if state_bound(instance, scenario) > 300_000:
        return
    exact = search_scenario(instance, scenario)
    probe = probe_scenario(instance, scenario, max_states=10**6)
    assert probe is not None
    if exact.status == SearchStatus.INFEASIBLE:
        assert probe.status == SearchStatus.INFEASIBLE
    else:
        assert probe.status == SearchStatus.FEASIBLE
        values = _valid(probe, instance)
        assert values.G1 >= exact.objectives.G1


def test_generator_is_reproducible_and_covers_the_families():
    assert generate_case(7).instance == generate_case(7).instance
    assert generate_case(7).scenario == generate_case(7).scenario
    seen = {generate_case(s).family for s in range(40)}
    assert seen == set(Family)
    many = [generate_case(s) for s in range(150)]
    params = [c.instance.parameters for c in many]
    assert {p.energy_model for p in params} == {"per_second", "per_metre"}
    assert {p.return_to_depot for p in params} == {True, False}
    assert any(not seq for c in many for _, seq in c.scenario.items())  # idle AGVs
    assert any(len(c.instance.agvs) == 3 and len(c.instance.workstations) == 1 for c in many)
    assert any(len(c.instance.workstations) == 2 for c in many)
    assert all(
        len(c.instance.agvs) == 2
        for c in (generate_case(random.Random(s), profile=Profile.SMALL) for s in range(20))
    )


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=small_cases)
def test_planner_never_below_the_optimum(case):
    """heuristics.plan and its fallbacks: every schedule valid, never better than the search's
    optimum of any single objective; a failure is never called infeasible without proof."""
    instance, scenario = case.instance, case.scenario
    exact = search_scenario(instance, scenario)
    best = {}
    if exact.status == SearchStatus.OPTIMAL:
        best = {
            n: getattr(search_scenario(instance, scenario, objective=n).objectives, n)
            for n in ("G1", "G2", "G3", "G4")
        }
    for result in (plan(instance, scenario), plan_with_fallbacks(instance, scenario)):
        if not result.ok:
            if result.proven_infeasible:
                assert exact.status == SearchStatus.INFEASIBLE
            continue
        assert exact.status == SearchStatus.OPTIMAL
        values = validate_schedule(result.schedule, instance)
        assert values.ok, values.summary()
        for name, value in best.items():
            assert getattr(values.objectives, name) >= value
    fallback = plan_with_fallbacks(instance, scenario)
    assert fallback.ok == (exact.status == SearchStatus.OPTIMAL)
    assert fallback.proven_infeasible == (exact.status == SearchStatus.INFEASIBLE)


# ----- the command line ---------------------------------------------------------------------
def test_cli_solver_search(tmp_path, capsys):
    instance, scenario = corridor_of_three()
    path = tmp_path / "c3.json"
    save_instance(instance, path)
    out = tmp_path / "s.json"
    code = main(
        ["milp", str(path), "--scenario", scenario.key, "--solver", "search", "--out", str(out)]
    )
    text = capsys.readouterr().out
    assert code == 0 and "status       optimal" in text
    schedule = load_schedule(out)
    assert validate_schedule(schedule, instance).ok
    code = main(
        ["milp", str(path), "--scenario", scenario.key, "--solver", "search", "--max-states", "10"]
    )
    err = capsys.readouterr().err
    assert code == 1 and "max_states" in err and "46,656" in err
    crossing, key = workstation_crossing()
    save_instance(crossing, tmp_path / "x.json")
    code = main(["milp", str(tmp_path / "x.json"), "--scenario", key.key, "--solver", "search"])
    assert code == 1 and "status       infeasible" in capsys.readouterr().out  # proven, no schedule
    code = main(["plan", str(tmp_path / "x.json"), "--scenario", key.key])
    assert code == 1 and capsys.readouterr().out.startswith("infeasible: no schedule exists")


@pytest.mark.slow
def test_corridor_of_three_equals_independent_search():
    """The three-AGV corridor against the independent search (about 10-20 s there)."""
    instance, scenario = corridor_of_three()
    result = search_scenario(instance, scenario)
    assert exhaustive_optimum(instance, scenario, "G1")[0] == result.objectives.G1
    g3 = search_scenario(instance, scenario, objective="G3").objectives.G3
    assert g3 == exhaustive_optimum(instance, scenario, "G3")[0]


def test_extreme_dwells_refused_before_building(monkeypatch):
    """Dwells of 10,000 s make the joint space huge: refused before the search starts, naming
    the size; a bigger layout with them is refused before the automata are even built."""
    instance, scenario = corridor_of_three()
    huge = instance.with_parameters(station_time=10_000, lift_time=10_000)
    with pytest.raises(MatecInputError, match="may visit up to"):
        search_scenario(huge, Scenario.from_key(huge, scenario.key))
    assert probe_scenario(huge, Scenario.from_key(huge, scenario.key)) is None
    import matec.search.joint as joint

    monkeypatch.setattr(joint, "MAX_LOCAL_STATES", 10_000)
    with pytest.raises(MatecInputError, match=r"up to [\d,]+ states together"):
        search_scenario(huge, Scenario.from_key(huge, scenario.key))


def test_fractional_energy_rates_are_exact():
    """Rates 0.5 / 0.2 J: sums in exact units, equal to the validator's recomputation."""
    instance, scenario = corridor_of_three()
    cheap = instance.with_parameters(energy_loaded=0.5, energy_unloaded=0.2)
    result = search_scenario(cheap, Scenario.from_key(cheap, scenario.key))
    values = _valid(result, cheap)
    assert result.level_values["G3"] == pytest.approx(values.G3)
    assert result.level_values["G4"] == pytest.approx(values.G4)
