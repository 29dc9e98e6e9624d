"""OR-Tools routing solve of the relaxation (multi-depot, one scalarisation)."""

from __future__ import annotations

from dataclasses import replace

import pytest

from matec.errors import MatecInputError
from matec.objectives import normalise_weights, parse_weights
from matec.relaxation.bounds import scenario_bound
from matec.relaxation.enumerate import scenario_table
from matec.relaxation.routing import solve_relaxation


@pytest.fixture(scope="module")
def reference_table(reference):
    """All 720 relaxation rows of the reference case."""
    return scenario_table(reference)


def test_g1_scalarisation_finds_the_true_minimum(reference, reference_table):
    """Minimising G1 reaches the smallest G1 of the 720-row table; the bound is recomputed."""
    result = solve_relaxation(reference, objective="G1", time_limit=1.0)
    result.scenario.check(reference)
    assert all(result.scenario.sequences)  # no idle AGV in the reference case
    assert result.objectives == scenario_bound(reference, result.scenario).objectives
    assert reference_table.G1.min() == result.objectives.G1
    assert result.scalarised == result.objectives.G1


def test_weighted_g1_g2_matches_the_table(reference, reference_table):
    """G1 + G2 (arc costs plus the time dimension's span) reaches the table's minimum."""
    result = solve_relaxation(reference, weights={"G1": 1, "G2": 1}, time_limit=1.0)
    assert result.scalarised == (reference_table.G1 + reference_table.G2).min()


def test_idle_agvs_when_allowed(reference):
    """With one task and idle AGVs allowed, two AGVs stay idle and the best depot serves it."""
    one = replace(
        reference,
        tasks=reference.tasks[:1],
        parameters=replace(reference.parameters, allow_idle_agvs=True),
    )
    result = solve_relaxation(one, objective="G1", time_limit=0.3)
    assert sorted(len(s) for s in result.scenario.sequences) == [0, 0, 1]
    assert scenario_table(one).G1.min() == result.objectives.G1


def test_weights_are_checked():
    """Unknown objectives, negative or all-zero weights are input errors."""
    assert normalise_weights(None, "G3") == {"G1": 0, "G2": 0, "G3": 1, "G4": 0}
    assert parse_weights("G1=1, G4=0.5") == {"G1": 1, "G2": 0, "G3": 0, "G4": 0.5}
    for bad in ("G5=1", "G1=-1", "G1=0", "G1"):
        with pytest.raises(MatecInputError):
            parse_weights(bad)


def test_large_instance_improves_on_its_start():
    """On the 21x47 / 36-task / 5-AGV instance (beyond enumeration) the answer serves every task
    once, keeps every AGV busy and is no worse than the greedy start it was searched from."""
    from conftest import INSTANCES
    from matec.instance import load_instance
    from matec.scenario import Scenario

    instance = load_instance(INSTANCES / "paper-21x47-36t-5a.json")
    weights = {"G1": 1.0, "G2": 1.0}
    result = solve_relaxation(instance, weights=weights, time_limit=0.5)
    result.scenario.check(instance)
    assert all(result.scenario.sequences)
    start = scenario_bound(instance, Scenario.from_key(instance, result.stats["start"])).objectives
    assert result.scalarised <= start.G1 + start.G2
    assert result.objectives == scenario_bound(instance, result.scenario).objectives


def test_a_time_limit_too_short_to_search_returns_the_start():
    """With 0.1 ms on 100 tasks the search cannot even begin (before: "OR-Tools found no
    solution", which ended a whole benchmark on a busy machine): the start comes back, not an
    error, and it is the start given."""
    from conftest import INSTANCES
    from matec.instance import load_instance
    from matec.relaxation.routing import solve_routes
    from matec.relaxation.vectorised import RelaxationCosts

    costs = RelaxationCosts.from_instance(load_instance(INSTANCES / "paper-21x47-100t-10a.json"))
    start = [list(range(v, costs.n_tasks, costs.n_agvs)) for v in range(costs.n_agvs)]
    found = solve_routes(costs, {"G1": 1.0, "G2": 30.0}, idle=False, time_limit=1e-4, start=start)
    assert [list(r) for r in found.routes] == start == [list(r) for r in found.start]


@pytest.mark.parametrize(
    ("changes", "objective"),
    [
        ({"energy_model": "per_metre"}, "G3"),
        ({"energy_model": "per_metre"}, "G4"),
        ({"return_to_depot": False}, "G2"),
        ({}, "G4"),
    ],
)
def test_each_objective_and_variant_reaches_the_table_minimum(reference, changes, objective):
    """Energy arcs (both models), the energy span (G4) and the no-return variant (G2) are modelled
    right: the routing optimum equals the minimum over all 720 enumerated bounds."""
    instance = reference.with_parameters(**changes)
    result = solve_relaxation(instance, objective=objective, time_limit=0.5)
    assert getattr(result.objectives, objective) == scenario_table(instance)[objective].min()
