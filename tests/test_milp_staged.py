"""The staged formulation: network structure (no solver) and solved schedules (HiGHS).

Every schedule is checked by the project's validator, and its recomputed objectives must equal the
MILP's; optima are never below the relaxation bound.
"""

from __future__ import annotations

import itertools

import pytest

from matec.grid import CellKind
from matec.instance import Instance
from matec.milp.network import build_network, layers_of
from matec.milp.solve import solve_scenario
from matec.milp.staged import build, build_matrix
from matec.relaxation.bounds import scenario_bound
from matec.scenario import Scenario
from matec.search.generate import make_instance as make
from matec.validator import validate_schedule


def head_on() -> Instance:
    """A 1-wide corridor with one side pocket in front of the only workstation; the AGVs start
    facing each other and must pass; no return to the depot (routes end at the last release)."""
    return make(
        "head-on",
        ["P...P", "##.##", "##W##"],
        {"W1": (2, 2)},
        {"A1": (1, 0), "A2": (3, 0)},
        {"K1": (4, 0), "K2": (0, 0)},
        return_to_depot=False,
    )


def tiny_scenarios(instance: Instance) -> list[Scenario]:
    """All 12 scenarios of the tiny instance (every AGV has a task)."""
    tasks = [k.id for k in instance.tasks]
    return [
        Scenario.from_lists(instance, [perm[:c], perm[c:]])
        for perm in itertools.permutations(tasks)
        for c in range(1, len(tasks))
    ]


def test_layers_follow_the_legs_with_one_station_pair_per_workstation(reference):
    """to_pod, then one (to_station, back_to_pod) pair per workstation, ..., to_depot."""
    layers = layers_of(reference, "A1", ("K1", "K2"))
    kinds = [layer.kind for layer in layers]
    assert kinds == [
        "to_pod",
        "to_station",
        "back_to_pod",
        "to_station",
        "back_to_pod",
        "to_pod",
        "to_station",
        "back_to_pod",
        "to_station",
        "back_to_pod",
        "to_depot",
    ]
    assert layers[0].successors == (1, 3)
    assert layers[2].successors == (5,) and layers[4].successors == (5,)
    assert [layers[i].loaded for i in (0, 1, 2, 10)] == [False, True, True, False]


def test_zero_slack_network_is_the_shortest_routes_only(reference):
    """With the deadline at the relaxation bound, every node lies on a shortest route: its time
    is exactly the earliest arrival, and no storage cell other than the AGV's own pod appears."""
    bound = scenario_bound(reference, Scenario.from_key(reference, "A1:K1|A2:K2,K3|A3:K4,K5"))
    t = next(b.time for b in bound.agvs if b.agv == "A2")
    net = build_network(reference, "A2", ("K2", "K3"), t)
    own = {reference.task(k).pod for k in ("K2", "K3")}
    for (_, cell, _), _ in net.nodes.items():
        if reference.grid.kind(cell) == CellKind.STORAGE:
            assert cell in own
    finish_times = [a.t for a in net.arcs if a.kind == 3]
    assert finish_times and set(finish_times) == {t}
    wider = build_network(reference, "A2", ("K2", "K3"), t + 4)
    assert len(wider.nodes) > len(net.nodes)


def test_pyomo_and_matrix_builders_give_the_same_model(tiny):
    """Same numbers of variables and rows through Pyomo and through the sparse arrays."""
    scenario = Scenario.from_key(tiny, "A1:K3|A2:K1,K2")
    built = build(tiny, scenario, 40, deadlines={"A1": 36, "A2": 40})
    lm = build_matrix(tiny, scenario, 40, deadlines={"A1": 36, "A2": 40})
    assert len(built.model.x) == lm.n_cols
    rows = len(built.model.flow) + len(built.model.vertex) + len(built.model.swap)
    assert rows == lm.n_rows
    assert built.deadlines == {"A1": 36, "A2": 40}


@pytest.mark.solver
def test_every_tiny_scenario_is_solved_valid_and_above_its_bound(tiny):
    """All 12 fixed scenarios of the tiny instance: proven optimal (G1), valid schedules whose
    recomputed objectives equal the MILP's, never below the relaxation bound."""
    scenarios = tiny_scenarios(tiny)
    assert len(scenarios) == 12
    conflicts = 0
    for scenario in scenarios:
        result = solve_scenario(tiny, scenario, objective="G1")
        assert result.status == "optimal", result.certificate
        report = validate_schedule(result.schedule, tiny)
        assert report.ok, report.summary()
        assert report.objectives == result.objectives
        bound = scenario_bound(tiny, scenario).objectives
        assert all(
            a >= b for a, b in zip(result.objectives.as_tuple(), bound.as_tuple(), strict=True)
        )
        conflicts += result.objectives.G1 > bound.G1
    assert conflicts > 0  # the single workstation forces waiting somewhere


@pytest.mark.solver
def test_head_on_meeting_in_a_one_wide_corridor_is_resolved():
    """The AGVs must pass each other: one steps into the pocket (or waits) and the plan is valid
    and strictly later than the collision-free bound, yet optimal."""
    instance = head_on()
    scenario = Scenario.from_key(instance, "A1:K1|A2:K2")
    result = solve_scenario(instance, scenario, objective="G1")
    assert result.status == "optimal", result.certificate
    report = validate_schedule(result.schedule, instance)
    assert report.ok, report.summary()
    assert report.objectives == result.objectives
    bound = scenario_bound(instance, scenario).objectives
    assert result.objectives.G1 > bound.G1
    pocket = (2, 1)
    a1, a2 = (result.schedule.route(a).positions for a in ("A1", "A2"))
    assert any(p == pocket for p in a1 + a2)


@pytest.mark.solver
def test_pod_behind_an_idle_agv_is_reported_infeasible():
    """The only access cell of K1's pod is the depot of idle A2, occupied for the whole schedule."""
    instance = make(
        "blocked",
        ["P.W", "#.."],
        {"W1": (2, 0)},
        {"A1": (2, 1), "A2": (1, 0)},
        {"K1": (0, 0)},
        allow_idle_agvs=True,
    )
    result = solve_scenario(instance, Scenario.from_key(instance, "A1:K1|A2:-"))
    assert result.status == "infeasible"
    assert result.schedule is None
    assert "idle" in result.certificate and "[1, 0]" in result.certificate
    assert "K1" in result.certificate


@pytest.mark.solver
def test_any_workstation_may_serve_a_task():
    """Two equally near workstations on either side of the pod: the optimum attains the
    relaxation bound (no conflict with the idle AGV) and its station event names one of them."""
    instance = make(
        "two-stations",
        ["W.P.W", "....."],
        {"W1": (0, 0), "W2": (4, 0)},
        {"A1": (1, 1), "A2": (3, 1)},
        {"K1": (2, 0)},
        allow_idle_agvs=True,
    )
    result = solve_scenario(instance, Scenario.from_key(instance, "A1:K1|A2:-"))
    assert result.status == "optimal", result.certificate
    report = validate_schedule(result.schedule, instance)
    assert report.ok, report.summary()
    station = next(e.station for e in result.schedule.route("A1").events if e.kind == "station")
    assert station in {"W1", "W2"}
    assert result.objectives == scenario_bound(instance, result_scenario(instance)).objectives


def result_scenario(instance: Instance) -> Scenario:
    """The scenario of the two-station case."""
    return Scenario.from_key(instance, "A1:K1|A2:-")


def test_merged_swap_rows_hold_the_waits_and_every_valid_schedule(monkeypatch):
    """Each swap row also holds the arcs staying on an end cell (a clique: they meet both
    moves); the optimal schedule of the head-on corridor, and the plain rows' optimum, meet
    every merged row."""
    import numpy as np

    from matec.milp import staged

    instance = head_on()
    scenario = Scenario.from_key(instance, "A1:K1|A2:K2")
    monkeypatch.setattr(staged, "MERGED_SWAPS", True)
    result = solve_scenario(instance, scenario, objective="G1")
    monkeypatch.setattr(staged, "MERGED_SWAPS", False)
    plain_optimum = solve_scenario(instance, scenario, objective="G1")
    deadlines = {**result.proof["deadlines"]}
    for agv, d in plain_optimum.proof["deadlines"].items():
        deadlines[agv] = max(d, deadlines.get(agv, 0))
    horizon = max(deadlines.values())
    plain = staged.assemble(instance, scenario, horizon, deadlines, {})
    monkeypatch.setattr(staged, "MERGED_SWAPS", True)
    merged = staged.assemble(instance, scenario, horizon, deadlines, {})
    assert len(merged.swap) == 2 * len(plain.swap) > 0
    longer = sum(len(m) > len(p) for m, p in zip(merged.swap[::2], plain.swap, strict=True))
    assert longer > 0
    assert result.status == "optimal" and result.objectives.G1 == plain_optimum.objectives.G1
    for schedule in (result.schedule, plain_optimum.schedule):
        x = np.array(staged.encode(schedule, merged))
        assert all(x[row].sum() <= 1 for row in merged.swap)
