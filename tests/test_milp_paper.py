"""The corrected paper formulation (matec.milp.paper): names, completeness, agreement, free mode."""

from __future__ import annotations

import pytest

from conftest import straight_route
from matec.milp import paper
from matec.milp.formulation import SolverSettings, load_schedule
from matec.milp.solve import solve_scenario
from matec.milp.solvers import SolverSession
from matec.relaxation.enumerate import enumerate_scenarios
from matec.scenario import Scenario
from matec.schedule import AGVRoute, Schedule
from matec.validator import validate_schedule

PAPER_LABELS = {
    "eq2_start",
    "eq3_lift_once",
    "eq4_return_once",
    "eq6_one_arc",
    "eq9_flow",
    "eq11_station_dwell",
    "eq12_lift_dwell",
    "eq12_release_dwell",
    "eq13_station_once",
    "eq14_lift_time",
    "eq15_return_time",
    "eq16_return_after_lift",
    "eq17_vertex",
    "eq18_swap",
    "eq19_station_after_lift",
    "eq20_station_before_return",
    "eq36_sequence",
    "eq8a_pod_after_predecessor",
    "eq8b_pod_before_successor",
}
FREE_LABELS = {
    "eq25_assign",
    "eq26_sequence_from_own_task",
    "eq27_sequence_to_own_task",
    "eq28_predecessor",
    "eq29_successor",
    "eq8c_pod_of_own_task",
}


def constraint_names(model) -> set[str]:
    import pyomo.environ as pyo

    return {c.local_name for c in model.component_objects(pyo.Constraint)}


def hand_made(tiny) -> Schedule:
    """A1 serves K3 while A2 waits 40 s before K1, K2: valid, conflict-free (test_smoke)."""
    return Schedule(
        tiny.name,
        [straight_route(tiny, "A1", ("K3",)), straight_route(tiny, "A2", ("K1", "K2"), delay=40)],
    )


def test_constraints_carry_the_paper_labels(tiny):
    """Fixed mode has the routing / service / collision rows, free mode also (25)-(29)."""
    scenario = Scenario.from_key(tiny, "A1:K3|A2:K1,K2")
    fixed = paper.build(tiny, scenario, 40)
    assert constraint_names(fixed.model) >= PAPER_LABELS
    assert not FREE_LABELS & constraint_names(fixed.model)
    assert all(fixed.model.r[a, k].fixed for a in ("A1", "A2") for k in ("K1", "K2", "K3"))
    free = paper.build(tiny, None, 40)
    assert constraint_names(free.model) >= PAPER_LABELS | FREE_LABELS
    assert not any(v.fixed for v in free.model.S.values())
    assert {"y", "r", "S", "b", "xs", "xb"} <= {
        v.local_name
        for v in free.model.component_objects(__import__("pyomo.environ", fromlist=["Var"]).Var)
    }


@pytest.mark.parametrize(
    "mode, prune, strengthen",
    [
        ("fixed", "sequence", False),
        ("fixed", "sequence", True),
        ("fixed", "none", False),
        ("free", "depot", False),
        ("free", "sequences", True),
    ],
)
def test_every_valid_schedule_is_a_solution(tiny, mode, prune, strengthen):
    """Completeness: the values that describe a valid schedule satisfy every constraint — even
    with each AGV's deadline at its actual finish (the tightest pruning) — and the model's finish
    / energy expressions equal the validator's recomputation."""
    import pyomo.environ as pyo

    schedule = hand_made(tiny)
    report = validate_schedule(schedule, tiny)
    assert report.ok
    scenario = Scenario.from_key(tiny, "A1:K3|A2:K1,K2") if mode == "fixed" else None
    built = paper.build(
        tiny,
        scenario,
        max(report.agv_times.values()),
        deadlines=report.agv_times,
        prune=prune,
        strengthen=strengthen,
    )
    load_schedule(built, schedule)
    assert paper.violated_constraints(built.model) == []
    assert {a: pyo.value(e) for a, e in built.finish.items()} == report.agv_times
    assert {a: pyo.value(e) for a, e in built.energy.items()} == report.agv_energies


@pytest.fixture(scope="module")
def planned_tiny(tiny) -> list[Schedule]:
    """A valid prioritized-planning schedule of every scenario of the tiny instance (with waits
    in some of them: routes the pruning must keep although no shortest path uses them)."""
    from matec.milp.upper import prioritized_schedule

    out = []
    for scenario in enumerate_scenarios(tiny, method="direct"):
        schedule = prioritized_schedule(tiny, scenario, 8) or prioritized_schedule(
            tiny, scenario, 14
        )
        assert schedule is not None, scenario.key
        out.append(schedule)
    return out


@pytest.mark.slow
def test_sequence_pruned_free_model_holds_every_scenario(tiny, planned_tiny):
    """Completeness of ``prune="sequences"`` (free mode): one model at the latest finishes of
    schedules of all 12 scenarios holds each of them (every assignment's arcs, services and
    sequence pairs are kept), with the finish / energy expressions the validator's. With one
    AGV's deadline a second below its finish the model drops the schedule. (Slow: a 30k-variable
    model checked 12 times; the default suite checks the pruning on the hand-made schedule at
    its actual finishes, ``test_every_valid_schedule_is_a_solution``.)
    """
    import pyomo.environ as pyo

    reports = [validate_schedule(s, tiny) for s in planned_tiny]
    assert all(r.ok for r in reports)
    latest = {a.id: max(r.agv_times[a.id] for r in reports) for a in tiny.agvs}
    built = paper.build(
        tiny, None, max(latest.values()), deadlines=latest, prune="sequences", strengthen=True
    )
    m = built.model
    for schedule, report in zip(planned_tiny, reports, strict=True):
        for route in schedule.agvs:
            pairs = zip(("I", *route.tasks), (*route.tasks, "I"), strict=True)
            assert all((route.id, *pair) in m.S for pair in pairs), route.tasks
            assert not any(m.r[route.id, k].fixed for k in route.tasks)
        load_schedule(built, schedule)  # KeyError: an arc, service or parking state is missing
        assert paper.violated_constraints(m) == [], schedule.agvs
        assert {a: pyo.value(e) for a, e in built.finish.items()} == report.agv_times
        assert {a: pyo.value(e) for a, e in built.energy.items()} == report.agv_energies
    quick, times = min(
        ((s, r.agv_times) for s, r in zip(planned_tiny, reports, strict=True)),
        key=lambda p: max(p[1].values()),
    )
    agv = max(times, key=times.get)
    tight = {**times, agv: times[agv] - 1}
    short = paper.build(tiny, None, max(tight.values()), deadlines=tight, prune="sequences")
    with pytest.raises(KeyError):
        load_schedule(short, quick)


def test_zone_deadlines_hold_every_schedule_of_the_zone(tiny, planned_tiny):
    """:func:`matec.milp.free.zone_deadlines`: for zones bounded at each planned schedule's own
    values, every planned schedule inside the zone finishes by the zone's deadlines and serves
    one of its scenarios; a zone below every relaxation bound has none."""
    from matec.milp.free import scenario_bounds, zone_deadlines

    bounds = scenario_bounds(tiny)
    wide = {a.id: 200 for a in tiny.agvs}
    values = [validate_schedule(s, tiny).objectives for s in planned_tiny]
    for v in values:
        for names in (("G1",), ("G2",), ("G3", "G4"), ("G1", "G2", "G3", "G4")):
            limits = {n: v.as_dict()[n] for n in names}
            found = zone_deadlines(bounds, wide, limits)
            assert found is not None
            caps, scenarios = found
            keys = {s.key for s in scenarios}
            for schedule, w in zip(planned_tiny, values, strict=True):
                if all(w.as_dict()[n] <= u for n, u in limits.items()):
                    assert all(r.finish <= caps[r.id] for r in schedule.agvs), (limits, caps)
                    tasks = [
                        next(r.tasks for r in schedule.agvs if r.id == a.id) for a in tiny.agvs
                    ]
                    assert Scenario.from_lists(tiny, tasks).key in keys
    lowest = min(v.G1 for v in values)
    assert zone_deadlines(bounds, wide, {"G1": 10.0}) is None
    assert (
        zone_deadlines(bounds, wide, {"G1": lowest})[0]
        != zone_deadlines(bounds, wide, {"G1": max(v.G1 for v in values)})[0]
    )


def test_invalid_schedules_break_the_named_constraints(tiny):
    """Soundness spot checks: a vertex conflict breaks (17); a lift cut short breaks (12)."""
    schedule = hand_made(tiny)
    a1, a2 = schedule.agvs
    # A2 leaves at once (no 40 s wait): it meets A1 somewhere on the way
    early = straight_route(tiny, "A2", ("K1", "K2"), delay=0)
    clash = Schedule(tiny.name, [a1, early])
    assert (
        "vertex_conflict" in validate_schedule(clash, tiny).kinds()
        or "swap_conflict" in validate_schedule(clash, tiny).kinds()
    )
    built = paper.build(
        tiny,
        Scenario.from_key(tiny, "A1:K3|A2:K1,K2"),
        98,
        prune="none",
        deadlines={"A1": 98, "A2": 98},
    )
    load_schedule(built, clash)
    broken = {name.split("[")[0] for name in paper.violated_constraints(built.model)}
    assert broken & {"eq17_vertex", "eq18_swap"}
    # A1 lifts K3 one second too early: it is not at the pod for the whole lift dwell
    lift = a1.events[0]
    short = AGVRoute(
        a1.id,
        a1.tasks,
        a1.positions,
        [type(lift)(lift.t - 1, lift.kind, lift.task), *a1.events[1:]],
    )
    load_schedule(built, Schedule(tiny.name, [short, a2]))
    broken = {name.split("[")[0] for name in paper.violated_constraints(built.model)}
    assert "eq12_lift_dwell" in broken or "eq9_flow" in broken


@pytest.fixture(scope="module")
def tiny_optima(tiny):
    """G1 optimum of every fixed scenario of the tiny instance, by both formulations."""
    rows = {}
    for scenario in enumerate_scenarios(tiny, method="direct"):
        rows[scenario.key] = {
            f: solve_scenario(tiny, scenario, formulation=f, objective="G1")
            for f in ("staged", "paper")
        }
    return rows


@pytest.mark.solver
def test_both_formulations_agree_on_every_tiny_scenario(tiny, tiny_optima):
    """All 12 scenarios: same proven G1; the paper's schedules are valid and their recomputed
    objectives are the MILP's."""
    assert len(tiny_optima) == 12
    for key, results in tiny_optima.items():
        staged, ours = results["staged"], results["paper"]
        assert staged.status == ours.status == "optimal", (key, ours.certificate)
        assert ours.objectives.G1 == staged.objectives.G1, key
        report = validate_schedule(ours.schedule, tiny)
        assert report.ok, (key, report.summary())
        assert report.objectives == ours.objectives
    assert len({r["paper"].objectives.G1 for r in tiny_optima.values()}) > 1  # they differ


def _free_optimum(instance, start: Schedule, upper: float):
    """Solve the assignment-free model for G1 with per-AGV deadlines ``upper`` (every schedule
    with G1 <= upper finishes each AGV by then) and a MIP start from ``start``."""
    import pyomo.environ as pyo

    built = paper.build(
        instance, None, int(upper), deadlines={a.id: int(upper) for a in instance.agvs}
    )
    m = built.model
    m.g1 = pyo.Objective(expr=sum(built.finish.values()))
    session = SolverSession(m, SolverSettings(presolve="on", time_limit=120))
    load_schedule(built, start)
    session.set_start(
        [(v, v.value) for v in m.component_data_objects(pyo.Var) if v.value is not None]
    )
    outcome = session.solve()
    return outcome, built.extract(), {a: pyo.value(e) for a, e in built.finish.items()}


@pytest.mark.solver
@pytest.mark.slow
@pytest.mark.timeout(1800)
def test_free_assignment_on_the_tiny_instance_finds_the_best_of_all_scenarios(tiny, tiny_optima):
    """The assignment-free paper model (capacity-relaxation deadlines, valid inequalities),
    started from the schedule of a worse scenario, proves the least G1 over all 12 fixed-scenario
    optima; its schedule is valid and serves a scenario whose own optimum is that G1. Slow: one
    25k-variable MILP of 1.5-5 minutes (it reached its 600 s limit at load 7); the default suite
    checks the same property on a 2-task floor (test_free_assignment_finds_the_best_scenario)."""
    from matec.milp.free import free_deadlines, solve_free_assignment

    optima = {k: r["staged"].objectives.G1 for k, r in tiny_optima.items()}
    best = min(optima.values())
    start_key = min((k for k, v in optima.items() if v > best), key=optima.get)
    start = tiny_optima[start_key]["staged"].schedule
    result = solve_free_assignment(tiny, start, settings=SolverSettings(time_limit=600))
    assert result.status == "optimal", result.certificate
    assert result.objectives.G1 == best < optima[start_key]
    report = validate_schedule(result.schedule, tiny)
    assert report.ok and report.objectives == result.objectives
    assert optima[result.scenario] == best
    assert result.deadlines == free_deadlines(tiny, optima[start_key])
    assert all(result.deadlines[a] >= t for a, t in report.agv_times.items())


@pytest.mark.solver
def test_free_assignment_finds_the_best_scenario():
    """Free mode on a 2-task, 2-AGV floor: started from the *worse* scenario's optimal schedule,
    the model finds and proves the best scenario's G1 (the minimum over the fixed optima)."""
    from test_milp_exhaustive import open_square

    instance = open_square()
    fixed = {
        key: solve_scenario(instance, Scenario.from_key(instance, key), objective="G1")
        for key in ("A1:K1|A2:K2", "A1:K2|A2:K1")
    }
    best = min(r.objectives.G1 for r in fixed.values())
    worst = max(fixed.values(), key=lambda r: r.objectives.G1)
    assert best < worst.objectives.G1
    outcome, schedule, finish = _free_optimum(instance, worst.schedule, worst.objectives.G1)
    assert outcome.status == "optimal"
    report = validate_schedule(schedule, instance)
    assert report.ok, report.summary()
    assert report.objectives.G1 == best == pytest.approx(outcome.objective)
    assert finish == report.agv_times


@pytest.mark.slow
@pytest.mark.solver
@pytest.mark.timeout(3600)
def test_free_assignment_front_equals_the_refinement_front(tiny):
    """The epsilon-constraint front of the assignment-free paper model (every assignment at
    once) equals the refinement's front with per-scenario fronts, on the tiny instance. The free
    model's deadlines are the latest at which the refinement proved its scenario fronts complete
    (every later schedule is weakly dominated by a point inside), so they hold a schedule of every
    front vector; the free model's own search then finds all of them and nothing else."""
    from matec.milp.free import solve_free_front
    from matec.refine.algorithm import solve_front
    from matec.schedule import schedule_from_dict

    refined = solve_front(
        tiny, method="prune", mode="front", settings=SolverSettings(time_limit=600), workers=0
    )
    assert refined.exact
    deadlines: dict[str, int] = {}
    for evaluation in refined.evaluations.values():
        for agv, deadline in evaluation.stats["deadlines"].items():
            deadlines[agv] = max(deadlines.get(agv, 0), deadline)
    start = schedule_from_dict(refined.front[0].schedule)
    free = solve_free_front(
        tiny, deadlines, starts=[start], settings=SolverSettings(time_limit=1200)
    )
    assert free.complete, free.message
    assert {p.objectives.as_tuple() for p in free.points} == refined.distinct_vectors
    for point in free.points:
        assert validate_schedule(point.schedule, tiny).ok
