"""Planning the makespan-critical AGV first: promotion re-plans and the makespan priority rule.
Every schedule is judged by the validator; G2 is compared with the paper's energy rule."""

from __future__ import annotations

from itertools import islice

import pytest

from matec.assign import make_evaluator
from matec.heuristics.planner import PlannerOptions, plan
from matec.heuristics.priority import Conflict, MakespanRule, OrderCost, projected_makespan
from matec.heuristics.promotion import PromotionSettings, plan_promoted
from matec.relaxation.enumerate import enumerate_scenarios
from matec.scenario import Scenario
from matec.schedule import compute_objectives
from matec.validator import validate_schedule


def valid_g2(instance, result) -> float:
    """G2 of a planner result after the validator accepted it (objectives recomputed)."""
    assert result.ok, result.message
    report = validate_schedule(result.schedule, instance)
    assert report.ok, report.summary()
    assert report.objectives == compute_objectives(result.schedule, instance) == result.objectives
    return report.objectives.G2


def test_promotion_is_valid_and_never_worse_on_every_tiny_scenario(tiny) -> None:
    """All 12 scenarios of the tiny case: the promoted plan is valid and its G2 is at most the
    plain plan's; it is strictly smaller on some."""
    better = 0
    for scenario in enumerate_scenarios(tiny, method="direct"):
        plain = valid_g2(tiny, plan(tiny, scenario))
        promoted = valid_g2(tiny, plan_promoted(tiny, scenario))
        assert promoted <= plain
        better += promoted < plain
    assert better >= 1


def test_the_critical_agv_first_shortens_the_makespan(tiny) -> None:
    """A1 serves two tasks, A2 one; with the paper's order (start seconds, energy rule) A1
    waits for the workstation and finishes at 70 s; planned ahead of A2 it finishes at 62 s,
    and A2, which now waits, still finishes earlier."""
    scenario = Scenario.from_key(tiny, "A1:K1,K2|A2:K3")
    plain = plan(tiny, scenario)
    assert valid_g2(tiny, plain) == 70
    assert plain.schedule.route("A1").finish == 70
    promoted = plan_promoted(tiny, scenario)
    assert valid_g2(tiny, promoted) == 62
    assert promoted.stats["promoted"] == 1
    assert promoted.schedule.route("A2").finish < promoted.schedule.route("A1").finish == 62
    with pytest.raises(ValueError):
        PromotionSettings(leads=(0,))


@pytest.mark.parametrize("lead", [15, 10**6])
def test_promoted_agvs_keep_every_reference_schedule_valid(reference, lead) -> None:
    """A sample of the reference case's scenarios with A1 promoted (a lead of 15 s, and so far
    ahead that its whole route is planned first): every schedule valid."""
    for scenario in islice(enumerate_scenarios(reference, method="direct"), 0, None, 36):
        options = PlannerOptions(promoted=("A1",), lead=lead)
        valid_g2(reference, plan(reference, scenario, options=options))


def test_makespan_rule_prefers_the_order_of_the_smaller_projected_makespan() -> None:
    """The makespan rule takes the order with the least max(horizon, leg end + rest), even when
    it wastes more energy; when the horizon dominates every order, the energy rule's choice."""
    conflict = Conflict(
        ("A1", "A2"), {"A1": 5, "A2": 5}, {"A1": 0, "A2": 1}, {"A1": 100, "A2": 10}, 50
    )
    costs = {
        ("A1", "A2"): OrderCost(900.0, 6, {"A1": 10, "A2": 20}),  # A1 first: makespan 110
        ("A2", "A1"): OrderCost(300.0, 3, {"A1": 16, "A2": 12}),  # A1 waits: makespan 116
    }
    assert projected_makespan(conflict, costs[("A1", "A2")]) == 110
    assert MakespanRule()(conflict, costs.__getitem__) == ("A1", "A2")
    late = Conflict(conflict.agvs, conflict.arrival, conflict.rank, conflict.remaining, 500)
    assert MakespanRule()(late, costs.__getitem__) == ("A2", "A1")
    assert projected_makespan(conflict, OrderCost.infeasible()) == float("inf")


def test_makespan_rule_schedules_are_valid_on_the_reference_case(reference) -> None:
    """A sample of reference scenarios under the makespan rule: every schedule valid."""
    for scenario in islice(enumerate_scenarios(reference, method="direct"), 0, None, 24):
        valid_g2(reference, plan(reference, scenario, rule="makespan"))


def test_promoting_evaluator_returns_the_validated_lower_makespan(tiny) -> None:
    """The planner evaluator with promotion: a validated schedule, G2 at most the plain one's."""
    scenario = Scenario.from_key(tiny, "A1:K1,K2|A2:K3")
    plain = make_evaluator("planner", tiny)(scenario)
    promoted = make_evaluator("planner", tiny, promote=PromotionSettings())(scenario)
    assert promoted.ok and validate_schedule(promoted.schedule, tiny).ok
    assert promoted.objectives.G2 == 62 < plain.objectives.G2 == 70


def test_makespan_descent_moves_work_off_the_critical_agv(reference) -> None:
    """From a scenario where A1 serves three of five tasks (G2 122 s), the descent re-routes the
    last AGV with a partner: its first kept step lowers G2, every scenario serves each task once
    and every schedule is valid."""
    from matec.assign.makespan import makespan_descent, makespan_key
    from matec.relaxation.vectorised import RelaxationCosts

    costs = RelaxationCosts.from_instance(reference)
    evaluate = make_evaluator("planner", reference, promote=PromotionSettings())
    start = evaluate(Scenario.from_key(reference, "A1:K1,K2,K3|A2:K4|A3:K5"))
    assert start.objectives.G2 == 122
    made = makespan_descent(
        costs, start, lambda s: evaluate(Scenario(costs.agv_ids, s)), allow_idle=False
    )
    assert made and makespan_key(made[0]) < makespan_key(start)
    assert min(e.objectives.G2 for e in made) <= 80
    for e in made:
        assert sorted(t for s in e.sequences for t in s) == sorted(costs.task_ids)
        assert validate_schedule(e.schedule, reference).ok
