"""Wait-balancing rounds: the planner's waits as start offsets, every route re-solved for G2."""

from __future__ import annotations

import pytest

from conftest import INSTANCES
from matec.assign import make_evaluator
from matec.assign.balancing import BalanceSettings, balance_by_waits, rebalanced
from matec.assign.evaluators import Evaluation
from matec.assign.repair import route_time
from matec.assign.seeding import WEIGHTINGS, objective_weights
from matec.instance import Instance, load_instance
from matec.relaxation.routing import solve_routes
from matec.relaxation.vectorised import RelaxationCosts
from matec.scenario import Scenario
from matec.validator import validate_schedule


@pytest.fixture(scope="module")
def warehouse() -> Instance:
    """The paper's 21x47 layout with 36 tasks and 5 AGVs."""
    return load_instance(INSTANCES / "paper-21x47-36t-5a.json")


#: a time limit far above what the descents need, so that they stop at their solution limits
#: (deterministic) and not at a wall-clock limit that a busy machine reaches first
LOAD_PROOF_SECONDS = 300.0


def makespan_seed(costs: RelaxationCosts) -> tuple[tuple[str, ...], ...]:
    """The relaxation's makespan seed (the hybrid's second weighting), by routing descent."""
    found = solve_routes(
        costs,
        objective_weights(costs, WEIGHTINGS["makespan"]),
        idle=False,
        descent=True,
        solution_limit=4 * costs.n_tasks,
        time_limit=LOAD_PROOF_SECONDS,
    )
    return tuple(tuple(costs.task_ids[k] for k in route) for route in found.routes)


def test_a_waiting_agv_gets_less_work(warehouse) -> None:
    """About 2 s. An AGV said to wait 150 s on top of its route loses tasks; every task stays
    served exactly once; with no waits at all a balanced seed is left as it is or only
    rebalanced within the relaxation (never a worse largest route)."""
    costs = RelaxationCosts.from_instance(warehouse)
    sequences = makespan_seed(costs)
    index = {t: k for k, t in enumerate(costs.task_ids)}
    times = [route_time(costs, v, [index[t] for t in s]) for v, s in enumerate(sequences)]
    waiting = Evaluation(
        "", sequences, None, tuple(t + 150.0 * (v == 0) for v, t in enumerate(times))
    )
    assert rebalanced(costs, waiting, allow_idle=False) is None  # no objectives: not evaluated
    evaluated = make_evaluator("planner", warehouse)(Scenario(costs.agv_ids, sequences))
    assert evaluated.ok
    moved = rebalanced(
        costs,
        Evaluation("", sequences, evaluated.objectives, waiting.agv_times),
        allow_idle=False,
    )
    assert moved is not None
    assert sorted(t for s in moved for t in s) == sorted(costs.task_ids)
    after = [route_time(costs, v, [index[t] for t in s]) for v, s in enumerate(moved)]
    assert after[0] < times[0]
    assert max(after[0] + 150, *after[1:]) < max(times[0] + 150, *times[1:])


def test_rounds_lower_the_planned_makespan_of_the_makespan_seed(warehouse) -> None:
    """About 8 s: four rounds from the planner's schedule of the makespan seed reach a lower
    planned G2 (461 -> 447 s when measured); every round's schedule passes the validator."""
    costs = RelaxationCosts.from_instance(warehouse)
    evaluator = make_evaluator("planner", warehouse)
    start = evaluator(Scenario(costs.agv_ids, makespan_seed(costs)))
    made = balance_by_waits(
        costs,
        start,
        lambda s: evaluator(Scenario(costs.agv_ids, s)),
        allow_idle=False,
        settings=BalanceSettings(rounds=4, time_limit=LOAD_PROOF_SECONDS),
    )
    assert 1 <= len(made) <= 4 and all(e.ok for e in made)
    assert min(e.vector()[1] for e in made) < start.vector()[1]
    for evaluation in made:
        report = validate_schedule(evaluation.schedule, warehouse)
        assert report.ok and report.objectives.as_tuple() == evaluation.objectives.as_tuple()
