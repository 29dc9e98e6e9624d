"""The hybrid variant's exact polish: MILP solves of the search's scenarios on small instances."""

from __future__ import annotations

import re

import numpy as np
import pytest

from assign_support import front_of
from matec.assign import Budget, make_evaluator, run_alns, run_nsga2
from matec.assign.front import SearchRun
from matec.assign.polish import ExactPolish, PolishSettings, outside_margin
from matec.assign.variants import Variant
from matec.instance import Instance
from matec.layouts import layout_instance, paper_layout
from matec.relaxation.bounds import scenario_bound
from matec.scenario import Scenario
from matec.validator import validate_schedule

RUNS = {"nsga2": run_nsga2, "alns": run_alns}
#: A scenario of the 6-task subset whose lexicographic optimum (479, 170, 178.6 kJ, 62.6 kJ) is an
#: exact front vector that the planner misses (it routes the scenario at G1 = 495).
MISSED_BY_PLANNER = "A1:K3,K5|A2:K4,K1|A3:K6,K2"


@pytest.fixture(scope="module")
def six_tasks() -> Instance:
    """The paper's 21x47 layout, 6 tasks and 3 AGVs (the layout generator, seed 1)."""
    return layout_instance(paper_layout(), name="paper-21x47-6t-3a-s1", n_tasks=6, n_agvs=3, seed=1)


def test_outside_margin_says_whether_a_bound_is_weakly_dominated() -> None:
    """Positive outside the archive's dominated region, <= 0 inside or on it, inf for no archive."""
    archive = np.array([[10.0, 5.0, 1.0, 1.0], [6.0, 8.0, 1.0, 1.0]])
    assert outside_margin(np.array([11.0, 6.0, 2.0, 2.0]), archive) < 0  # dominated by the first
    assert outside_margin(np.array([10.0, 5.0, 1.0, 1.0]), archive) == 0  # equal: nothing to add
    inside = outside_margin(np.array([8.0, 6.0, 1.0, 1.0]), archive)
    assert inside == pytest.approx(min(2 / 8, 2 / 6))  # 2/8: the first's G1, 2/6: the second's G2
    assert outside_margin(np.ones(4), np.zeros((0, 4))) == np.inf
    with pytest.raises(ValueError):
        PolishSettings(share=1.0)


def test_polish_finds_the_optimum_the_planner_misses(six_tasks) -> None:
    """One scenario the planner routes at G1 = 495: the polish solves it (one budget unit), and the
    archive gains the MILP's validated schedule with the exact vector; a scenario whose bound the
    archive dominates is pruned without a solve."""
    planner = make_evaluator("planner", six_tasks)
    search = SearchRun(six_tasks, planner, Budget.parse("10evals"), reserve=0.5)
    planned = search.evaluate(Scenario.from_key(six_tasks, MISSED_BY_PLANNER).sequences)
    assert planned.objectives.G1 == 495
    dominated = "A1:K1,K2,K3,K4|A2:K5|A3:K6"
    bound = scenario_bound(six_tasks, Scenario.from_key(six_tasks, dominated)).objectives
    assert bound.G1 > 495 and bound.G2 > planned.objectives.G2 and bound.G3 > planned.objectives.G3
    assert bound.G4 > planned.objectives.G4  # so the planned point weakly dominates the bound
    search.evaluate(Scenario.from_key(six_tasks, dominated).sequences)
    stats = ExactPolish(six_tasks).run(search, planner)
    assert [s["key"] for s in stats["solved"]] == [MISSED_BY_PLANNER]
    assert stats["solved"][0]["vector"] == [479.0, 170.0, 178600.0, 62600.0]
    assert stats["solved"][0]["status"] == "optimal" and stats["pruned"] >= 1
    assert search.spent == 3 and stats["unspent"] == 7
    polished = [e for e in search.archive.items() if e.status == "optimal"]
    assert len(polished) == 1
    report = validate_schedule(polished[0].schedule, six_tasks)
    assert report.ok and report.objectives.as_tuple() == polished[0].objectives.as_tuple()


def test_polish_stays_inside_the_budget_and_off_where_it_does_not_apply(reference) -> None:
    """Reference case, 40 evaluations: 36 for the search, at most 4 MILP solves in the reserve,
    never more evaluations than the budget; each solve is one evaluation. Off for the relaxation
    evaluator, for the paper's variants and above the task limit."""
    planner = make_evaluator("planner", reference)
    result = run_nsga2(reference, planner, "40evals", seed=2, variant="hybrid")
    polish = result.stats["polish"]
    assert 1 <= len(polish["solved"]) <= 4 and result.evaluations <= 40
    assert [s["after"] for s in polish["solved"]] == list(range(37, 37 + len(polish["solved"])))
    assert result.distinct == planner.distinct + len(polish["solved"])
    for evaluation in result.front:
        report = validate_schedule(evaluation.schedule, reference)
        assert report.ok and report.objectives.as_tuple() == evaluation.objectives.as_tuple()
    for evaluator, variant in (("relaxation", "hybrid"), ("planner", "improved")):
        other = run_nsga2(
            reference, make_evaluator(evaluator, reference), "25evals", seed=2, variant=variant
        )
        assert other.stats["polish"] is None and other.evaluations == 25
    off = PolishSettings(max_tasks=4)
    planner = make_evaluator("planner", reference)
    assert not off.applies(reference, planner, Variant.HYBRID)
    assert PolishSettings().applies(reference, planner, Variant.HYBRID)
    assert not PolishSettings().applies(reference, planner, Variant.IMPROVED)


@pytest.mark.slow
@pytest.mark.parametrize("algorithm", sorted(RUNS))
def test_hybrid_finds_all_seven_exact_vectors_of_the_six_task_subset(six_tasks, algorithm) -> None:
    """The exact front of the 21x47 6-task / 3-AGV subset (bound-and-prune with the MILP) has 7
    vectors, one of which no planner route reaches; with the exact polish the hybrid front holds
    all 7 within 300 evaluations (about 1 min per run)."""
    from matec.validate import exact_front

    front = exact_front(six_tasks)
    exact = {tuple(p) for p in front.points}
    assert front.proven and len(exact) == 7
    assert (479.0, 170.0, 178600.0, 62600.0) in exact
    result = RUNS[algorithm](
        six_tasks, make_evaluator("planner", six_tasks), "300evals", seed=1, variant="hybrid"
    )
    assert result.evaluations <= 300
    assert exact <= front_of(result.points())
    for evaluation in result.front:
        report = validate_schedule(evaluation.schedule, six_tasks)
        assert report.ok and report.objectives.as_tuple() == evaluation.objectives.as_tuple()


def test_cli_says_what_the_polish_costs_and_can_skip_it(capsys) -> None:
    """`matec heuristic` (hybrid by default) states the polish's worst case before the search and
    its solves after it; `--no-polish` runs the search alone on the whole budget."""
    from conftest import INSTANCES
    from matec.cli import main

    path = str(INSTANCES / "paper-10x10-5t-3a.json")
    assert main(["heuristic", path, "--seed", "1", "--budget", "30evals", "--quiet"]) == 0
    captured = capsys.readouterr()
    assert "exact polish: up to 3 MILP solves x 4 levels x 10 s" in captured.err
    spent = int(re.search(r"after (\d+) evaluations", captured.out).group(1))
    assert 27 <= spent <= 30  # 27 for the search, up to 3 for the polish
    assert "MILP solve(s) of the scenarios found" in captured.out
    argv = ["heuristic", path, "--seed", "1", "--budget", "30evals", "--quiet", "--no-polish"]
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert "polish" not in captured.err + captured.out and "after 30 evaluations" in captured.out


def test_milp_time_limit_is_the_polish_solves_limit(capsys) -> None:
    """`--milp-time-limit` sets each polish solver call's limit too (it was ignored: the polish
    kept 10 s whatever the option said)."""
    from conftest import INSTANCES
    from matec.cli import main

    path = str(INSTANCES / "paper-10x10-5t-3a.json")
    argv = ["heuristic", path, "--seed", "1", "--budget", "20evals", "--quiet"]
    assert main([*argv, "--milp-time-limit", "0.5"]) == 0
    assert "exact polish: up to 2 MILP solves x 4 levels x 0.5 s" in capsys.readouterr().err


class _StopAfter:
    """An evaluator that behaves like ``inner`` until its ``calls``-th call, where Ctrl-C
    arrives (a KeyboardInterrupt inside the evaluation, as from the terminal)."""

    def __init__(self, inner, calls: int) -> None:  # noqa: ANN001 - a CachedEvaluator
        self.inner, self.calls = inner, calls

    def __getattr__(self, name: str):  # noqa: ANN204 - delegation
        return getattr(self.inner, name)

    def __call__(self, scenario):  # noqa: ANN001, ANN204
        self.calls -= 1
        if self.calls == 0:
            raise KeyboardInterrupt
        return self.inner(scenario)


@pytest.mark.parametrize("algorithm", ["nsga2", "alns"])
def test_ctrl_c_keeps_the_front_found_so_far(algorithm, tmp_path, monkeypatch, capsys) -> None:
    """Ctrl-C in `matec heuristic --out DIR`: the front found so far is printed and written
    (valid schedules, run.json says interrupted), exit 130 (the run used to end with nothing
    written, though it said results written so far were kept)."""
    import json

    import matec.assign
    from conftest import INSTANCES
    from matec.cli import main
    from matec.instance import load_instance
    from matec.schedule import load_schedule

    made = matec.assign.make_evaluator
    monkeypatch.setattr(
        matec.assign, "make_evaluator", lambda *a, **k: _StopAfter(made(*a, **k), 25)
    )
    path = INSTANCES / "paper-10x10-5t-3a.json"
    out = tmp_path / "run"
    argv = ["heuristic", str(path), "--seed", "1", "--algorithm", algorithm, "--quiet"]
    assert main([*argv, "--budget", "200evals", "--out", str(out)]) == 130
    captured = capsys.readouterr()
    assert "after 24 evaluations" in captured.out and "interrupted" in captured.err
    run = json.loads((out / "run.json").read_text())
    assert run["evaluations"] == 24 and run["stats"]["interrupted"] is True
    schedules = sorted(out.glob("front-*.json"))
    assert schedules and len(schedules) == len((out / "front.csv").read_text().splitlines()) - 1
    instance = load_instance(path)
    for schedule in schedules:
        assert validate_schedule(load_schedule(schedule), instance).ok


def test_the_stated_worst_case_counts_each_scenario_once(tiny) -> None:
    """A billion-evaluation budget on 12 scenarios polishes (or MILP-evaluates) at most 12
    scenarios: the warnings said 100,000,000 solves, 'worst case 66666667 min'."""
    from matec.commands.heuristic import check_milp_work

    budget = Budget.parse("1000000000evals")
    assert PolishSettings().work(budget, 12).startswith("up to 12 MILP solves x 4 levels x 10 s")
    assert "(worst case 8 min" in PolishSettings().work(budget, 12)
    work = check_milp_work(tiny, "tiny.json", 10**9, 10.0)
    assert work == "worst case 12 evaluations x 4 levels x 10 s = 8 min"


def test_a_budget_spent_before_any_evaluation_says_so(capsys) -> None:
    """No evaluation in a 1 ms budget: said as such, not 'every evaluation failed', and an
    empty front is no answer (exit 1; it was exit 0)."""
    from conftest import INSTANCES
    from matec.cli import main

    path = str(INSTANCES / "tiny-6x6-3t-2a.json")
    assert main(["heuristic", path, "--seed", "1", "--budget", "0.001s", "--quiet"]) == 1
    captured = capsys.readouterr()
    assert "after 0 evaluations" in captured.out
    assert "no evaluation within the budget 0.001s" in captured.out
    assert "failed" not in captured.out
    assert captured.err.strip().splitlines()[-1].startswith("matec: --budget: no evaluation")
