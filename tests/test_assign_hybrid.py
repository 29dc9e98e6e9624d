"""The hybrid variant: relaxation seeds and repairs, validated schedules, reproducibility."""

from __future__ import annotations

import numpy as np
import pytest

from assign_support import front_of, relaxation_front
from conftest import INSTANCES
from matec.assign import make_evaluator, run_alns, run_nsga2
from matec.assign.operators import OperatorContext
from matec.assign.repair import RoutingRepair, relaxation_repairs, route_time
from matec.assign.seeding import (
    TIME_SHARES,
    WEIGHTINGS,
    SeedSettings,
    objective_weights,
    relaxation_seeds,
)
from matec.assign.variants import DEFAULT_VARIANT, Variant, mutation_operators
from matec.instance import Instance, load_instance
from matec.relaxation.bounds import scenario_bound
from matec.relaxation.enumerate import scenario_table
from matec.relaxation.vectorised import RelaxationCosts
from matec.scenario import Scenario
from matec.validator import validate_schedule

RUNS = {"nsga2": run_nsga2, "alns": run_alns}


@pytest.fixture(scope="module")
def warehouse() -> Instance:
    """The paper's 21x47 layout with 36 tasks and 5 AGVs (too many scenarios to enumerate)."""
    return load_instance(INSTANCES / "paper-21x47-36t-5a.json")


def assignment_bound_g1(instance: Instance) -> float:
    """A proven lower bound on the relaxation's G1 (and so on every schedule's): every task's fixed
    work plus a least-cost assignment of one predecessor (a depot or another pod) to every task and
    of the last task to every AGV's depot (any route structure is one such assignment)."""
    from ortools.graph.python import linear_sum_assignment

    costs = RelaxationCosts.from_instance(instance)
    m, n = costs.n_agvs, costs.n_tasks
    big = 10**7
    matrix = np.full((m + n, n + m), big, dtype=np.int64)
    matrix[:m, :n] = costs.depot_to_task
    matrix[m:, :n] = costs.task_to_task + big * np.eye(n, dtype=np.int64)
    matrix[m:, n:] = costs.task_to_depot.T
    solver = linear_sum_assignment.SimpleLinearSumAssignment()
    for i in range(m + n):
        for j in range(n + m):
            solver.add_arc_with_cost(i, j, int(matrix[i, j]))
    assert solver.solve() == solver.OPTIMAL
    p = instance.parameters
    return costs.loaded_seconds_total() + p.lift_time * n + solver.optimal_cost()


def _agv_time(instance: Instance, agv: str, tasks: tuple[str, ...]) -> int:
    others = tuple(a.id for a in instance.agvs if a.id != agv)
    scenario = Scenario((agv, *others), (tasks, *[() for _ in others]))
    return int(scenario_bound(instance, scenario).agvs[0].time)


def test_variant_vocabulary_is_the_cli_choice() -> None:
    """`matec heuristic --variant` offers exactly the Variant names, hybrid by default."""
    from matec.cli import build_parser

    parser = build_parser()
    action = next(
        a
        for a in parser._subparsers._group_actions[0].choices["heuristic"]._actions
        if a.dest == "variant"
    )
    assert [str(c) for c in action.choices] == ["improved", "benchmark", "hybrid"]
    assert action.default is DEFAULT_VARIANT
    with pytest.raises(ValueError, match="variant must be one of"):
        run_nsga2(
            load_instance(INSTANCES / "tiny-6x6-3t-2a.json"),
            None,
            "5evals",
            seed=1,
            variant="clever",
        )


def test_operator_tables_per_variant(reference) -> None:
    """Benchmark: random only; improved: guided (+ random in ALNS); hybrid adds the repairs."""
    costs = RelaxationCosts.from_instance(reference)
    assert set(mutation_operators(Variant.BENCHMARK, costs, False, with_random=True)) == {
        "random_swap",
        "random_insertion",
        "random_arrangement",
    }
    improved = mutation_operators(Variant.IMPROVED, None, False, with_random=False)
    assert set(improved) == {"guided_swap", "guided_insertion", "guided_arrangement"}
    hybrid = mutation_operators(Variant.HYBRID, costs, False, with_random=False)
    assert set(hybrid) == set(improved) | {"repair_balance", "repair_pair", "repair_order"}


def test_exact_seeds_are_the_relaxation_optima_of_each_weighting(reference) -> None:
    """On the reference case the seeds come from enumeration: the first is a scenario of least
    relaxation G1, and for every weighting its best scenario is among the seeds."""
    seeds = list(relaxation_seeds(reference))
    table = scenario_table(reference)
    by_key = table.set_index("key")
    keys = [Scenario(tuple(a.id for a in reference.agvs), s.sequences).key for s in seeds]
    assert len(set(keys)) == len(keys) == SeedSettings().exact_seeds
    assert {s.method for s in seeds} == {"enumeration"}
    assert by_key.loc[keys[0], "G1"] == table["G1"].min()
    costs = RelaxationCosts.from_instance(reference)
    values = table[["G1", "G2", "G3", "G4"]].to_numpy(float)
    chosen = by_key.loc[keys, ["G1", "G2", "G3", "G4"]].to_numpy(float)
    for emphasis in WEIGHTINGS.values():
        w = np.array(list(objective_weights(costs, emphasis).values()))
        assert (chosen @ w).min() == pytest.approx((values @ w).min())


def test_routing_seeds_span_total_time_and_makespan(warehouse) -> None:
    """Without enumeration the routing seeds include a low-G1 and a balanced (low-G2) scenario:
    the G1 seed's relaxation G1 is within 3 % of a proven assignment bound, the makespan seed's
    G2 is less than half the G1 seed's."""
    seeds = list(relaxation_seeds(warehouse))
    assert {s.method for s in seeds} == {"routing"} and len(seeds) >= 5
    agvs = tuple(a.id for a in warehouse.agvs)
    bounds = {
        s.weighting: scenario_bound(warehouse, Scenario(agvs, s.sequences)).objectives
        for s in seeds
    }
    proven = assignment_bound_g1(warehouse)
    seed_g1 = bounds["total_time"].G1
    assert seed_g1 <= 1.03 * proven
    assert bounds["makespan"].G2 < 0.5 * bounds["total_time"].G2


def test_repairs_keep_the_other_agvs_and_improve_the_pair(warehouse) -> None:
    """A repair rewrites only its AGVs, keeps their tasks, and does not worsen the relaxation
    objective it optimises (larger of two times for balance, the pair's total for pair)."""
    rng = np.random.default_rng(4)
    costs = RelaxationCosts.from_instance(warehouse)
    repairs = relaxation_repairs(costs, allow_idle=False)
    tasks = [k.id for k in warehouse.tasks]
    from matec.assign.chromosome import random_sequences

    for trial in range(4):
        sequences = random_sequences(tasks, len(warehouse.agvs), 1, rng)
        times = [
            float(_agv_time(warehouse, a.id, s))
            for a, s in zip(warehouse.agvs, sequences, strict=True)
        ]
        index = {t: i for i, t in enumerate(costs.task_ids)}
        assert times == [
            route_time(costs, v, [index[t] for t in s]) for v, s in enumerate(sequences)
        ]
        context = OperatorContext({k: warehouse.aisle_of(k) for k in tasks}, times)
        for name in ("repair_balance", "repair_pair"):
            repaired = repairs[name](sequences, context, np.random.default_rng(trial))
            assert repaired is not None, name
            changed = [i for i in range(len(sequences)) if repaired[i] != sequences[i]]
            assert 1 <= len(changed) <= 2
            assert int(np.argmax(times)) in changed
            assert sorted(t for i in changed for t in repaired[i]) == sorted(
                t for i in changed for t in sequences[i]
            )
            before = [_agv_time(warehouse, warehouse.agvs[i].id, sequences[i]) for i in changed]
            after = [_agv_time(warehouse, warehouse.agvs[i].id, repaired[i]) for i in changed]
            if name == "repair_balance":  # waits are 0 here: the relaxation's own times
                assert max(after) <= max(before)
            else:
                assert sum(after) <= sum(before)


def test_order_repair_returns_none_when_the_tour_is_already_best(reference) -> None:
    """One AGV with one task: nothing to reorder."""
    costs = RelaxationCosts.from_instance(reference)
    repair = RoutingRepair(costs, "order", {"G1": 1.0}, allow_idle=False)
    context = OperatorContext(
        {k.id: reference.aisle_of(k.id) for k in reference.tasks}, (100.0, 1.0, 1.0)
    )
    assert repair((("K1",), ("K2", "K3"), ("K4", "K5")), context, np.random.default_rng(0)) is None


@pytest.mark.parametrize("algorithm", sorted(RUNS))
def test_hybrid_starts_from_the_relaxation_seeds(warehouse, algorithm: str) -> None:
    """Every seed is evaluated first (by the planner), so after a few more evaluations the front
    holds a point of total time within 3 % of the relaxation's G1 seed and a balanced point; the
    paper's variant from random starts is far from both at the same budget. Every front point
    has a schedule that the validator accepts with the front's objectives."""
    fronts, seeds = {}, []
    for variant in ("hybrid", "improved"):
        evaluator = make_evaluator("planner", warehouse)
        result = RUNS[algorithm](
            warehouse, evaluator, "15evals", seed=3, variant=variant, replan=True
        )
        fronts[variant] = result.points()
        seeds += result.stats["seeds"]
        # the chain's points are the promoting planner's, the seeds' the plain one's
        assert all(
            s["key"] in evaluator.cache for s in result.stats["seeds"] if s["method"] != "chain"
        )
        if variant == "hybrid":  # the makespan phase: re-planned members never worse in G2
            replanned = result.stats["makespan"]["replanned"]
            assert replanned and all(r["promoted_G2"] <= r["G2"] for r in replanned)
            # its last step (replan=True): the front's ends re-planned, never worse on target
            passes = result.stats["makespan"]["replan"]["passes"]
            assert {p["target"] for p in passes} <= {"G1", "G2"} and passes
            for p in passes:
                first = 0 if p["target"] == "G1" else 1
                key = [(v[first], v[1 - first]) for v in (p["after"], p["before"])]
                assert key[0] <= key[1]
        else:
            assert result.stats["makespan"] is None
        for evaluation in result.front:
            report = validate_schedule(evaluation.schedule, warehouse)
            assert report.ok, report.summary()
            assert report.objectives.as_tuple() == evaluation.objectives.as_tuple()
    assert [s["weighting"] for s in seeds][:2] == ["total_time", "makespan"]
    bound_g1 = scenario_bound(warehouse, Scenario.from_key(warehouse, seeds[0]["key"])).objectives
    hybrid, paper = fronts["hybrid"], fronts["improved"]
    assert hybrid[:, 0].min() <= 1.03 * bound_g1.G1
    assert hybrid[:, 0].min() < 0.9 * paper[:, 0].min()
    assert hybrid[:, 1].min() < 0.5 * hybrid[np.argmin(hybrid[:, 0]), 1]  # balanced points too
    assert hybrid[:, 1].min() < paper[:, 1].min()


@pytest.mark.parametrize("algorithm", sorted(RUNS))
def test_hybrid_is_reproducible_with_a_seed(reference, algorithm: str) -> None:
    """Same seed and evaluation budget: the same scenarios evaluated in the same order, the same
    exact polish solves (the last 10 % of the budget) with the same results, the same front."""
    orders = []
    for _ in range(2):
        evaluator = make_evaluator("planner", reference)
        result = RUNS[algorithm](reference, evaluator, "80evals", seed=5, variant="hybrid")
        orders.append(
            (list(evaluator.cache), result.stats["polish"]["solved"], result.points().tolist())
        )
    assert len(orders[0][1]) == 8
    assert orders[0] == orders[1]


@pytest.mark.parametrize("algorithm", sorted(RUNS))
def test_hybrid_finds_the_relaxation_front_quickly(reference, algorithm: str) -> None:
    """With the relaxation evaluator the hybrid front is the exact relaxation front of all 720
    scenarios after 100 evaluations (the paper's variants need about 1500)."""
    result = RUNS[algorithm](
        reference, make_evaluator("relaxation", reference), "100evals", seed=1, variant="hybrid"
    )
    assert front_of(result.points()) == relaxation_front(reference)


@pytest.mark.slow
@pytest.mark.parametrize("algorithm", sorted(RUNS))
def test_hybrid_finds_every_exact_vector_of_the_reference_case(reference, algorithm: str) -> None:
    """The exact front (bound-and-prune with the MILP, ~15 s) has 4 vectors; with the planner as
    evaluator the hybrid front contains all of them within 300 evaluations, for several seeds."""
    from matec.validate import exact_front

    exact = {tuple(p) for p in exact_front(reference).points}
    assert len(exact) == 4
    for seed in (1, 2, 3):
        result = RUNS[algorithm](
            reference, make_evaluator("planner", reference), "300evals", seed=seed, variant="hybrid"
        )
        assert exact <= front_of(result.points()), seed


def test_seed_settings_check_themselves_and_share_a_time_budget() -> None:
    """Bad settings are refused; under a 80 s budget each of the weightings' descents gets at most
    half the budget split evenly, under an evaluation budget the safety limit; the seeds' and
    the makespan chain's shares leave the rest of a time budget to the search."""
    with pytest.raises(ValueError):
        SeedSettings(per_weighting=0)
    with pytest.raises(ValueError):
        SeedSettings(budget_share=1.5)
    with pytest.raises(ValueError, match="chain_share"):
        SeedSettings(chain_share=1.0)
    assert SeedSettings().budget_share + SeedSettings().chain_share < 1
    settings = SeedSettings(time_limit=15.0)
    assert settings.descent_seconds(None) == 15.0
    assert settings.descent_seconds(80.0) == pytest.approx(40.0 / len(WEIGHTINGS))
    assert settings.descent_seconds(10_000.0) == 15.0
    total = sum(TIME_SHARES.values())
    assert settings.descent_seconds(80.0, "makespan") == pytest.approx(2 * 40.0 / total)
    assert settings.descent_seconds(80.0, "energy") == pytest.approx(40.0 / total)
    assert sum(settings.descent_seconds(80.0, w) for w in WEIGHTINGS) == pytest.approx(40.0)


def test_hybrid_alns_ends_where_no_operator_applies(tiny) -> None:
    """One AGV with one task: no operator or repair applies; the search still spends its budget
    and stops (restarts evaluate a scenario instead of looping over the archive)."""
    from dataclasses import replace

    single = replace(tiny, agvs=tiny.agvs[:1], tasks=tiny.tasks[:1])
    result = run_alns(
        single, make_evaluator("relaxation", single), "20evals", seed=1, variant="hybrid"
    )
    assert result.evaluations == 20 and len(result.front) == 1


def test_balance_repair_counts_the_waits_the_evaluator_saw(warehouse) -> None:
    """When the evaluator reports one AGV far slower than its relaxation time (waits), balancing
    it against the fastest moves tasks away from it although its relaxation time is not the
    larger: the larger of (relaxation time + waits) goes down."""
    costs = RelaxationCosts.from_instance(warehouse)
    repair = relaxation_repairs(costs, allow_idle=False)["repair_balance"]
    tasks = [k.id for k in warehouse.tasks]
    sequences = (
        tuple(tasks[:8]),
        tuple(tasks[8:17]),
        tuple(tasks[17:24]),
        tuple(tasks[24:30]),
        tuple(tasks[30:]),
    )
    index = {t: i for i, t in enumerate(costs.task_ids)}
    relax = [route_time(costs, v, [index[t] for t in s]) for v, s in enumerate(sequences)]
    waits = [0, 0, 0, 0, 0]
    waits[0] = 400
    fastest = int(np.argmin(relax))
    context = OperatorContext(
        {k: warehouse.aisle_of(k) for k in tasks},
        [r + w for r, w in zip(relax, waits, strict=True)],
    )
    repaired = repair(sequences, context, np.random.default_rng(0))
    assert repaired is not None and len(repaired[0]) < len(sequences[0])
    after = [route_time(costs, v, [index[t] for t in repaired[v]]) + waits[v] for v in (0, fastest)]
    assert max(after) < max(context.agv_times[0], context.agv_times[fastest])


def test_docs_hybrid_table_is_regenerated_from_the_csv() -> None:
    """docs/assignment.md's hybrid-vs-paper tables are exactly what `bench_assignment.py --report`
    prints from the CSV files in docs/data (so every number there comes from a file in the repo),
    and the exact-vector table's 'found' column matches docs/data/bench_assignment_exact.csv."""
    import importlib.util

    import pandas as pd

    from conftest import ROOT

    spec = importlib.util.spec_from_file_location(
        "bench_assignment", ROOT / "scripts" / "bench_assignment.py"
    )
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    data = ROOT / "docs" / "data"
    for runs_name in (
        "bench_assignment_runs.csv",
        "bench_assignment_120s_runs.csv",
        "bench_assignment_60s_runs.csv",
        "bench_assignment_120s_makespan_runs.csv",
        "bench_assignment_120s_chain_runs.csv",
        "bench_assignment_120s_chain1_runs.csv",
        "bench_assignment_table14_runs.csv",
    ):
        runs = pd.read_csv(data / runs_name)
        coverage = pd.read_csv(data / runs_name.replace("runs", "coverage"))
        tables = bench.markdown_tables(runs, coverage).strip()
        assert tables in (ROOT / "docs" / "assignment.md").read_text(encoding="utf-8"), runs_name
    exact = pd.read_csv(data / "bench_assignment_exact.csv")
    assert (exact["found"] == exact["exact_vectors"]).all() and exact["proven"].all()
    assert (exact["evaluations"] <= 300).all() and exact["instance"].nunique() == 5
