"""The makespan chain (matec.assign.candidates): bench_bounds' best-G2 candidates and the
hybrid's starts, one pipeline. Its points are promoted plans the validator accepts."""

from __future__ import annotations

import pytest

from conftest import INSTANCES
from matec.assign import make_evaluator
from matec.assign.balancing import BalanceSettings
from matec.assign.candidates import (
    BALANCED_LABEL,
    CAPPED_BALANCED_LABEL,
    CAPPED_LABEL,
    GIVEN_LABEL,
    START_LABEL,
    ChainSettings,
    hybrid_chain_settings,
    makespan_chain,
)
from matec.assign.minmax import CapSettings
from matec.heuristics.promotion import PromotionSettings
from matec.instance import Instance, load_instance
from matec.relaxation.bounds import scenario_bound
from matec.relaxation.vectorised import RelaxationCosts
from matec.scenario import Scenario
from matec.validator import validate_schedule

#: solution limits, not the clock, end every solve (300 s is far above what they need)
SMALL = ChainSettings(
    start_seconds=300.0,
    start_solutions=2,
    balance=BalanceSettings(rounds=1, time_limit=300.0),
    caps=CapSettings(steps=3, solutions_per_task=4, time_limit=300.0),
)


@pytest.fixture(scope="module")
def warehouse() -> Instance:
    """The paper's 21x47 layout with 36 tasks and 8 AGVs."""
    return load_instance(INSTANCES / "paper-21x47-36t-8a.json")


def _chain(
    instance: Instance,
    settings: ChainSettings,
    seconds: float | None = None,
    most: int = 99,
    start: tuple[tuple[str, ...], ...] | None = None,
) -> list:
    """The chain's candidates, with the budget spent after ``most`` evaluations."""
    costs = RelaxationCosts.from_instance(instance)
    evaluator = make_evaluator("planner", instance, promote=PromotionSettings(rounds=1))
    return list(
        makespan_chain(
            costs,
            lambda s: evaluator(Scenario(costs.agv_ids, s)),
            allow_idle=False,
            settings=settings,
            seconds=seconds,
            spent=lambda: evaluator.distinct >= most,
            start=start,
        )
    )


def test_chain_points_are_validated_schedules_in_the_pipeline_order(warehouse) -> None:
    """About 10 s. The start, its wait-balancing rounds, the capped solves (each of smaller
    relaxation makespan than the start, decreasing) and the rounds after them, in that order;
    every point a schedule the validator accepts with its objectives, every task served once."""
    chain = _chain(warehouse, SMALL)
    labels = [c.label for c in chain]
    assert labels[0] == START_LABEL
    kinds = [
        next(k for k in (CAPPED_BALANCED_LABEL, BALANCED_LABEL, CAPPED_LABEL) if k in label)
        for label in labels[1:]
    ]
    assert kinds == sorted(kinds, key=[BALANCED_LABEL, CAPPED_LABEL, CAPPED_BALANCED_LABEL].index)
    assert CAPPED_LABEL in kinds and kinds.count(BALANCED_LABEL) <= 1
    tasks = sorted(t.id for t in warehouse.tasks)
    makespans = []
    for candidate in chain:
        e = candidate.evaluation
        assert e.ok and e.schedule is not None, candidate.label
        report = validate_schedule(e.schedule, warehouse)
        assert report.ok, report.summary()
        assert report.objectives.as_tuple() == pytest.approx(e.vector())
        assert sorted(t for s in e.sequences for t in s) == tasks
        relaxed = scenario_bound(warehouse, Scenario.from_key(warehouse, e.key)).objectives.G2
        makespans.append((candidate.label, relaxed))
    start = makespans[0][1]
    capped = [m for label, m in makespans if label.startswith(f"{CAPPED_LABEL} cap")]
    assert capped and all(m < start for m in capped) and capped == sorted(capped, reverse=True)


def test_chain_stops_at_its_seconds(warehouse) -> None:
    """No time left: no step at all; the budget spent after the start: the start alone (a
    budget's caller gets its time back); the hybrid's settings take their shares of a time
    budget, at most 10 s."""
    assert _chain(warehouse, SMALL, seconds=0.0) == []
    assert [c.label for c in _chain(warehouse, SMALL, most=1)] == [START_LABEL]
    given = tuple(tuple(t.id for t in warehouse.tasks[v::8]) for v in range(8))
    (first,) = _chain(warehouse, SMALL, most=1, start=given)  # the caller's start, no solve
    assert first.label == GIVEN_LABEL and first.evaluation.sequences == given
    timed = hybrid_chain_settings(120.0)
    assert timed.start_solutions is None and timed.start_seconds == pytest.approx(9.6)
    assert timed.caps.time_limit == timed.balance.time_limit == pytest.approx(6.0)
    assert timed.caps.solutions_per_task == 40
    assert hybrid_chain_settings(1000.0).caps.time_limit == 10.0
    counted = hybrid_chain_settings(None)
    assert counted.start_solutions == counted.caps.solutions_per_task == 4
    assert counted.from_all and not counted.balance_start
    with pytest.raises(ValueError, match="start_seconds"):
        ChainSettings(start_seconds=0.0)
