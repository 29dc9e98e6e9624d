"""The later lexicographic levels on the smaller model implied by the first level's optimum."""

from __future__ import annotations

import pytest

from matec.milp import levels as levels_module
from matec.milp import upper
from matec.milp.formulation import SolverSettings
from matec.milp.horizon import HorizonBounds, containment_deadlines
from matec.milp.solve import solve_scenario
from matec.scenario import Scenario
from matec.search import joint
from matec.validator import validate_schedule

pytestmark = pytest.mark.solver


def test_later_levels_on_shrunk_deadlines_keep_the_optimum(tiny, monkeypatch):
    """Without a planning schedule (nor a joint-state search one) the first model is generous
    (bound + slack); once G1 is known the later levels run on the containment deadlines of G1
    (fewer arcs) and find the same lexicographic optimum as on the first model, with a valid
    schedule."""
    monkeypatch.setattr(upper, "prioritized_schedule", lambda *args, **kwargs: None)
    monkeypatch.setattr(joint, "probe_scenario", lambda *args, **kwargs: None)
    scenario = Scenario.from_key(tiny, "A1:K3|A2:K1,K2")
    # the MILP alone: on a busy machine the joint-state certificate would take over after
    # search_after seconds and the levels this test looks at would not all run
    milp_only = SolverSettings(search_after=None)
    shrunk = solve_scenario(tiny, scenario, settings=milp_only)
    monkeypatch.setattr(levels_module, "SHRINK_LATER_LEVELS", False)
    plain = solve_scenario(tiny, scenario, settings=milp_only)
    assert shrunk.status == plain.status == "optimal", shrunk.certificate
    assert shrunk.objectives == plain.objectives
    assert any("later levels on deadlines" in line for line in shrunk.proof["search"])
    assert not any("later levels" in line for line in plain.proof["search"])
    assert shrunk.stats["variables"] < plain.stats["variables"]
    assert shrunk.stats["builds"] == plain.stats["builds"] + 1
    report = validate_schedule(shrunk.schedule, tiny)
    assert report.ok and report.objectives == shrunk.objectives
    hb = HorizonBounds.of(tiny, scenario)  # the capacity replays (default)
    needed = containment_deadlines(hb, {"G1": 1.0}, shrunk.objectives.G1)
    assert {a: shrunk.proof["deadlines"][a] for a in hb.busy()} == needed
    monkeypatch.setattr(levels_module, "SHRINK_LATER_LEVELS", True)
    mdtsp = solve_scenario(
        tiny, scenario, settings=SolverSettings(relaxation="mdtsp", search_after=None)
    )
    assert mdtsp.objectives == shrunk.objectives
    late = mdtsp.objectives.G1 - mdtsp.proof["bound"]["G1"]  # MDTSP: each AGV's allowed delay
    assert {a: mdtsp.proof["deadlines"][a] for a in hb.busy()} == {
        a: hb.times[a] + late for a in hb.busy()
    }
    assert all(needed[a] <= mdtsp.proof["deadlines"][a] for a in hb.busy())


def test_value_step_of_a_single_time_or_energy_objective_only(tiny):
    """G1 and G2 step in whole seconds, G3 and G4 in the gcd of the arc energies (the two
    rates and their dwell multiples); a weighted sum has no step (its values are not on a
    grid), so it keeps HiGHS' own absolute gap."""
    from math import gcd

    from matec.milp.handles import build_handle

    scenario = Scenario.from_key(tiny, "A1:K3|A2:K1,K2")
    hb = HorizonBounds.of(tiny, scenario)
    deadlines = {a: t + 4 for a, t in hb.times.items() if t > 0}
    handle, _ = build_handle(tiny, scenario, "staged", deadlines, SolverSettings())
    solver = handle.solver
    p = tiny.parameters
    assert solver.value_step({"G1": 1.0}) == 1.0
    assert solver.value_step({"G2": 1.0}) == 1.0
    energy_step = solver.value_step({"G3": 1.0})
    assert energy_step is not None and energy_step % gcd(p.energy_loaded, p.energy_unloaded) == 0
    assert solver.value_step({"G4": 1.0}) == energy_step
    assert solver.value_step({"G1": 1.0, "G3": 0.01}) is None
    assert solver.value_step({}) is None


@pytest.mark.parametrize("key", ["A1:K3|A2:K1,K2", "A1:K1,K3|A2:K2", "A1:K2|A2:K3,K1"])
def test_stopping_one_value_step_early_keeps_the_lexicographic_optimum(tiny, monkeypatch, key):
    """The absolute gap of one value step and the loaded-slack model of the levels after G3
    are exact: with and without them the same proven optimum (validated schedule)."""
    from matec.milp import solvers

    scenario = Scenario.from_key(tiny, key)
    fast = solve_scenario(tiny, scenario)
    assert any("loaded slack" in line for line in fast.proof["search"])
    monkeypatch.setattr(solvers, "INTEGRAL_GAP", False)
    monkeypatch.setattr(levels_module, "LOADED_SLACK", False)
    plain = solve_scenario(tiny, scenario)
    assert fast.status == plain.status == "optimal", fast.certificate
    assert fast.objectives == plain.objectives
    report = validate_schedule(fast.schedule, tiny)
    assert report.ok and report.objectives == fast.objectives


def test_the_loaded_slack_model_holds_every_schedule_with_those_values(reference):
    """The argument behind the loaded slack: a schedule with values (G1, G3) spends at most
    ``loaded_slack`` loaded seconds beyond the least, so the model built with the slack of its
    own values still holds it (a slack one second too small must not, where the schedule has
    no spare loaded second); and a planning schedule with spare loaded seconds is cut off by a
    smaller slack."""
    from matec.milp.deadlines import DeadlineSearch
    from matec.milp.network import least_loaded_seconds

    for key in ("A1:K2,K3|A2:K1|A3:K5,K4", "A1:K1|A2:K2,K3|A3:K4,K5"):
        scenario = Scenario.from_key(reference, key)
        hb = HorizonBounds.of(reference, scenario)
        search = DeadlineSearch(reference, scenario, "staged", SolverSettings(), hb)
        planned = upper.prioritized_schedule(reference, scenario, 14)
        assert planned is not None
        values = planned.values()
        fixed = {"G1": float(values.G1), "G3": float(values.G3)}
        slack = levels_module.loaded_slack(search, fixed)
        assert slack is not None and slack >= 0
        deadlines = {a: planned.route(a).finish for a in hb.busy()}
        inside = search.build(deadlines, loaded_slack=slack)
        inside.adopt(planned)  # raises ValueError when the route leaves the model
        assert inside.values() == values
        assert inside.size()["arcs"] <= search.build(deadlines).size()["arcs"]
        least = sum(
            least_loaded_seconds(reference, a, scenario.tasks_of(a), frozenset()) for a in hb.busy()
        )
        loaded = sum(
            1
            for route in planned.agvs
            for t in range(route.finish)
            if _loaded_at(reference, route, t)
        )
        assert loaded == least + slack  # the identity G3 - E_UL G1 = (E_L - E_UL) L + const
        if slack > 0:
            with pytest.raises(ValueError):
                search.build(deadlines, loaded_slack=slack - 1).adopt(planned)


def _loaded_at(instance, route, t: int) -> bool:
    """True when the AGV moves or waits loaded during second ``t`` (a pod on it, no dwell)."""
    p = instance.parameters
    lifted = False
    for e in sorted(route.events, key=lambda e: e.t):
        if e.t > t:
            break
        if e.kind == "lift":
            if t < e.t + p.lift_time:
                return False
            lifted = True
        elif e.kind == "station":
            if t < e.t + p.station_time:
                return False
        elif e.kind == "release":
            if t < e.t + p.release_time:
                return False
            lifted = False
    return lifted


def test_least_largest_energy_against_enumeration():
    """The greedy of :func:`~matec.milp.levels._least_largest_energy` against every whole time
    vector: random non-decreasing energies (flat stretches and jumps), bounds and totals."""
    import itertools
    import random

    rng = random.Random(5)
    for _ in range(300):
        agvs = [f"A{i}" for i in range(rng.randint(0, 3))]
        cap = rng.randint(0, 7)
        low = {a: rng.randint(0, cap + 1) for a in agvs}
        steps = {a: [rng.choice((0, 0, 1, 3)) for _ in range(cap + 2)] for a in agvs}
        base = {a: rng.randint(0, 6) for a in agvs}

        def energy(a: str, t: int) -> float:
            return float(base[a] + sum(steps[a][:t]))  # noqa: B023 - used in this iteration

        total = rng.randint(0, cap * len(agvs) + 1)
        values = [
            max((energy(a, t) for a, t in zip(agvs, times, strict=True)), default=0.0)
            for times in itertools.product(*(range(low[a], cap + 1) for a in agvs))
            if sum(times) == total
        ]
        expected = min(values) if values else None
        assert levels_module._least_largest_energy(agvs, low, cap, total, energy) == expected


def _g4_floor(instance, scenario, g1: int, g2: int):
    from matec.milp.deadlines import DeadlineSearch

    hb = HorizonBounds.of(instance, scenario)
    search = DeadlineSearch(instance, scenario, "staged", SolverSettings(), hb)
    return levels_module.g4_floor(search, g1, g2)


def test_g4_floor_is_at_most_the_optimum_and_often_attains_it():
    """The G4 floor from G1 and G2 (:func:`~matec.milp.levels.g4_floor`) on the generated hard
    scenarios and the congestion cases: never above the joint-state search's lexicographic G4
    (a floor that ignored which AGV may run G2 seconds, the loaded seconds' identity or the
    replays would be), at least the plain floor (G3 / busy AGVs, the bound), and equal to the
    optimum on some cases (else it closes nothing)."""
    from matec.search.generate import congestion_cases, generate_case

    generated = [generate_case(seed) for seed in range(40)]
    cases = [(c.instance, c.scenario) for c in generated] + list(congestion_cases().values())
    attained = compared = 0
    for instance, scenario in cases:
        if instance.parameters.energy_model == "per_metre":  # waiting is free: no argument
            assert _g4_floor(instance, scenario, 1, 1) is None
            continue
        if joint.build_joint(instance, scenario).bound > 200_000:
            continue
        best = joint.search_scenario(instance, scenario, objective="lex").objectives
        if best is None:
            continue
        floor = _g4_floor(instance, scenario, round(best.G1), round(best.G2))
        assert floor is not None
        compared += 1
        hb = HorizonBounds.of(instance, scenario)
        plain = levels_module.level_floor(hb, "G4", {"G1": best.G1, "G3": best.G3})
        assert floor <= best.G4 + 1e-6, (instance.name, scenario.key, floor, best)
        attained += abs(floor - best.G4) < 1e-6 and floor > plain + 1e-6
    assert compared >= 20 and attained >= 3, (compared, attained)


def test_g4_floor_closes_the_hardest_reference_level(reference):
    """On ``A1:K2,K3|A2:K1|A3:K5,K4`` (optimum G1 = 210, G2 = 95, G4 = 35800) only A1 can run
    95 s (A2 or A3 doing so leaves the others less than their replay times), and A1 at 95 s with
    its least loaded seconds uses 35,800 J: the floor is the optimum, so the G4 level is closed
    without a solve (the solve itself: the slow ``test_milp_level_closed_by_cbs``)."""
    scenario = Scenario.from_key(reference, "A1:K2,K3|A2:K1|A3:K5,K4")
    assert _g4_floor(reference, scenario, 210, 95) == 35800
    assert _g4_floor(reference, scenario, 210, 94) == 35600  # the floor follows G2
    assert _g4_floor(reference, scenario, 210, 200) is None  # no AGV can run 200 s of 210


def test_the_head_start_is_short_only_where_a_moot_solve_ends_at_once(tiny, monkeypatch):
    """A search runs alone 0.25 s before the MILP joins it where that solve runs in a child
    process ended at once (the direct backend); in HiGHS's thread (Pyomo's backend, or no
    child processes) it runs at least 1 s, one more per 10,000 columns."""
    from matec.milp import child_solve, levels
    from matec.milp.handles import build_handle

    scenario = Scenario.from_key(tiny, "A1:K3|A2:K1,K2")
    hb = HorizonBounds.of(tiny, scenario)
    deadlines = {a: t + 4 for a, t in hb.times.items() if t > 0}
    direct, _ = build_handle(tiny, scenario, "staged", deadlines, SolverSettings())
    pyomo, _ = build_handle(tiny, scenario, "staged", deadlines, SolverSettings(backend="pyomo"))
    monkeypatch.setattr(child_solve, "SOLVE_IN_CHILD", True)
    assert levels.head_seconds(direct) == levels.CBS_CHILD_HEAD_SECONDS == 0.25
    assert levels.head_seconds(pyomo) == 1.0
    monkeypatch.setattr(levels, "CBS_HEAD_COLUMNS_PER_SECOND", 10)
    columns = int(pyomo.size()["variables"])
    assert levels.head_seconds(pyomo) == pytest.approx(max(1.0, columns / 10))
    monkeypatch.setattr(child_solve, "SOLVE_IN_CHILD", False)
    assert levels.head_seconds(direct) == pytest.approx(max(1.0, direct.size()["variables"] / 10))
