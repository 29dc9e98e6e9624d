"""The lower-bound set: hand-computed values, never above an exact front or a planned schedule."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from conftest import INSTANCES
from matec.bounds import BoundMethod, BoundStatus, certified_gap, lower_bound_set
from matec.bounds.arcs import ArcCosts
from matec.bounds.makespan import capacity_bound, single_task_bound, station_windows
from matec.bounds.routing import routing_bound
from matec.cli import main
from matec.heuristics.planner import plan
from matec.instance import Instance, instance_from_dict, load_instance
from matec.relaxation.capacity import StationCosts
from matec.scenario import Scenario
from matec.validator import validate_schedule

G = ["G1", "G2", "G3", "G4"]


def two_agvs_one_station(**parameters: object) -> Instance:
    """Row 0: pod K1, depot A1, free, W1, free, depot A2, pod K2; row 1 free floor.

    Each AGV alone: 1 m to its pod, lift 3, 3 m to W1, 8, 3 m back, release 3, 1 m home = 22 s.
    """
    return instance_from_dict(
        {
            "format": "matec-instance/1",
            "name": "one-station",
            "grid": ["P..W..P", "......."],
            "workstations": [{"id": "W1", "cell": [3, 0]}],
            "agvs": [{"id": "A1", "start": [1, 0]}, {"id": "A2", "start": [5, 0]}],
            "tasks": [{"id": "K1", "pod": [0, 0]}, {"id": "K2", "pod": [6, 0]}],
            "parameters": parameters,
        }
    )


def test_hand_computed_bounds_of_two_tasks():
    """Routing: 22 + 22 = 44 s (both AGVs need a task). Capacity: the first dwell starts at 7
    (1 m + 3 s + 3 m) and its AGV finishes 15 s later (8 + 3 + 3 + 1); the second dwell starts
    >= 9 s after the first, so G2 >= 7 + 9 + 15 = 31. Single task: 22. Enumerating both
    scenarios with the capacity relaxation: G1 >= 22 + 31 = 53, G3 >= 2 x 9500 + 9 x 200."""
    instance = two_agvs_one_station()
    arcs = ArcCosts.from_instance(instance)
    routed = routing_bound(arcs)
    assert routed.value == 44 and routed.proven_optimal and routed.routes == ((0,), (1,))
    stations = StationCosts.from_instance(instance)
    windows = station_windows(arcs, stations.pod_to_station, stations.station_to_pod)
    assert list(windows.earliest_start) == [7] and list(windows.least_after) == [15]
    assert capacity_bound(windows, 2) == 31 and capacity_bound(windows, 3) == 40
    assert single_task_bound(arcs, 1.0, 0.0) == 22
    assert single_task_bound(arcs, 0.0, 1.0) == 5 * 200 + 17 * 500  # 5 s unloaded, 17 loaded
    bounds = lower_bound_set(instance)
    assert tuple(bounds.ideal_point) == (53, 31, 2 * 9500 + 9 * 200, 9500 + 9 * 200)
    assert bounds.ideal["G2"].method == BoundMethod.CAPACITY or bounds.ideal["G2"].value == 31
    assert bounds.proven


def test_routing_cuts_close_cycles_and_foreign_depots(reference):
    """Without cuts the assignment may close task cycles or end at another depot; with them the
    optimum is a scenario whose relaxation G1 is the bound and no enumerated scenario is lower."""
    from matec.relaxation.enumerate import scenario_table

    arcs = ArcCosts.from_instance(reference)
    routed = routing_bound(arcs)
    assert routed.proven_optimal
    scenario = Scenario(
        arcs.costs.agv_ids, tuple(tuple(arcs.costs.task_ids[k] for k in r) for r in routed.routes)
    )
    from matec.relaxation.bounds import scenario_bound

    assert routed.value == scenario_bound(reference, scenario).objectives.G1
    assert scenario_table(reference)["G1"].min() == routed.value


def test_routing_bound_of_a_21x47_subset_equals_the_enumerated_minimum():
    """7 tasks / 3 AGVs of the 36-task set: 181,440 scenarios, the MILP finds their minimum."""
    from matec.relaxation.enumerate import scenario_table

    instance = subset(load_instance(INSTANCES / "paper-21x47-36t-5a.json"), 7, 3)
    routed = routing_bound(ArcCosts.from_instance(instance))
    table = scenario_table(instance)
    assert routed.proven_optimal and routed.value == table["G1"].min()


def subset(instance: Instance, n_tasks: int, n_agvs: int) -> Instance:
    """The first tasks and AGVs of an instance (the 21x47 task draws are nested)."""
    return replace(
        instance,
        name=f"{instance.name}-{n_tasks}t-{n_agvs}a",
        tasks=instance.tasks[:n_tasks],
        agvs=instance.agvs[:n_agvs],
    )


def exact_points(instance: Instance, mode: str = "lex") -> np.ndarray:
    """Achievable G1..G4 points: the exact front (MILP, bound-and-prune)."""
    from matec.validate import exact_front

    return exact_front(instance, mode=mode).points


def assert_below(bounds, points: np.ndarray) -> None:
    """Every bound (ideal and weighted) <= the least weighted value over the points."""
    table = bounds.table()
    weights = table[[f"w_{g}" for g in G]].to_numpy()
    least = (points @ weights.T).min(axis=0)
    slack = 1e-9 * np.maximum(1.0, least)
    bad = table[table["bound"].to_numpy() > least + slack]
    assert bad.empty, bad.assign(least=least[bad.index])
    for candidate in bounds.candidates:  # the losers too: large instances rely on them
        least_here = min(candidate.weighted(p) for p in points)
        assert candidate.value <= least_here + 1e-9 * max(1.0, least_here), candidate


@pytest.mark.solver
def test_bounds_below_the_exact_fronts_of_tiny_and_the_reference(tiny, reference):
    """About 6 s: both lexicographic exact fronts (MILP), every bound of both sets below them,
    and the reference's G1 bound equals its optimum (198 s)."""
    for instance in (tiny, reference):
        points = exact_points(instance)
        bounds = lower_bound_set(instance)
        assert_below(bounds, points)
        gap = certified_gap(points, bounds)
        assert gap.largest_width >= 0 and all(v >= 0 for v in gap.ideal_widths.values())
    assert bounds.ideal["G1"].value == points[:, 0].min() == 198


@pytest.mark.solver
@pytest.mark.parametrize(
    "changes",
    [
        {"energy_model": "per_metre"},
        {"return_to_depot": False},
        {"allow_idle_agvs": True, "energy_model": "per_metre"},
    ],
)
def test_bounds_below_the_exact_front_of_tiny_variants(tiny, changes):
    """The other energy model, no return to the depot, idle AGVs: a few seconds each."""
    instance = tiny.with_parameters(**changes)
    bounds = lower_bound_set(instance)
    assert_below(bounds, exact_points(instance))
    assert bounds.proven


@pytest.mark.solver
def test_bounds_below_the_exact_front_of_a_21x47_subset():
    """5 tasks / 2 AGVs of the 36-task set (a few seconds of MILP)."""
    instance = subset(load_instance(INSTANCES / "paper-21x47-36t-5a.json"), 5, 2)
    assert_below(lower_bound_set(instance), exact_points(instance))


@pytest.mark.slow
@pytest.mark.timeout(1800)  # 8 tasks / 3 AGVs: about 2 minutes alone, 5+ on a busy machine
@pytest.mark.parametrize("n_tasks,n_agvs", [(6, 2), (7, 3), (8, 3)])
def test_bounds_below_exact_fronts_of_larger_21x47_subsets(n_tasks, n_agvs):
    """6-8 tasks: minutes of MILP each (846,720 scenarios at 8 tasks / 3 AGVs)."""
    instance = subset(load_instance(INSTANCES / "paper-21x47-36t-5a.json"), n_tasks, n_agvs)
    assert_below(lower_bound_set(instance), exact_points(instance))


@pytest.mark.slow
@pytest.mark.solver
def test_bounds_below_the_whole_exact_front_of_tiny(tiny):
    """The exact front of the whole problem (each scenario's own front): for w >= 0 the least
    w·z over it is the true optimum of w·z, so every weighted bound is checked at its target."""
    assert_below(lower_bound_set(tiny), exact_points(tiny, mode="front"))


def planned_points(instance: Instance, scenarios: list[Scenario]) -> np.ndarray:
    """G1..G4 of the planner's schedules, each validated and recomputed by the validator."""
    rows = []
    for scenario in scenarios:
        result = plan(instance, scenario)
        assert result.ok and result.schedule is not None, result.message
        report = validate_schedule(result.schedule, instance)
        assert report.ok, report
        rows.append(report.objectives.as_tuple())
    return np.array(rows, dtype=float)


def random_scenarios(instance: Instance, count: int, seed: int) -> list[Scenario]:
    """Uniform random scenarios (the heuristics' initialisation)."""
    from matec.assign.chromosome import random_sequences

    rng = np.random.default_rng(seed)
    ids = [k.id for k in instance.tasks]
    return [
        Scenario.from_lists(instance, random_sequences(ids, len(instance.agvs), 1, rng))
        for _ in range(count)
    ]


def routing_scenario(instance: Instance) -> Scenario:
    """The routing relaxation's optimal scenario (its G1 is the bound)."""
    arcs = ArcCosts.from_instance(instance)
    routed = routing_bound(arcs, time_limit=60)
    assert routed.routes is not None
    return Scenario(
        arcs.costs.agv_ids, tuple(tuple(arcs.costs.task_ids[k] for k in r) for r in routed.routes)
    )


def test_bounds_below_planned_schedules_on_the_36_task_set():
    """About 10 s: 10 random scenarios and the relaxation's own optimum, planned and validated;
    the planned G1 of the optimum is within 3 % of the bound."""
    instance = load_instance(INSTANCES / "paper-21x47-36t-5a.json")
    bounds = lower_bound_set(instance, time_limit=20)
    points = planned_points(
        instance, [routing_scenario(instance), *random_scenarios(instance, 10, seed=3)]
    )
    assert_below(bounds, points)
    assert points[0, 0] <= 1.03 * bounds.ideal["G1"].value


@pytest.mark.slow
@pytest.mark.parametrize(
    "name", [f"paper-21x47-{n}t-{m}a" for n in (36, 72, 100) for m in (5, 8, 10)]
)
def test_bounds_below_50_planned_schedules(name):
    """All nine 21x47 sets: 50 random scenarios each, planned and validated."""
    instance = load_instance(INSTANCES / f"{name}.json")
    bounds = lower_bound_set(instance, time_limit=30)
    assert_below(bounds, planned_points(instance, random_scenarios(instance, 50, seed=11)))


def test_a_time_limit_gives_a_dual_bound_marked_as_such():
    """A very short limit on the 100-task set: still a bound (<= the proven one), not optimal."""
    instance = load_instance(INSTANCES / "paper-21x47-100t-10a.json")
    quick = routing_bound(ArcCosts.from_instance(instance), time_limit=0.5)
    assert not quick.proven_optimal and quick.routes is None
    assert 0 < quick.value <= 5152  # the proven optimum (docs/bounds.md)


def test_cli_bound_writes_json_and_csv(tmp_path, capsys):
    """`matec bound` prints the table and writes both files; a bad time limit is refused."""
    out = tmp_path / "b"
    assert main(["bound", str(INSTANCES / "tiny-6x6-3t-2a.json"), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "ideal point" in text and "G1-G2" in text
    data = json.loads((out / "bounds.json").read_text())
    assert data["format"] == "matec-bounds/1" and data["proven"] is True
    assert data["ideal"]["G1"]["status"] == BoundStatus.OPTIMAL
    assert (out / "bounds.csv").read_text().startswith("kind,")
    with pytest.raises(SystemExit) as exc:  # refused by the parser: a usage error
        main(
            [
                "bound",
                str(INSTANCES / "tiny-6x6-3t-2a.json"),
                "--time-limit",
                "nan",
                "--out",
                str(out),
            ]
        )
    assert exc.value.code == 2 and "--time-limit" in capsys.readouterr().err


def test_validate_against_the_bounds_writes_gaps_and_the_plot(tmp_path, capsys):
    """`matec validate` on the 36-task set (about 10 s) compares with the bounds by itself (auto)
    and says why: every heuristic front gets certified gaps >= 0 per objective and over the
    grid, the files and the PNG exist."""
    out = tmp_path / "v"
    code = main(
        [
            "validate",
            str(INSTANCES / "paper-21x47-36t-5a.json"),
            "--algorithm",
            "nsga2",
            "--variant",
            "improved",
            "--budget",
            "20evals",
            "--bound-time-limit",
            "20",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    text = capsys.readouterr().out
    assert "lower-bound set" in text and "nsga2-improved" in text
    assert "1.9e+46 scenarios, too many for the exact front (at most 1,000,000" in text
    import pandas as pd

    table = pd.read_csv(out / "validation.csv")
    assert list(table["front"]) == ["nsga2-improved"]
    assert (table[[f"gap_{g}" for g in G]] >= 0).all(axis=None)
    assert table["largest_weighted_gap"].iloc[0] >= table["gap_G1"].iloc[0] - 1e-12
    gaps = pd.read_csv(out / "certified_gaps.csv")
    assert (gaps["best"] >= gaps["bound"] - 1e-9).all()
    assert (out / "fronts.png").stat().st_size > 10_000 and (out / "bounds.json").exists()


def test_validate_auto_picks_the_bounds_beyond_the_exact_limit():
    """The 36-task set has far more scenarios than the exact front can take; the reference not."""
    from matec.validate import exact_front_affordable

    assert not exact_front_affordable(load_instance(INSTANCES / "paper-21x47-36t-5a.json"))
    assert exact_front_affordable(load_instance(INSTANCES / "paper-10x10-5t-3a.json"))


def test_the_experiments_table_is_the_one_generated_from_the_committed_csv():
    """docs/experiments.md's certified-gap table equals scripts/bench_bounds.py's rendering of
    docs/data/bounds_bench.csv, every best known value is >= its bound, and the G1 bounds are the
    proven routing optima."""
    import importlib.util

    import pandas as pd

    root = INSTANCES.parent
    spec = importlib.util.spec_from_file_location(
        "bench_bounds", root / "scripts" / "bench_bounds.py"
    )
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    frame = pd.read_csv(root / "docs" / "data" / "bounds_bench.csv")
    doc = (root / "docs" / "experiments.md").read_text(encoding="utf-8")
    section = doc.split(bench.BEGIN, 1)[1].split(bench.END, 1)[0]
    assert section.strip() == bench.markdown(frame).strip()
    assert (frame["best_known"] >= frame["bound"]).all()
    g1 = frame[frame["objective"] == "G1"]
    assert (g1["method"] == "routing_relaxation").all() and (g1["status"] == "proven_optimum").all()


def test_repair_turns_an_assignment_with_cycles_into_a_scenario():
    """The plain assignment of the 36-task set has task cycles; the repair serves every task
    once, every route starts and ends at its own depot, and costs no less than the bound."""
    from matec.bounds.routing import _is_integral, _Model, _pieces, repair

    instance = load_instance(INSTANCES / "paper-21x47-36t-5a.json")
    model = _Model(ArcCosts.from_instance(instance), 1.0, 0.0, allow_idle=False)
    status, bound, _, x = model.solve(float("inf"))
    assert status == "optimal" and x is not None and _is_integral(x)
    paths, cycles = _pieces(model, x)
    assert cycles  # otherwise this test would check nothing
    routes = repair(model, paths, cycles)
    assert sorted(k for r in routes for k in r) == list(range(len(instance.tasks)))
    assert all(routes) and len(routes) == len(instance.agvs)
    scenario = Scenario(
        tuple(a.id for a in instance.agvs),
        tuple(tuple(instance.tasks[k].id for k in r) for r in routes),
    )
    from matec.relaxation.bounds import scenario_bound

    assert scenario_bound(instance, scenario).objectives.G1 == model.route_cost(routes) >= bound


def test_route_configuration_bound_by_hand():
    """Each AGV alone needs 22 s for either task (docstring of two_agvs_one_station), so no
    route of 21 s serves anything: certified G2 >= 22. At 22 s one task per AGV covers both
    tasks, so the covering LP fits and the bisection closes there."""
    from matec.bounds.configuration import configuration_bound

    arcs = ArcCosts.from_instance(two_agvs_one_station())
    found = configuration_bound(arcs, 1.0, 0.0, lower=0.0, seconds=10)
    assert found.certified and found.proven_optimal and found.value == 22


def test_best_route_equals_brute_force_over_2_cycle_free_walks():
    """The pricing's dynamic programme against every walk without ``l, q, l`` (other repeats
    allowed) of 6 tasks / 2 AGVs of the 36-task set, for random prices and limits: the best
    value, the walk it returns, its values within every smaller limit (the certificates'
    profile), and the fast variant never beating it."""
    from matec.bounds.configuration import best_route, fleet_routes, route_costs

    instance = subset(load_instance(INSTANCES / "paper-21x47-36t-5a.json"), 6, 2)
    arcs = ArcCosts.from_instance(instance)
    costs = route_costs(arcs, 1.0, 0.0, horizon=300)  # whole seconds: exact in its unit
    assert np.array_equal(costs.unit * costs.start, arcs.start_cost(1.0, 0.0))
    rng = np.random.default_rng(7)

    def brute(agv: int, prices: np.ndarray, limit: int) -> np.ndarray:
        """The best value within every limit 0..limit."""
        best, stack = np.zeros(limit + 1), [[k] for k in range(6)]
        while stack:
            walk = stack.pop()
            spent = int(costs.start[agv, walk[0]]) + sum(
                int(costs.step[a, b]) for a, b in zip(walk, walk[1:], strict=False)
            )
            if spent > limit:
                continue
            total = spent + int(costs.end[agv, walk[-1]])
            if total <= limit:
                best[total:] = np.maximum(best[total:], prices[walk].sum())
            stack += [walk + [k] for k in range(6) if k != walk[-1] and walk[-2:-1] != [k]]
        return best

    repeats = 0
    for _ in range(8):
        prices = rng.random(6) ** 4  # skewed: repeating a dear task pays
        limit = int(rng.integers(150, 330))
        found = fleet_routes(costs, [0, 1], prices, limit)
        for agv in range(2):
            expected = brute(agv, prices, limit)
            assert found.values[agv] == pytest.approx(expected)
            value, walk = best_route(costs, agv, prices, limit)
            assert value == pytest.approx(expected[-1])
            if walk:
                assert costs.walk_cost(agv, walk) <= limit
                assert prices[walk].sum() == pytest.approx(value)
                assert all(a != c for a, c in zip(walk, walk[2:], strict=False))
                repeats += len(walk) > len(set(walk))
            near = np.argsort(costs.step, axis=0)[:2].T
            assert best_route(costs, agv, prices, limit, near)[0] <= value + 1e-12
    assert repeats  # some best walks repeat a task (not 2 apart): the test sees repeats


def test_two_cycle_elimination_lifts_the_bound_above_every_q_route_bound():
    """Tasks K4..K8 of the 36-task set with AGVs A1, A2 (K4 and K5 are neighbours, 32 s
    apart). Allowing any repeats, the covering LP fits within 197 s (the cover below: AGV 1
    2/3 x (K8, K7) + 1/3 x (K6, K5), AGV 2 1/3 x (K8, K6) + 1/3 x (K7, K6) + 1/3 x (K4, K5,
    K4, K5, K4)), so no q-route price certificate can reach beyond 197. The last walk has
    2-cycles; without them the bound is 198, the least relaxation G2 over all scenarios."""
    from matec.bounds.configuration import configuration_bound, route_costs
    from matec.relaxation.enumerate import scenario_table

    instance = load_instance(INSTANCES / "paper-21x47-36t-10a.json")
    small = replace(instance, tasks=instance.tasks[3:8], agvs=instance.agvs[:2])
    arcs = ArcCosts.from_instance(small)
    costs = route_costs(arcs, 1.0, 0.0, horizon=300)
    cover = [(0, (4, 3), 2 / 3), (0, (2, 1), 1 / 3), (1, (4, 2), 1 / 3), (1, (3, 2), 1 / 3)]
    cover.append((1, (0, 1, 0, 1, 0), 1 / 3))
    assert all(costs.walk_cost(agv, walk) <= 197 for agv, walk, _ in cover)
    for k in range(5):
        assert sum(x * walk.count(k) for _, walk, x in cover) == pytest.approx(1.0)
    for agv in range(2):
        assert sum(x for a, _, x in cover if a == agv) == pytest.approx(1.0)
    found = configuration_bound(arcs, 1.0, 0.0, lower=0.0, seconds=30)
    assert found.certified and found.proven_optimal and found.value == 198
    assert scenario_table(small)["G2"].min() == 198


def test_route_configuration_lifts_g2_above_the_average_on_36_tasks_10_agvs():
    """About 5 s: ten AGVs share 36 tasks; balanced routes cost more than the G1 optimum's,
    so the covering LP certifies more than G1 bound / 10 = 207 (and more than the 224 of
    q-routes with 2-cycles), and stays below the relaxation G2 of a balanced scenario
    OR-Tools finds."""
    from matec.bounds.configuration import configuration_bound
    from matec.relaxation.routing import solve_relaxation

    instance = load_instance(INSTANCES / "paper-21x47-36t-10a.json")
    found = configuration_bound(ArcCosts.from_instance(instance), 1.0, 0.0, lower=207, seconds=30)
    balanced = solve_relaxation(instance, weights={"G1": 1.0, "G2": 30.0}, time_limit=2)
    assert found.certified and found.proven_optimal
    assert 224 < found.value <= balanced.objectives.G2


def test_route_costs_refuse_steps_below_one_unit():
    """The programme fills a block of costs from earlier ones only: a step of 0 units would
    read unfinished values, so such costs are refused (the bound set then skips this bound)."""
    from matec.bounds.configuration import RouteCosts

    zeros = np.zeros((2, 2), dtype=np.int64)
    with pytest.raises(ValueError, match="at least one unit"):
        RouteCosts(zeros, zeros, zeros, 1.0)
    RouteCosts(zeros, np.ones((2, 2), dtype=np.int64), zeros, 1.0)  # one unit is enough


def test_exact_pricing_drops_unpriced_tasks_only_under_the_triangle_inequality():
    """Tasks 0, 1, 2 of price 0, 0, 1 and one AGV: the route 0, 1, 2 costs 3 units, task 2
    alone 10. Without the triangle inequality the exact pricing must keep the unpriced tasks
    (value 1 within 3: no certificate at 3, which the route would contradict); a programme
    over task 2 alone would claim one. On 6 tasks of the 36-task set (the inequality holds)
    the pricing over the priced tasks never falls below the best route (every task once)."""
    from itertools import permutations

    from matec.bounds.configuration import (
        RouteCosts,
        _certified,
        _exact_round,
        _Master,
        route_costs,
        shortcuts,
    )

    far = 10
    step = np.array([[far, 1, far], [far, far, 1], [far, far, far]], dtype=np.int64)
    costs = RouteCosts(np.array([[1, far, far]]), step, np.zeros((1, 3), dtype=np.int64), 1.0)
    master = _Master(costs)
    master.restrict(3)
    assert not master.shortcuts and list(master.exact_tasks(np.array([0.0, 0.0, 1.0]))) == [0, 1, 2]
    prices = np.array([0.0, 0.0, 1.0])
    _, within = _exact_round(master, prices, np.zeros(1), 0, float("inf"), early=False)
    assert within is not None and within[3] == 1.0 and _certified(master, prices, within) == 2

    instance = subset(load_instance(INSTANCES / "paper-21x47-36t-5a.json"), 6, 2)
    six = route_costs(ArcCosts.from_instance(instance), 1.0, 0.0, horizon=300)
    assert shortcuts(six)
    master = _Master(six)
    master.restrict(330)
    rng = np.random.default_rng(11)
    for _ in range(6):
        prices = rng.random(6) * (rng.random(6) < 0.5)
        assert set(master.exact_tasks(prices)) == set(np.nonzero(prices > 0)[0])
        _, within = _exact_round(master, prices, np.zeros(2), 0, float("inf"), early=False)
        assert within is not None
        best = np.zeros((2, 331))
        for size in range(1, 7):
            for route in permutations(range(6), size):
                for agv in range(2):
                    cost = six.walk_cost(agv, route)
                    if cost <= 330:
                        best[agv, cost:] = np.maximum(best[agv, cost:], prices[list(route)].sum())
        assert np.all(within >= best.sum(axis=0) - 1e-12)


def test_a_column_generation_cut_short_keeps_its_last_exact_round():
    """Two AGVs, each 22 s alone per task (two_agvs_one_station): at 21 s no route serves
    anything, so the first prices (1, 1) beat every AGV's value 0. With no time left for
    column generation the kept last exact round still certifies 21 (G2 >= 22)."""
    import time

    from matec.bounds.configuration import Verdict, _Master, route_costs, verdict

    costs = route_costs(ArcCosts.from_instance(two_agvs_one_station()), 1.0, 0.0, horizon=40)
    master = _Master(costs)
    master.restrict(21)
    found = verdict(master, time.perf_counter())
    assert found.verdict is Verdict.UNKNOWN and found.certified == 21


@pytest.mark.slow
def test_route_configuration_reaches_its_threshold_on_100_tasks_8_agvs():
    """About a minute: the covering LP of the 100-task / 8-AGV set closes at 656 (docs/
    experiments.md; the average gives 643), below the relaxation G2 of a balanced OR-Tools
    scenario and the validated G2 of its planned schedule."""
    from matec.bounds.configuration import configuration_bound
    from matec.relaxation.routing import solve_relaxation

    instance = load_instance(INSTANCES / "paper-21x47-100t-8a.json")
    found = configuration_bound(ArcCosts.from_instance(instance), 1.0, 0.0, lower=643, seconds=300)
    balanced = solve_relaxation(instance, weights={"G1": 1.0, "G2": 30.0}, time_limit=5)
    assert found.certified and found.proven_optimal and found.value == 656
    assert (
        found.value <= balanced.objectives.G2 <= planned_points(instance, [balanced.scenario])[0, 1]
    )
