"""Property tests: on random warehouses, fleets, task sets, parameters and scenarios the planner
either writes a schedule the validator accepts, at or above the relaxation bound, or says it
failed — never an invalid schedule."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import INSTANCES
from matec.errors import MatecInputError
from matec.grid import CellKind, Grid
from matec.heuristics.planner import PlannerOptions, plan
from matec.instance import AGV, Instance, Parameters, Task, Workstation, load_instance
from matec.relaxation.bounds import scenario_bound
from matec.scenario import Scenario
from matec.validator import validate_schedule

REFERENCE = load_instance(INSTANCES / "paper-10x10-5t-3a.json")


def assert_valid_or_reported(
    instance: Instance, scenario: Scenario, rule: str, workstation: str = "nearest"
) -> bool:
    """The planner's promise; returns True when a schedule was written."""
    result = plan(instance, scenario, rule=rule, options=PlannerOptions(workstation=workstation))
    if not result.ok:
        assert result.schedule is None and "no conflict-free route" in result.message
        return False
    report = validate_schedule(result.schedule, instance)
    assert report.ok, f"{scenario.key}\n{report.summary()}"
    bound = scenario_bound(instance, scenario).objectives.as_tuple()
    assert all(p >= b - 1e-9 for p, b in zip(report.objectives.as_tuple(), bound, strict=True))
    return True


@st.composite
def warehouses(draw) -> tuple[Instance, Scenario]:
    """The reference grid with random obstacles, depots, tasks, workstations, parameters and a
    random scenario (idle AGVs allowed)."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    rows = [list(r) for r in REFERENCE.grid.rows]
    free = [(x, y) for y, r in enumerate(rows) for x, c in enumerate(r) if c == "."]
    for i in rng.choice(len(free), size=draw(st.integers(0, 6)), replace=False):
        x, y = free[i]
        rows[y][x] = "#"
    grid = Grid.from_rows(["".join(r) for r in rows])
    free = grid.cells(CellKind.FREE)
    pods = grid.cells(CellKind.STORAGE)
    n_agvs = draw(st.integers(1, 4))
    n_tasks = draw(st.integers(1, 6))
    depots = [free[i] for i in rng.choice(len(free), size=n_agvs, replace=False)]
    chosen = [pods[i] for i in rng.choice(len(pods), size=n_tasks, replace=False)]
    params = Parameters(
        lift_time=draw(st.integers(1, 4)),
        station_time=draw(st.integers(1, 9)),
        release_time=draw(st.integers(1, 4)),
        energy_model=draw(st.sampled_from(["per_second", "per_metre"])),
        return_to_depot=draw(st.booleans()),
        allow_idle_agvs=True,
    )

    def build(on: Grid) -> Instance:
        return Instance(
            name="random",
            grid=on,
            workstations=tuple(
                Workstation(f"W{i + 1}", c) for i, c in enumerate(on.cells(CellKind.WORKSTATION))
            ),
            agvs=tuple(AGV(f"A{i + 1}", c) for i, c in enumerate(depots)),
            tasks=tuple(Task(f"K{i + 1}", c) for i, c in enumerate(chosen)),
            parameters=params,
        )

    try:
        instance = build(grid)
    except MatecInputError:
        instance = build(REFERENCE.grid)  # the obstacles cut something off: none then
    owner = rng.integers(0, n_agvs, size=n_tasks)
    order = rng.permutation(n_tasks)
    lists = [[f"K{k + 1}" for k in order if owner[k] == a] for a in range(n_agvs)]
    return instance, Scenario.from_lists(instance, lists)


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    case=warehouses(),
    rule=st.sampled_from(["energy", "arrival"]),
    workstation=st.sampled_from(["nearest", "earliest"]),
)
def test_random_warehouses_valid_or_reported(case, rule, workstation):
    """Random instances and scenarios: a valid schedule above the bound, or a clear failure."""
    instance, scenario = case
    assert_valid_or_reported(instance, scenario, rule, workstation)


def test_many_seeds_on_the_shipped_instances(tiny, reference):
    """A seeded loop of random scenarios on the shipped small instances and their variants
    (no return to depot, per-metre energy): every run writes a valid schedule."""
    variants = [
        tiny,
        reference,
        reference.with_parameters(return_to_depot=False),
        reference.with_parameters(energy_model="per_metre"),
    ]
    rng = np.random.default_rng(2026)
    for instance in variants:
        ids = [k.id for k in instance.tasks]
        for _ in range(25):
            order = rng.permutation(len(ids))
            cuts = np.sort(
                rng.choice(np.arange(1, len(ids)), len(instance.agvs) - 1, replace=False)
            )
            parts = np.split(order, cuts)
            scenario = Scenario.from_lists(instance, [[ids[i] for i in p] for p in parts])
            rule = ("energy", "arrival")[int(rng.integers(2))]
            assert assert_valid_or_reported(instance, scenario, rule), scenario.key
