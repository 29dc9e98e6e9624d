"""The capacity relaxation: MDTSP bounds plus one AGV at a time per workstation."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from matec.heuristics.planner import plan
from matec.instance import Instance, instance_from_dict
from matec.layouts import layout_instance, small_layout
from matec.milp.formulation import SolverSettings
from matec.refine.algorithm import bound_table
from matec.relaxation.capacity import (
    StationCosts,
    affordable,
    capacity_bounds,
    combinations_per_scenario,
    interleavings,
)
from matec.relaxation.vectorised import encode
from matec.scenario import Scenario
from matec.validator import validate_schedule

G = ["G1", "G2", "G3", "G4"]


def two_agvs_one_station(**parameters: object) -> Instance:
    """Two AGVs, mirror images of each other, reach the one workstation at second 7 together.

    Row 0: pod K1, depot A1, free, W1, free, depot A2, pod K2; row 1 is free floor. Each AGV:
    1 m to its pod, lift 3 s, 3 m to W1, 8 s, 3 m back, release 3 s, 1 m home = 22 s.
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


def capacity_of(instance: Instance, keys: list[str]) -> np.ndarray:
    """Capacity bounds of the given scenario keys."""
    costs = StationCosts.from_instance(instance)
    perms, counts = encode(costs.base, [Scenario.from_key(instance, k) for k in keys])
    return capacity_bounds(costs, perms, counts)


def test_interleavings_are_every_merge_of_the_visit_orders():
    """Counts (2, 1) give the 3 merges; their number is the multinomial coefficient."""
    assert sorted(map(tuple, interleavings([2, 1]))) == [(0, 0, 1), (0, 1, 0), (1, 0, 0)]
    assert len(interleavings([2, 2, 1])) == 30 == combinations_per_scenario(1, [2, 2, 1])
    assert combinations_per_scenario(2, [2, 2, 1]) == 30 * 2**5


def test_hand_computed_queue_at_one_workstation():
    """Both AGVs arrive at second 7; one dwells 7..15, the other starts at 16 (9 s later), so
    G1 = 22 + 31, G2 = 31, and the 9 s of waiting cost at least the unloaded rate: G3 = 2 x 9500
    + 9 x 200, G4 = 9500 + 1800. The MDTSP relaxation says 44 / 22 / 19000 / 9500."""
    instance = two_agvs_one_station()
    [bound] = capacity_of(instance, ["A1:K1|A2:K2"])
    assert tuple(bound) == (53, 31, 20800, 11300)
    mdtsp = bound_table(instance, "mdtsp")
    assert tuple(mdtsp[G].iloc[0]) == (44, 22, 19000, 9500)
    per_metre = capacity_of(two_agvs_one_station(energy_model="per_metre"), ["A1:K1|A2:K2"])[0]
    assert tuple(per_metre) == (53, 31, 2 * (6 * 500 + 2 * 200), 6 * 500 + 2 * 200)


@pytest.mark.solver
def test_the_milp_optimum_reaches_the_hand_computed_bound():
    """The queue bound is tight here: the exact lexicographic optimum is the bound in all four
    objectives, so the planning schedule that reaches it is proven without a MILP solve of G1."""
    from matec.milp.solve import solve_scenario

    instance = two_agvs_one_station()
    result = solve_scenario(instance, Scenario.from_key(instance, "A1:K1|A2:K2"))
    assert result.status == "optimal"
    assert result.objectives.as_tuple() == (53, 31, 20800, 11300)
    assert result.proof["bound"] == {"G1": 53, "G2": 31, "G3": 20800, "G4": 11300}
    assert any("attains the bound: no solve" in line for line in result.proof["search"])
    assert validate_schedule(result.schedule, instance).ok
    mdtsp = solve_scenario(
        instance,
        Scenario.from_key(instance, "A1:K1|A2:K2"),
        settings=SolverSettings(relaxation="mdtsp"),
    )
    assert mdtsp.objectives == result.objectives
    assert not any("no solve" in line for line in mdtsp.proof["search"])


def test_never_below_the_mdtsp_bound_and_tighter_on_the_reference(reference):
    """Every row is >= the MDTSP row; on the congested 10x10 layout most rows are tighter."""
    mdtsp = bound_table(reference, "mdtsp")
    capacity = bound_table(reference, "capacity")
    assert capacity.attrs["relaxation"] == "capacity"
    assert list(capacity["key"]) == list(mdtsp["key"])
    low, tight = mdtsp[G].to_numpy(float), capacity[G].to_numpy(float)
    assert (tight >= low).all()
    assert (tight[:, 0] > low[:, 0]).mean() > 0.9
    assert bound_table(reference).attrs["relaxation"] == "capacity"  # auto: affordable here


def test_capacity_is_below_every_planned_schedule(reference):
    """A lower bound: every collision-free schedule the planner finds for any of the 720
    scenarios (validated) is >= the capacity bound in G1..G4 — equality happens too."""
    table = bound_table(reference, "capacity")
    equal_g1 = 0
    for key, *bound in table[["key", *G]].itertuples(index=False):
        result = plan(reference, Scenario.from_key(reference, key))
        assert result.ok, result.message
        report = validate_schedule(result.schedule, reference)
        assert report.ok
        achieved = report.objectives.as_tuple()
        assert all(a >= b for a, b in zip(achieved, bound, strict=True)), (key, achieved, bound)
        equal_g1 += achieved[0] == bound[0]
    assert equal_g1 > 0


def test_capacity_is_below_planned_schedules_with_several_workstations():
    """The same on the 10x10 layout with three workstations, where the free station choice
    matters (60 scenarios sampled)."""
    instance = layout_instance(
        small_layout(workstations=3), name="three-stations", n_tasks=5, n_agvs=3, seed=2
    )
    table = bound_table(instance, "capacity")
    assert table.attrs["relaxation"] == "capacity"
    for key, *bound in table.sample(60, random_state=1)[["key", *G]].itertuples(index=False):
        result = plan(instance, Scenario.from_key(instance, key))
        if not result.ok:
            continue
        report = validate_schedule(result.schedule, instance)
        assert report.ok
        assert all(a >= b for a, b in zip(report.objectives.as_tuple(), bound, strict=True))


def test_auto_falls_back_to_mdtsp_when_too_many_combinations(reference):
    """``affordable`` compares per-scenario combinations with the limit; auto then uses MDTSP."""
    costs = StationCosts.from_instance(reference)
    counts = np.array([[2, 2, 1]])
    assert affordable(costs, counts, max_combinations=960)
    assert not affordable(costs, counts, max_combinations=959)


@pytest.mark.solver
def test_capacity_is_below_the_milp_optimum_of_every_tiny_scenario(tiny):
    """The exact lexicographic optimum of each of the 12 tiny scenarios (one workstation, so
    the queue matters) is >= its capacity bound in all four objectives."""
    from matec.milp.solve import solve_scenario

    table = bound_table(tiny, "capacity")
    tighter = 0
    for key, *bound in table[["key", *G]].itertuples(index=False):
        result = solve_scenario(tiny, Scenario.from_key(tiny, key))
        assert result.status == "optimal", result.certificate
        achieved = result.objectives.as_tuple()
        assert all(a >= b for a, b in zip(achieved, bound, strict=True)), (key, achieved, bound)
        tighter += bound[0] > bound_table(tiny, "mdtsp").set_index("key").loc[key, "G1"]
    assert tighter > 0


def test_cli_relax_with_capacity_writes_the_tighter_table(reference, tmp_path, capsys):
    """`matec relax --capacity`: the CSV holds the capacity bounds; the front has the exact
    front's 4 distinct vectors (10 scenarios) where the MDTSP front has 3 (16 scenarios)."""
    from conftest import INSTANCES
    from matec.cli import main

    out = tmp_path / "capacity.csv"
    path = str(INSTANCES / "paper-10x10-5t-3a.json")
    assert main(["relax", path, "--method", "direct", "--capacity", "--csv", str(out)]) == 0
    text = capsys.readouterr().out
    assert "MDTSP + workstation capacity bounds" in text
    assert "non-dominated relaxation points: 4 (10 scenarios)" in text
    written = pd.read_csv(out)
    expected = bound_table(reference, "capacity")
    assert (written[G].to_numpy() == expected[G].to_numpy()).all()
    assert main(["relax", path, "--method", "direct"]) == 0
    assert "non-dominated relaxation points: 3 (16 scenarios)" in capsys.readouterr().out
