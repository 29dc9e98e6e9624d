"""Scenario evaluators: the relaxation one, the cache, names, and the planner/MILP ones."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from matec.assign.evaluators import RelaxationEvaluator, make_evaluator
from matec.errors import MatecInputError
from matec.pareto import nondominated_mask
from matec.relaxation.bounds import scenario_bound
from matec.scenario import Scenario
from matec.validator import validate_schedule

KEY = "A1:K2,K5|A2:K1|A3:K3,K4"


def _available(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except ModuleNotFoundError:
        return False


def test_relaxation_evaluator_is_the_scenario_bound(reference) -> None:
    """Objectives and per-AGV times are the relaxation's; there is no schedule."""
    scenario = Scenario.from_key(reference, KEY)
    evaluation = RelaxationEvaluator(reference)(scenario)
    bound = scenario_bound(reference, scenario)
    assert evaluation.objectives == bound.objectives
    assert evaluation.agv_times == tuple(float(a.time) for a in bound.agvs)
    assert evaluation.key == KEY and evaluation.schedule is None and evaluation.ok
    assert max(evaluation.agv_times) == evaluation.objectives.G2


def test_cache_counts_requests_and_distinct_scenarios(reference) -> None:
    """A repeated scenario is served from the cache: 3 requests, 2 real evaluations."""
    evaluator = make_evaluator("relaxation", reference)
    calls = []
    inner = evaluator.inner.__call__

    class Spy:
        name = "spy"

        def __call__(self, scenario):
            calls.append(scenario.key)
            return inner(scenario)

    evaluator.inner = Spy()
    first = evaluator(Scenario.from_key(reference, KEY))
    again = evaluator(Scenario.from_key(reference, KEY))
    evaluator(Scenario.from_key(reference, "A1:K1|A2:K2|A3:K3,K4,K5"))
    assert first is again and calls == [KEY, "A1:K1|A2:K2|A3:K3,K4,K5"]
    assert evaluator.requests == 3 and evaluator.distinct == 2


def test_unknown_evaluator_name_is_an_input_error(reference) -> None:
    """The message names the field and the choices."""
    with pytest.raises(MatecInputError, match="evaluator.*planner, relaxation, milp"):
        make_evaluator("oracle", reference)


@pytest.mark.skipif(not _available("matec.heuristics.planner"), reason="planner not built yet")
def test_planner_evaluator_gives_valid_schedules(reference) -> None:
    """The planner's schedule passes the validator, its objectives are the recomputed ones and
    they are no better than the relaxation bound."""
    evaluator = make_evaluator("planner", reference)
    scenario = Scenario.from_key(reference, KEY)
    evaluation = evaluator(scenario)
    assert evaluation.ok and evaluation.schedule is not None
    report = validate_schedule(evaluation.schedule, reference)
    assert report.ok, report.summary()
    assert report.objectives == evaluation.objectives
    bound = scenario_bound(reference, scenario).objectives
    assert all(b <= v for b, v in zip(bound.as_tuple(), report.objectives.as_tuple(), strict=True))
    assert evaluation.agv_times == tuple(float(report.agv_times[a]) for a in scenario.agv_ids)


@pytest.mark.skipif(not _available("matec.milp.solve"), reason="MILP solve layer not built yet")
def test_milp_evaluator_gives_valid_optimal_schedules(tiny) -> None:
    """The MILP's schedule passes the validator and matches its objectives."""
    evaluator = make_evaluator("milp", tiny)
    scenario = Scenario.from_key(tiny, "A1:K1,K3|A2:K2")
    evaluation = evaluator(scenario)
    assert evaluation.ok and evaluation.schedule is not None
    report = validate_schedule(evaluation.schedule, tiny)
    assert report.ok, report.summary()
    assert report.objectives == evaluation.objectives


@pytest.fixture(scope="module")
def tiny_milp(tiny):
    """One cached MILP evaluator for the tiny case, and the exact front of its 12 scenarios."""
    if not _available("matec.milp.solve"):
        pytest.skip("MILP solve layer not built yet")
    from assign_support import all_scenarios

    evaluator = make_evaluator("milp", tiny)
    scenarios = list(all_scenarios(tiny))
    assert len(scenarios) == 12
    points = np.array([evaluator(s).vector() for s in scenarios])
    for s in scenarios:
        schedule = evaluator(s).schedule
        assert schedule is not None and validate_schedule(schedule, tiny).ok
    return evaluator, {tuple(p) for p in points[nondominated_mask(points)]}


@pytest.mark.solver
@pytest.mark.parametrize("algorithm", ["nsga2", "alns"])
@pytest.mark.parametrize("variant", ["improved", "benchmark"])
def test_both_algorithms_find_the_exact_front_of_the_tiny_case(
    tiny, tiny_milp, algorithm: str, variant: str
) -> None:
    """With the MILP evaluator each algorithm's front is the exact front over all 12 scenarios
    (the evaluator's cache is shared, so no scenario is solved twice)."""
    from assign_support import front_of
    from matec.assign import run_alns, run_nsga2

    evaluator, expected = tiny_milp
    run = run_nsga2 if algorithm == "nsga2" else run_alns
    result = run(tiny, evaluator, "80evals", seed=1, variant=variant)
    assert front_of(result.points()) == expected
    for point in result.front:
        report = validate_schedule(point.schedule, tiny)
        assert report.ok and report.objectives == point.objectives


@pytest.mark.skipif(not _available("matec.heuristics.planner"), reason="planner not built yet")
def test_nsga2_with_the_planner_writes_valid_schedules(reference, tmp_path) -> None:
    """A short planner-evaluated run on the reference case: every front point has a schedule
    file that passes the validator, with the objectives of the front table."""
    import pandas as pd

    from matec.assign import run_nsga2
    from matec.schedule import load_schedule

    result = run_nsga2(reference, make_evaluator("planner", reference), "40evals", seed=1)
    assert result.front
    result.write(tmp_path)
    table = pd.read_csv(tmp_path / "front.csv")
    assert table["schedule"].notna().all() and len(table) == len(result.front)
    for row in table.itertuples():
        report = validate_schedule(load_schedule(tmp_path / row.schedule), reference)
        assert report.ok, report.summary()
        assert report.objectives.as_tuple() == (row.G1, row.G2, row.G3, row.G4)


def test_milp_evaluator_keeps_the_planner_schedule_at_a_time_limit(reference) -> None:
    """A MILP stopped by its time limit without a schedule never makes a scenario infeasible:
    the planner's validated schedule is kept, marked not proven."""
    from types import SimpleNamespace

    evaluator = make_evaluator("milp", reference)
    evaluator.inner._solve = lambda *a, **k: SimpleNamespace(
        status="time_limit", schedule=None, objectives=None
    )
    evaluation = evaluator(Scenario.from_key(reference, KEY))
    assert evaluation.ok and evaluation.status == "time_limit"
    assert "not proven" in evaluation.message and "planner" in evaluation.message
    report = validate_schedule(evaluation.schedule, reference)
    assert report.ok and report.objectives == evaluation.objectives


def test_cli_heuristic_milp_refuses_large_instances(capsys) -> None:
    """36 tasks: refused before any MILP, naming the planner evaluator."""
    from matec.cli import main

    assert (
        main(
            ["heuristic", "instances/paper-21x47-36t-5a.json", "--seed", "1", "--evaluator", "milp"]
        )
        == 1
    )
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--evaluator planner" in err
