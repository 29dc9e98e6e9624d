"""Min-max assignments: capped routing bisected below the makespan, and the restricted master."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from conftest import INSTANCES
from matec.assign import make_evaluator, run_nsga2
from matec.assign.minmax import (
    CapSettings,
    average_limit,
    bisect_makespan,
    capped_followups,
    capped_solve,
    clock_ends,
    restricted_master,
)
from matec.assign.repair import route_time
from matec.assign.seeding import SeedSettings
from matec.instance import Instance, load_instance
from matec.relaxation.bounds import scenario_bound
from matec.relaxation.routing import solve_routes
from matec.relaxation.vectorised import RelaxationCosts
from matec.scenario import Scenario
from matec.validator import validate_schedule

#: far above what the solves need: they stop at their solution limits, not at a busy clock
LOAD_PROOF = CapSettings(time_limit=300.0)


@pytest.fixture(scope="module")
def warehouse() -> Instance:
    """The paper's 21x47 layout with 36 tasks and 8 AGVs."""
    return load_instance(INSTANCES / "paper-21x47-36t-8a.json")


@pytest.fixture(scope="module")
def costs(warehouse) -> RelaxationCosts:
    return RelaxationCosts.from_instance(warehouse)


def total_time_routes(costs: RelaxationCosts) -> tuple[tuple[int, ...], ...]:
    """A low-total-time, unbalanced start (the G1 weighting, by descent)."""
    found = solve_routes(
        costs, {"G1": 1.0}, idle=False, descent=True, solution_limit=100, time_limit=300.0
    )
    return found.routes


def relaxation_makespan(instance: Instance, costs: RelaxationCosts, routes) -> float:
    """G2 of the collision-free relaxation, by the project's own scenario bound."""
    sequences = tuple(tuple(costs.task_ids[k] for k in r) for r in routes)
    return scenario_bound(instance, Scenario(costs.agv_ids, sequences)).objectives.G2


def test_capped_solves_respect_their_caps_and_the_bisection_descends(warehouse, costs) -> None:
    """About 5 s. From the total-time routes every feasible capped solve ends within its cap
    (checked on the relaxation's own G2), serves every task once, and the feasible makespans
    fall strictly below the start's; an impossible cap (below the average work) is reported
    infeasible, not as met."""
    start = total_time_routes(costs)
    before = max(clock_ends(costs, start))
    solves = bisect_makespan(costs, start, idle=False, settings=LOAD_PROOF)
    feasible = [s for s in solves if s.feasible]
    assert feasible, "no cap below the total-time routes' makespan was met"
    spans = [s.makespan for s in feasible]
    assert spans == sorted(spans, reverse=True) and len(set(spans)) == len(spans)
    assert spans[0] < before
    for solve in feasible:
        assert relaxation_makespan(warehouse, costs, solve.routes) == solve.makespan <= solve.cap
        served = sorted(k for r in solve.routes for k in r)
        assert served == list(range(costs.n_tasks)) and all(solve.routes)
    hopeless = capped_solve(
        costs, average_limit(costs) - 1, feasible[-1].routes, idle=False, settings=LOAD_PROOF
    )
    assert not hopeless.feasible and hopeless.makespan > hopeless.cap


def balanced_routes(costs: RelaxationCosts) -> tuple[tuple[int, ...], ...]:
    """A balanced start (the makespan weighting, by descent)."""
    found = solve_routes(
        costs,
        {"G1": 0.05, "G2": 1.0},
        idle=False,
        descent=True,
        solution_limit=100,
        time_limit=300.0,
    )
    return found.routes


def test_offsets_count_toward_the_caps(costs) -> None:
    """About 3 s. From balanced routes, an AGV said to start 200 s late ends within the cap with
    its offset: it keeps less work than any other."""
    start = balanced_routes(costs)
    offsets = [200] + [0] * (costs.n_agvs - 1)
    solves = bisect_makespan(costs, start, idle=False, offsets=offsets, settings=LOAD_PROOF)
    best = [s for s in solves if s.feasible][-1]
    ends = clock_ends(costs, best.routes, offsets)
    assert max(ends) == best.makespan <= best.cap
    times = [route_time(costs, v, r) for v, r in enumerate(best.routes)]
    assert times[0] + 200 == ends[0] <= best.cap and times[0] < min(times[1:])


def brute_force(costs: RelaxationCosts, pool, offsets) -> int | None:
    """The least largest ``offset + time`` over every choice of one pool route per AGV that
    covers every task."""
    best = None
    for choice in itertools.product(pool, repeat=costs.n_agvs):
        if {k for r in choice for k in r} != set(range(costs.n_tasks)):
            continue
        value = max(
            o + route_time(costs, v, r)
            for v, (o, r) in enumerate(zip(offsets, choice, strict=True))
        )
        best = value if best is None else min(best, value)
    return best


@pytest.mark.parametrize("draw", range(4))
def test_restricted_master_equals_the_brute_force_min_max(costs, draw) -> None:
    """On 6 tasks and 3 AGVs with a random pool of 14 routes (and random offsets) the IP's
    makespan equals the brute-force min-max over the pool; the final routes (duplicates
    dropped) serve every task exactly once and end no later than the IP says."""
    rng = np.random.default_rng(draw)
    sub = costs.subset([0, 1, 2], list(range(6)))
    pool = []
    for _ in range(14):
        size = int(rng.integers(1, 4))
        pool.append(tuple(int(k) for k in rng.choice(6, size=size, replace=False)))
    pool += [(0, 1), (2, 3), (4, 5)]  # a cover exists
    offsets = [int(v) for v in rng.integers(0, 40, size=3)]
    result = restricted_master(sub, pool, idle=False, offsets=offsets)
    assert result is not None and result.optimal
    assert result.ip_makespan == brute_force(sub, list(dict.fromkeys(pool)), offsets)
    assert sorted(k for r in result.routes for k in r) == list(range(6))
    assert all(result.routes)
    assert max(clock_ends(sub, result.routes, offsets)) == result.makespan <= result.ip_makespan


def test_restricted_master_without_a_cover_is_none(costs) -> None:
    sub = costs.subset([0, 1], list(range(4)))
    assert restricted_master(sub, [(0, 1), (2,)], idle=False) is None


def test_bad_caps_and_settings_are_refused(costs) -> None:
    with pytest.raises(ValueError, match="time_caps"):
        solve_routes(costs, {"G1": 1.0}, idle=False, time_caps=[100])
    with pytest.raises(ValueError, match="steps"):
        CapSettings(steps=0)
    with pytest.raises(ValueError, match="first_drop"):
        CapSettings(first_drop=1.0)


def test_capped_followups_are_validated_schedules_of_lower_relaxation_makespan(
    warehouse, costs
) -> None:
    """About 10 s. From a planner evaluation of the total-time routes the capped follow-ups are
    planned scenarios with validated schedules, each of smaller relaxation makespan."""
    evaluate_scenario = make_evaluator("planner", warehouse)
    start = total_time_routes(costs)
    sequences = tuple(tuple(costs.task_ids[k] for k in r) for r in start)
    first = evaluate_scenario(Scenario(costs.agv_ids, sequences))
    made = capped_followups(
        costs,
        [first],
        lambda s: evaluate_scenario(Scenario(costs.agv_ids, s)),
        allow_idle=False,
        settings=LOAD_PROOF,
    )
    assert made
    before = relaxation_makespan(warehouse, costs, start)
    index = {t: k for k, t in enumerate(costs.task_ids)}
    for e in made:
        assert e.ok and e.schedule is not None
        report = validate_schedule(e.schedule, warehouse)
        assert report.ok and report.objectives.as_tuple() == pytest.approx(e.vector())
        routes = [[index[t] for t in s] for s in e.sequences]
        assert relaxation_makespan(warehouse, costs, routes) < before


@pytest.mark.slow
def test_hybrid_with_capped_starts_is_reproducible(warehouse) -> None:
    """About 30 s. The hybrid's seeds include capped starts; the same seed and evaluation budget
    give the same front twice; with the makespan chain (``chain=True``) its capped solves are
    among the starts instead; with ``capped=False`` none appears."""
    runs = [
        run_nsga2(
            warehouse, make_evaluator("planner", warehouse), "24evals", seed=3, variant="hybrid"
        )
        for _ in range(2)
    ]
    assert "capped" in {s["method"] for s in runs[0].stats["seeds"]}
    assert [e.key for e in runs[0].front] == [e.key for e in runs[1].front]
    for seeding, method in ((SeedSettings(chain=True), "chain"), (SeedSettings(capped=False), "")):
        other = run_nsga2(
            warehouse,
            make_evaluator("planner", warehouse),
            "24evals",
            seed=3,
            variant="hybrid",
            seeding=seeding,
        )
        seeds = other.stats["seeds"]
        assert "capped" not in {s["method"] for s in seeds}
        chained = [s["weighting"] for s in seeds if s["method"] == "chain"]
        assert any(w.startswith("capped min-max cap") for w in chained) == (method == "chain")
