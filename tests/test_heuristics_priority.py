"""Priority rules (Algorithm 4): the energy rule picks the order with least wasted energy (ties by
wasted time), the benchmark rule the first to arrive, and new rules plug in by name."""

from __future__ import annotations

from itertools import islice, permutations

import pytest

from matec.errors import MatecInputError
from matec.heuristics import priority
from matec.heuristics.planner import plan
from matec.heuristics.priority import (
    RULES,
    ArrivalRule,
    Conflict,
    EnergyRule,
    FixedRule,
    OrderCost,
    get_rule,
)
from matec.relaxation.enumerate import enumerate_scenarios
from matec.validator import validate_schedule

CONFLICT = Conflict(("A3", "A1", "A2"), {"A3": 7, "A1": 9, "A2": 7}, {"A1": 0, "A2": 1, "A3": 2})


def test_energy_rule_picks_least_wasted_energy():
    """Of all 6 orders the one with least wasted energy wins, whatever its wasted time."""
    costs = {
        order: OrderCost(1000.0 + 100 * i, 1) for i, order in enumerate(permutations(CONFLICT.agvs))
    }
    costs[("A2", "A3", "A1")] = OrderCost(600.0, 9)
    seen = []

    def evaluate(order):
        seen.append(order)
        return costs[order]

    assert EnergyRule()(CONFLICT, evaluate) == ("A2", "A3", "A1")
    assert sorted(seen) == sorted(permutations(CONFLICT.agvs))  # every order was tried


def test_energy_rule_breaks_ties_by_wasted_time():
    """Equal wasted energy: the order with less wasted time wins."""
    costs = {order: OrderCost(500.0, 10) for order in permutations(CONFLICT.agvs)}
    costs[("A1", "A3", "A2")] = OrderCost(500.0, 4)
    assert EnergyRule()(CONFLICT, costs.__getitem__) == ("A1", "A3", "A2")


def test_energy_rule_avoids_infeasible_orders():
    """An order in which some leg found no route is never chosen while another one works."""
    costs = {order: OrderCost.infeasible() for order in permutations(CONFLICT.agvs)}
    costs[("A3", "A2", "A1")] = OrderCost(1e9, 10**6)
    assert EnergyRule()(CONFLICT, costs.__getitem__) == ("A3", "A2", "A1")


def test_arrival_rule_first_come_first_served_ties_by_agv_order():
    """A2 and A3 both arrive at 7: A2 (earlier in the instance) first, then A3, then A1."""

    def never(order):
        raise AssertionError("the arrival rule needs no evaluation")

    assert ArrivalRule()(CONFLICT, never) == ("A2", "A3", "A1")
    assert FixedRule()(CONFLICT, never) == ("A1", "A2", "A3")


def test_rules_by_name_and_unknown_name():
    """The registry knows energy, arrival and fixed; another name is a clear input error."""
    assert {"energy", "arrival", "fixed"} <= set(RULES)
    assert get_rule("energy").name == "energy"
    with pytest.raises(MatecInputError, match="unknown priority rule 'fastest'"):
        get_rule("fastest")


def test_a_new_rule_plugs_in_by_name(reference, monkeypatch):
    """A one-method class added to RULES is usable by name and still gives valid schedules."""

    class NewcomerLast:
        name = "newcomer_last"

        def __call__(self, conflict, evaluate):
            return (*conflict.agvs[1:], conflict.agvs[0])

    monkeypatch.setitem(priority.RULES, "newcomer_last", NewcomerLast())
    for scenario in islice(enumerate_scenarios(reference, method="direct"), 0, None, 90):
        result = plan(reference, scenario, rule="newcomer_last")
        assert result.ok and validate_schedule(result.schedule, reference).ok


class RecordingEnergyRule(EnergyRule):
    """The energy rule, remembering every conflict's costs and the chosen order."""

    name = "recording"

    def __init__(self) -> None:
        self.log: list[tuple[dict, tuple, tuple]] = []

    def __call__(self, conflict, evaluate):
        costs = {order: evaluate(order) for order in permutations(conflict.agvs)}
        chosen = super().__call__(conflict, evaluate)
        self.log.append((costs, chosen, ArrivalRule()(conflict, evaluate)))
        return chosen


def test_energy_rule_in_the_planner_takes_the_cheapest_real_order(reference, monkeypatch):
    """On real reference conflicts the planner's evaluation routes every order; the order chosen
    wastes least energy of all, never more than the arrival rule's order; some conflicts have
    orders of different cost (so the choice matters) and the schedules stay valid."""
    rule = RecordingEnergyRule()
    monkeypatch.setitem(priority.RULES, "recording", rule)
    for scenario in islice(enumerate_scenarios(reference, method="direct"), 0, None, 10):
        result = plan(reference, scenario, rule="recording")
        assert result.ok and validate_schedule(result.schedule, reference).ok
    assert rule.log
    differing = 0
    for costs, chosen, by_arrival in rule.log:
        best = min(c.wasted_energy for c in costs.values())
        assert costs[chosen].wasted_energy == best
        assert costs[chosen].wasted_energy <= costs[by_arrival].wasted_energy
        differing += len({c.wasted_energy for c in costs.values()}) > 1
    assert differing > 0
