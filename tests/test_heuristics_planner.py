"""The heuristic planner on whole scenarios: valid schedules (the validator is the judge), never
better than the relaxation bound or the MILP optimum, clear failures, the CLI."""

from __future__ import annotations

import json
from itertools import islice

import numpy as np
import pytest

from conftest import INSTANCES
from matec.assign.chromosome import random_sequences
from matec.cli import main
from matec.grid import Grid
from matec.heuristics.astar import SearchLimits
from matec.heuristics.planner import PlannerOptions, plan, route_energy
from matec.instance import AGV, Instance, Task, Workstation, load_instance
from matec.relaxation.bounds import scenario_bound
from matec.relaxation.enumerate import enumerate_scenarios
from matec.scenario import Scenario
from matec.schedule import compute_objectives, load_schedule
from matec.validator import validate_schedule

PAPER_21X47 = sorted(INSTANCES.glob("paper-21x47-*.json"))


def random_scenario(instance: Instance, rng: np.random.Generator) -> Scenario:
    """A uniformly random scenario (every AGV busy)."""
    seqs = random_sequences([k.id for k in instance.tasks], len(instance.agvs), 1, rng)
    return Scenario.from_lists(instance, seqs)


def check_plan(
    instance: Instance,
    scenario: Scenario,
    rule: str = "energy",
    options: PlannerOptions | None = None,
):
    """Plan, validate, compare with the relaxation bound; return the result."""
    result = plan(instance, scenario, rule=rule, options=options)
    assert result.ok, result.message
    report = validate_schedule(result.schedule, instance)
    assert report.ok, report.summary()
    assert result.objectives == compute_objectives(result.schedule, instance)
    assert report.objectives == result.objectives
    bound = scenario_bound(instance, scenario)
    assert all(
        p >= b - 1e-9
        for p, b in zip(result.objectives.as_tuple(), bound.objectives.as_tuple(), strict=True)
    )
    for agv in bound.agvs:
        assert result.wasted_time[agv.agv] == report.agv_times[agv.agv] - agv.time >= 0
        assert result.wasted_energy[agv.agv] == report.agv_energies[agv.agv] - agv.energy
    return result


@pytest.mark.parametrize("rule", ["energy", "arrival"])
def test_every_tiny_scenario_is_valid_and_above_the_bound(tiny, rule):
    """All 12 scenarios of the tiny case: valid, objectives recomputed, >= relaxation bound."""
    scenarios = list(enumerate_scenarios(tiny, method="direct"))
    assert len(scenarios) == 12
    for scenario in scenarios:
        check_plan(tiny, scenario, rule)


@pytest.mark.parametrize(("rule", "step"), [("energy", 8), ("arrival", 8), ("fixed", 24)])
def test_reference_scenarios_are_valid_and_above_the_bound(reference, rule, step):
    """Every 8th (24th for the baseline rule) of the 720 reference scenarios."""
    for scenario in islice(enumerate_scenarios(reference, method="direct"), 0, None, step):
        check_plan(reference, scenario, rule)


def test_reference_collisions_cost_time_somewhere(reference):
    """The planner is not the relaxation in disguise: across the reference scenarios some AGVs
    wait (wasted time > 0) and the energy rule reorders some conflicts."""
    wasted, reorders = 0, 0
    for scenario in islice(enumerate_scenarios(reference, method="direct"), 0, None, 12):
        result = check_plan(reference, scenario)
        wasted += sum(result.wasted_time.values())
        reorders += result.stats["reorders"]
    assert wasted > 0 and reorders > 0


@pytest.mark.parametrize("workstation", ["earliest"])
def test_earliest_workstation_choice_is_valid(reference, workstation):
    """The 'earliest available workstation' choice also gives valid schedules."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        check_plan(
            reference,
            random_scenario(reference, rng),
            options=PlannerOptions(workstation=workstation),
        )


@pytest.mark.skipif(not PAPER_21X47, reason="instances/paper-21x47-*.json not shipped")
@pytest.mark.parametrize("rule", ["energy", "arrival"])
def test_21x47_100_tasks_10_agvs(rule):
    """The paper's large case: 100 tasks, 10 AGVs, a valid schedule with each rule."""
    instance = load_instance(INSTANCES / "paper-21x47-100t-10a.json")
    assert (len(instance.tasks), len(instance.agvs)) == (100, 10)
    result = check_plan(instance, random_scenario(instance, np.random.default_rng(21)), rule)
    assert result.stats["conflicts"] > 0  # a busy warehouse: the priority rule had work to do


@pytest.mark.skipif(not PAPER_21X47, reason="instances/paper-21x47-*.json not shipped")
@pytest.mark.parametrize(
    "path", [p for p in PAPER_21X47 if "100t-10a" not in p.name], ids=lambda p: p.stem
)
def test_every_21x47_instance_plans(path):
    """One random scenario of each other shipped 21x47 instance is planned and valid."""
    instance = load_instance(path)
    check_plan(instance, random_scenario(instance, np.random.default_rng(len(instance.tasks))))


def test_failure_is_reported_not_written(reference):
    """Search limits too tight to route a leg: ok=False, a message naming the AGV, no schedule."""
    scenario = Scenario.from_key(reference, "A1:K1,K2|A2:K3|A3:K4,K5")
    tight = PlannerOptions(limits=SearchLimits(max_expansions=1))
    result = plan(reference, scenario, options=tight)
    assert not result.ok
    assert result.schedule is None and result.objectives is None
    assert "no conflict-free route for AGV" in result.message


def test_route_energy_matches_the_schedule_module(reference):
    """The planner's O(events) energy equals matec.schedule.agv_energy, in both energy models."""
    rng = np.random.default_rng(5)
    for inst in (reference, reference.with_parameters(energy_model="per_metre")):
        for _ in range(10):
            result = check_plan(inst, random_scenario(inst, rng))
            energies = validate_schedule(result.schedule, inst).agv_energies
            for route in result.schedule.agvs:
                assert route_energy(route, inst) == energies[route.id]


@pytest.mark.solver
def test_never_better_than_the_milp_optimum(tiny, reference):
    """On a third of the tiny scenarios and one reference scenario the planner's G1 is never
    below the MILP's lexicographic optimum (G1 first) of the same scenario (the benchmark
    script compares more)."""
    from matec.milp import solve

    cases = [(tiny, s) for s in islice(enumerate_scenarios(tiny, method="direct"), 0, None, 3)]
    cases += [(reference, next(iter(enumerate_scenarios(reference, method="direct"))))]
    compared = 0
    for instance, scenario in cases:
        milp = solve.solve_scenario(instance, scenario)
        if milp.status != "optimal":
            continue
        planned = check_plan(instance, scenario)
        assert planned.objectives.G1 >= milp.objectives.G1 - 1e-6, scenario.key
        compared += 1
    assert compared >= len(cases) // 2


def test_cli_plan_writes_a_valid_schedule(reference, tmp_path, capsys):
    """`matec plan` prints G1..G4 and the per-AGV waste, and writes a schedule that validates."""
    out = tmp_path / "plan.json"
    code = main(
        [
            "plan",
            str(INSTANCES / "paper-10x10-5t-3a.json"),
            "--scenario",
            "A1:K1,K2|A2:K3|A3:K4,K5",
            "--rule",
            "arrival",
            "--out",
            str(out),
        ]
    )
    text = capsys.readouterr().out
    assert code == 0
    assert "valid; recomputed G1=" in text and "wasted_time_s" in text
    schedule = load_schedule(out)
    assert validate_schedule(schedule, reference).ok
    assert json.loads(out.read_text())["meta"]["rule"] == "arrival"


def test_cli_plan_default_scenario_and_bad_input(capsys):
    """Without --scenario the round-robin assignment is used and announced; a bad key is one
    error line and exit 1."""
    ref = str(INSTANCES / "paper-10x10-5t-3a.json")
    assert main(["plan", ref]) == 0
    assert "round-robin" in capsys.readouterr().out
    assert main(["plan", ref, "--scenario", "A1:K1|A2:K9"]) == 1
    assert "unknown task id 'K9'" in capsys.readouterr().err


def test_parked_agv_on_the_only_way_returns_later():
    """A2's depot is in a dead-end aisle that A1 must pass twice: A2 finishes first, but instead
    of failing the planner withdraws A2's return (it waits at its pod) and the schedule is valid."""
    grid = Grid.from_rows([".PPPPP..", "#.......", ".PPPPP..", "......W."])
    inst = Instance(
        name="dead-end",
        grid=grid,
        workstations=(Workstation("W1", (6, 3)),),
        agvs=(AGV("A1", (7, 0)), AGV("A2", (3, 1))),
        tasks=(Task("K1", (1, 0)), Task("K2", (4, 2))),
    )
    for rule in ("energy", "arrival"):
        result = check_plan(inst, Scenario.from_key(inst, "A1:K1|A2:K2"), rule)
        assert result.stats.get("unparked", 0) >= 1
        assert result.schedule.route("A2").positions[-1] == (3, 1)


def test_head_on_meeting_in_an_aisle_is_resolved_by_backing_out():
    """A1 and A2 start towards each other through a 1-wide aisle: one of them steps back
    (u -> v -> u in its positions), the back-out rule fired, and the validator accepts."""
    grid = Grid.from_rows([".PPPPP..", "........", ".PPPPP..", "......W."])
    inst = Instance(
        name="corridor",
        grid=grid,
        workstations=(Workstation("W1", (6, 3)),),
        agvs=(AGV("A1", (7, 1)), AGV("A2", (2, 1))),
        tasks=(Task("K1", (1, 0)), Task("K2", (5, 0))),
    )
    for rule in ("energy", "arrival", "fixed"):
        result = check_plan(inst, Scenario.from_key(inst, "A1:K1|A2:K2"), rule)
        assert result.stats["backouts"] >= 1
        reversals = [
            (r.id, t)
            for r in result.schedule.agvs
            for t in range(1, r.finish)
            if r.positions[t - 1] == r.positions[t + 1] != r.positions[t]
        ]
        assert reversals, "nobody backed out"
        assert sum(result.wasted_time.values()) > 0


def test_lifting_later_saves_energy(reference):
    """Waiting unloaded before the lift instead of loaded on the way to the workstation: on a
    sample of reference scenarios G3 drops (it is the planner's default), schedules stay valid."""
    sample = list(islice(enumerate_scenarios(reference, method="direct"), 0, None, 24))
    totals = {}
    for late in (False, True):
        options = PlannerOptions(lift_late=late)
        results = [check_plan(reference, s, options=options) for s in sample]
        totals[late] = sum(r.objectives.G3 for r in results)
        moved = sum(r.stats.get("lift_later_s", 0) for r in results)
        assert (moved > 0) == late
    assert totals[True] < totals[False]
